"""sweep_status.json: where a sweep's run stands, written atomically in its run directory.

The file is rewritten after every train() call a run makes, so a killed sweep leaves each run's status
at most one call old; train()'s own checkpoint, not this file, is what a resume continues from.
"""

from __future__ import annotations

import dataclasses
import json
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from dynacloth.experiments.files import write_text_atomically

STATUS_FILE = "sweep_status.json"
RUNNING = "running"
FINISHED = "finished"
STOPPED_BY_BUDGET = "stopped by budget"
FAILED = "failed"
STATUSES: tuple[str, ...] = (RUNNING, FINISHED, STOPPED_BY_BUDGET, FAILED)


@dataclass(frozen=True)
class RunStatus:
    """One run's state; also the outcome a worker hands back to the sweep."""

    name: str
    """The run's folder relative to the sweep folder."""
    run_dir: str
    status: str
    """One of STATUSES; ``running`` on disk means the run was interrupted (or is being trained)."""
    epochs: int
    """Epochs completed (rows of progress.csv)."""
    n_epochs: int
    """Epochs the run was asked for."""
    final_success: float | None = None
    """Test success of the last completed epoch."""
    best_success: float | None = None
    """Best test success of any completed epoch."""
    wall_seconds: float = 0.0
    """Wall time spent on the run by this sweep invocation (0 for a run skipped as finished)."""
    total_wall_seconds: float = 0.0
    """Wall time spent on the run by all sweep invocations together (what the budget is charged)."""
    error: str | None = None
    """``ExceptionType: message`` of a failed run."""
    traceback: str | None = None
    skipped: bool = False
    """True when the run was already finished and nothing was trained."""
    updated: float = 0.0
    """Unix time of the last write."""

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, values: dict[str, Any]) -> RunStatus:
        known = {f.name for f in dataclasses.fields(cls)}
        return cls(**{key: value for key, value in values.items() if key in known})


def write_status(run_dir: Path, status: RunStatus) -> RunStatus:
    """Write status (stamped with the current time) to run_dir/sweep_status.json atomically; return it."""
    if status.status not in STATUSES:
        raise ValueError(f"status: must be one of {list(STATUSES)}, got {status.status!r}")
    stamped = dataclasses.replace(status, updated=time.time())
    run_dir.mkdir(parents=True, exist_ok=True)
    write_text_atomically(run_dir / STATUS_FILE, json.dumps(stamped.to_dict(), indent=2) + "\n")
    return stamped


def read_status(run_dir: Path) -> RunStatus | None:
    """The run's last written status, or None when it has none (or an unreadable one)."""
    path = run_dir / STATUS_FILE
    if not path.is_file():
        return None
    try:
        return RunStatus.from_dict(json.loads(path.read_text()))
    except (ValueError, TypeError):
        return None
