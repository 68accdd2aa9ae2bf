"""A run folder's record of its evaluations, ``evaluations.json``: what ``dynacloth evaluate --save``
measured, so a figure quoted from fresh episodes travels with the run's small files
(``scripts/keep_runs.py`` copies it) and can be re-measured from the same policy, episodes and seed.

The file holds a list with one entry per (policy file, policy epoch, episodes, seed, action noise);
measuring the same again replaces that entry. Entries written before the action noise was recorded
were all noise-free. Evaluations are independent of ``--envs`` (evaluate() acts row by row), so
it is not part of the key.
"""

from __future__ import annotations

import json
import os
from datetime import datetime, timezone
from pathlib import Path
from typing import TYPE_CHECKING, Any

from dynacloth.experiments.files import write_text_atomically
from dynacloth.training.run_info import package_version

if TYPE_CHECKING:  # evaluate imports torch; this module is read by the report, which need not
    from dynacloth.training.evaluate import EvalResult

EVALUATIONS_FILE = "evaluations.json"
KEY = ("policy", "policy_epoch", "episodes", "seed")
"""The fields every entry has; with its action noise (0 when absent) they say which measurement it is."""


def read_evaluations(run_dir: str | os.PathLike[str]) -> list[dict[str, Any]]:
    """The run's recorded evaluations, oldest first; [] when it has none."""
    path = Path(run_dir) / EVALUATIONS_FILE
    if not path.is_file():
        return []
    entries = json.loads(path.read_text())
    if not isinstance(entries, list) or not all(isinstance(e, dict) and set(KEY) <= set(e) for e in entries):
        raise ValueError(f"{path} is not a list of evaluations with the fields {', '.join(KEY)}")
    return entries


def record_evaluation(run_dir: str | os.PathLike[str], result: EvalResult) -> Path:
    """Add (or replace) the entry of evaluate()'s result in the run's evaluations.json, written
    atomically."""
    entry = {
        "policy": result.policy_file.name,
        "policy_epoch": int(result.policy_epoch),
        "episodes": int(result.episodes),
        "seed": int(result.seed),
        "action_noise": float(result.action_noise),
        "success_rate": float(result.success_rate),
        "ci_low": float(result.ci_low),
        "ci_high": float(result.ci_high),
        **_anchor_fields(result),
        "time": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "dynacloth": package_version("dynacloth"),
    }
    return record_entry(run_dir, entry)


def record_entry(run_dir: str | os.PathLike[str], entry: dict[str, Any]) -> Path:
    """Add (or replace) one entry, with at least the KEY fields, in the run's evaluations.json, written
    atomically."""
    kept = [e for e in read_evaluations(run_dir) if measurement(e) != measurement(entry)]
    return write_text_atomically(
        Path(run_dir) / EVALUATIONS_FILE, json.dumps([*kept, entry], indent=2) + "\n"
    )


def _anchor_fields(result: EvalResult) -> dict[str, Any]:
    """The anchor points' drift, for tasks that have them (ClothGoalEnv.anchor_drift)."""
    if not result.anchor_drift:
        return {}
    return {
        "anchor_drift_median": float(result.median_anchor_drift),
        "anchor_drift_max": float(max(result.anchor_drift)),
        "drifted_successes": int(result.drifted_successes),
    }


def action_noise_of(entry: dict[str, Any]) -> float:
    """The action noise an entry was measured under (0 for entries that predate the field)."""
    return float(entry.get("action_noise", 0.0))


def merged_evaluations(older: list[dict[str, Any]], newer: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Two records of one run's evaluations as one: older's entries that newer does not measure again,
    then newer's."""
    measured = {measurement(e) for e in newer}
    return [e for e in older if measurement(e) not in measured] + newer


def measurement(entry: dict[str, Any]) -> tuple[Any, ...]:
    """What an entry measured: (policy file, its epoch, episodes, seed, action noise); one entry each."""
    return (*(entry[k] for k in KEY), action_noise_of(entry))


def policy_evaluation(
    run_dir: str | os.PathLike[str], policy: str, action_noise: float = 0.0
) -> dict[str, Any] | None:
    """The run's evaluation of the policy file named `policy` (e.g. selected_policy.pt) under
    `action_noise` on the most episodes (the latest such), or None."""
    entries = [
        e for e in read_evaluations(run_dir) if e["policy"] == policy and action_noise_of(e) == action_noise
    ]
    return max(reversed(entries), key=lambda e: e["episodes"]) if entries else None


def best_policy_evaluation(
    run_dir: str | os.PathLike[str], action_noise: float = 0.0
) -> dict[str, Any] | None:
    """policy_evaluation() of the best policy (default: noise-free)."""
    return policy_evaluation(run_dir, "best_policy.pt", action_noise)


def anchor_drift_evaluation(
    run_dir: str | os.PathLike[str], policy: str = "best_policy.pt"
) -> dict[str, Any] | None:
    """The run's latest noise-free evaluation of its best policy (or of the policy file named `policy`)
    that measured the anchor points' drift (``anchor_drift_median``; tasks with anchor points, evaluated
    since it is recorded), or None."""
    measured = [
        e
        for e in read_evaluations(run_dir)
        if e["policy"] == policy and action_noise_of(e) == 0.0 and "anchor_drift_median" in e
    ]
    return measured[-1] if measured else None
