"""The end of a sweep: a table of every run's outcome, and sweep_summary.json beside the run folders."""

from __future__ import annotations

import json
import time
from collections import Counter
from pathlib import Path
from typing import Any

from dynacloth.experiments.files import write_text_atomically
from dynacloth.experiments.sweep.status import RunStatus

SUMMARY_FILE = "sweep_summary.json"


def summary_table(statuses: list[RunStatus]) -> str:
    """Markdown: run, status, epochs done / asked, final and best test success, wall time over all
    invocations; failed runs' errors follow the table."""
    lines = [
        "| run | status | epochs | final success | best success | wall time |",
        "|---|---|---|---|---|---|",
    ]
    for status in statuses:
        state = f"{status.status} (skipped)" if status.skipped else status.status
        lines.append(
            f"| {status.name} | {state} | {status.epochs}/{status.n_epochs} "
            f"| {_rate(status.final_success)} | {_rate(status.best_success)} "
            f"| {format_seconds(status.total_wall_seconds)} |"
        )
    counts = Counter(status.status for status in statuses)
    lines.append("")
    lines.append(f"{len(statuses)} runs: " + ", ".join(f"{n} {state}" for state, n in counts.items()))
    for status in statuses:
        if status.error is not None:
            lines.append(f"{status.name} ({status.run_dir}): {status.error}")
    return "\n".join(lines) + "\n"


def write_summary(sweep_dir: Path, statuses: list[RunStatus], meta: dict[str, Any]) -> Path:
    """Write sweep_dir/sweep_summary.json atomically ({**meta, "written", "counts", "runs"}); return it."""
    sweep_dir.mkdir(parents=True, exist_ok=True)
    record = {
        **meta,
        "written": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        "counts": dict(Counter(status.status for status in statuses)),
        "runs": [status.to_dict() for status in statuses],
    }
    return write_text_atomically(sweep_dir / SUMMARY_FILE, json.dumps(record, indent=2) + "\n")


def format_seconds(seconds: float) -> str:
    """``4.2 s``, ``42 s``, ``3.5 min``, ``2.25 h``."""
    if seconds < 10:
        return f"{seconds:.1f} s"
    if seconds < 60:
        return f"{seconds:.0f} s"
    if seconds < 3600:
        return f"{seconds / 60:.1f} min"
    return f"{seconds / 3600:.2f} h"


def _rate(value: float | None) -> str:
    return "-" if value is None else f"{value:.2f}"
