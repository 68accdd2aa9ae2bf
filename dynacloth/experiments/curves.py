"""Learning curves read back from run directories: test success per epoch, grouped over seeds.

Only what runs wrote is read (``params.json`` and ``progress.csv``), so curves can be drawn for runs made
on other machines or by older versions.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from dynacloth.agents.config import DDPGConfig
from dynacloth.experiments.sweep.status import read_status
from dynacloth.training.logger import PROGRESS_FILE, read_progress
from dynacloth.training.run_info import FIELDS_ADDED_LATER, current_config

CONFIG_FIELDS = {spec.name: spec for spec in dataclasses.fields(DDPGConfig)}
GROUP_FIELDS: tuple[str, ...] = ("method", "observed_points", "demo_episodes")
"""The grouping fields with labels of their own; any other DDPGConfig field (``random_eps``) groups too."""
SUCCESS_COLUMN = "test/success_rate"


@dataclass(frozen=True)
class RunCurve:
    run_dir: Path
    env_id: str
    method: str
    observed_points: int | None
    seed: int
    epochs: np.ndarray
    success: np.ndarray
    env_steps: np.ndarray
    wall_seconds: float
    cpu_seconds: float | None = None
    """CPU time of all its epochs (time/cpu_s); None if any epoch was logged by a version without it."""
    planned_epochs: int | None = None
    """The run's configured n_epochs (None if params.json does not say); more than len(epochs) while
    the run is unfinished."""
    config: dict = field(default_factory=dict)
    """Its DDPGConfig as params.json records it, with the values older runs ran fields added later with."""
    demo_episodes: int | None = None
    """Demonstrations the run trained with (params.json's demo_episodes); None for a method without."""

    @property
    def finished(self) -> bool:
        return self.planned_epochs is None or len(self.epochs) >= self.planned_epochs


@dataclass(frozen=True)
class CurveGroup:
    """Runs of one task and one value of the grouping field; ``seeds`` is (n_runs, n_epochs) with NaN
    past the end of shorter runs, and the median is taken over the runs that reached each epoch."""

    env_id: str
    label: str
    runs: tuple[RunCurve, ...]
    epochs: np.ndarray
    seeds: np.ndarray

    @property
    def median(self) -> np.ndarray:
        return np.nanmedian(self.seeds, axis=0)


def read_run(run_dir: str | Path) -> RunCurve:
    """One run's curve; ValueError naming the file if params.json or progress.csv is missing or empty."""
    run_dir = Path(run_dir)
    params_path, progress_path = run_dir / "params.json", run_dir / PROGRESS_FILE
    if not params_path.is_file() or not progress_path.is_file():
        raise ValueError(f"{run_dir}: not a training run (needs params.json and {PROGRESS_FILE})")
    params = json.loads(params_path.read_text())
    rows = read_progress(progress_path)
    if not rows:
        raise ValueError(f"{progress_path}: no epochs logged yet")
    if SUCCESS_COLUMN not in rows[0]:
        raise ValueError(f"{progress_path}: no {SUCCESS_COLUMN!r} column")
    config = current_config(params)
    points = params.get("env_kwargs", {}).get("observed_points")
    return RunCurve(
        run_dir=run_dir,
        env_id=params["env_id"],
        method=config["method"],
        observed_points=None if points is None else int(points),
        seed=int(config["seed"]),
        epochs=np.array([row["epoch"] for row in rows], dtype=int),
        success=np.array([row[SUCCESS_COLUMN] for row in rows]),
        env_steps=np.array([row.get("total/env_steps", math.nan) for row in rows]),
        wall_seconds=float(sum(row.get("time/epoch_s", 0.0) for row in rows)),
        cpu_seconds=_total_cpu_seconds(rows),
        planned_epochs=_planned_epochs(run_dir, config),
        config={**FIELDS_ADDED_LATER, **config},
        demo_episodes=params.get("demo_episodes"),
    )


def _total_cpu_seconds(rows: list[dict[str, float]]) -> float | None:
    cpu = [row.get("time/cpu_s", math.nan) for row in rows]
    return None if any(math.isnan(value) for value in cpu) else float(sum(cpu))


def _planned_epochs(run_dir: Path, config: dict) -> int | None:
    """The epochs a run is meant to reach: its config's n_epochs (as its latest resume set it), or its
    sweep's if larger (a sweep run under a wall-time budget trains one epoch per call, so its params.json
    holds only the epochs so far)."""
    planned = config.get("n_epochs")
    status = read_status(run_dir)
    if status is not None:
        planned = status.n_epochs if planned is None else max(planned, status.n_epochs)
    return None if planned is None else int(planned)


def find_runs(paths: list[str | Path]) -> list[Path]:
    """Run directories among ``paths`` and below them (any folder holding a progress.csv)."""
    found: list[Path] = []
    for path in map(Path, paths):
        if not path.exists():
            raise ValueError(f"{path} does not exist")
        candidates = [path] if (path / PROGRESS_FILE).is_file() else []
        candidates += sorted(p.parent for p in path.rglob(PROGRESS_FILE) if p.parent != path)
        found += [c for c in candidates if c not in found]
    if not found:
        raise ValueError(f"no training runs (folders with {PROGRESS_FILE}) under {[str(p) for p in paths]}")
    return found


def read_runs(paths: list[str | Path]) -> tuple[list[RunCurve], list[str]]:
    """Every readable run among ``paths`` and below them, and why each other one was skipped (a run that
    has not finished its first epoch yet, a folder that is not a run)."""
    runs: list[RunCurve] = []
    skipped: list[str] = []
    for path in find_runs(paths):
        try:
            runs.append(read_run(path))
        except ValueError as error:
            skipped.append(str(error))
    return runs, skipped


def check_group_by(group_by: str) -> str:
    """group_by itself if runs can be grouped by it (GROUP_FIELDS or a DDPGConfig field other than the
    seed, as a group holds one setting's seeds), else ValueError."""
    if group_by not in GROUP_FIELDS and (group_by not in CONFIG_FIELDS or group_by == "seed"):
        raise ValueError(
            f"group_by: must be one of {list(GROUP_FIELDS)} or a DDPGConfig field other than seed "
            f"(e.g. random_eps), got {group_by!r}"
        )
    return group_by


GROUP_BY_HELP = (
    "method (default), observed_points, demo_episodes, or a DDPGConfig field other than seed, e.g. random_eps"
)


def group_by_argument(text: str) -> str:
    """argparse type of --group-by: an argparse error naming the choices for a field runs lack."""
    try:
        return check_group_by(text)
    except ValueError as error:
        raise argparse.ArgumentTypeError(str(error)) from error


def group_label(run: RunCurve, group_by: str) -> str:
    """The label of run's group: ``ddpg-her``, ``8 points``, or ``random_eps=0.0`` for a config field."""
    if group_by == "method":
        return run.method
    if group_by == "observed_points":
        return f"{run.observed_points} points"
    if group_by == "demo_episodes":
        return "no demos" if run.demo_episodes is None else f"{run.demo_episodes} demos"
    value = run.config.get(group_by, CONFIG_FIELDS[group_by].default)
    return f"{group_by}={value}"


def group_curves(runs: list[RunCurve], group_by: str = "method") -> list[CurveGroup]:
    """Runs grouped by task and ``group_by`` (see check_group_by), in first-seen order."""
    check_group_by(group_by)
    keyed: dict[tuple[str, str], list[RunCurve]] = {}
    for run in runs:
        keyed.setdefault((run.env_id, group_label(run, group_by)), []).append(run)
    groups = []
    for (env_id, label), members in keyed.items():
        members.sort(key=lambda run: run.seed)
        length = max(len(run.epochs) for run in members)
        seeds = np.full((len(members), length), np.nan)
        for row, run in enumerate(members):
            seeds[row, : len(run.success)] = run.success
        groups.append(CurveGroup(env_id, label, tuple(members), np.arange(length), seeds))
    return groups
