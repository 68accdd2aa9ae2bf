"""Aggregate scores over seeds and tasks with stratified-bootstrap confidence intervals (numpy only).

The score of a run is its test success at the end (the mean of its last ``last_k`` epochs). For each group
(e.g. a method) the runs of every task form one stratum; a bootstrap resample draws, within each task,
as many runs as that task has, with replacement, so every resample holds every task with its own number
of runs. The interval is the percentile interval of the statistic over the resamples. This is the
stratified bootstrap of Agarwal et al., "Deep RL at the edge of the statistical precipice" (NeurIPS
2021), and the interquartile mean is theirs: the mean of the middle 50 % of all runs' scores (scipy's
trim_mean with 25 % cut from each end).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from dynacloth.experiments.curves import RunCurve, check_group_by, group_curves

Statistic = Callable[[np.ndarray], np.ndarray]
"""Maps scores of shape (..., n_runs) to one value per leading index."""


@dataclass(frozen=True)
class Interval:
    estimate: float
    """The statistic on the runs themselves."""
    low: float
    high: float


@dataclass(frozen=True)
class AggregateRow:
    """One group's statistics over all its runs, every task a stratum."""

    group: str
    tasks: tuple[str, ...]
    runs_per_task: tuple[int, ...]
    epochs: tuple[int, int]
    """Fewest and most epochs among the group's runs (scores of unequal runs are not comparable)."""
    mean: Interval
    iqm: Interval


def mean(scores: np.ndarray) -> np.ndarray:
    return np.mean(scores, axis=-1)


def iqm(scores: np.ndarray) -> np.ndarray:
    """Interquartile mean along the last axis: drop the floor(n / 4) lowest and highest, average the rest."""
    n = scores.shape[-1]
    cut = int(0.25 * n)
    return np.mean(np.sort(scores, axis=-1)[..., cut : n - cut], axis=-1)


def run_score(run: RunCurve, last_k: int = 1) -> float:
    """Mean test success of the run's last ``last_k`` epochs (all of them when it has fewer)."""
    if last_k < 1:
        raise ValueError(f"last_k: must be at least 1, got {last_k}")
    return float(np.nanmean(run.success[-last_k:]))


def stratified_bootstrap(
    strata: list[np.ndarray], statistic: Statistic, n_resamples: int, rng: np.random.Generator
) -> np.ndarray:
    """The statistic on n_resamples resamples; each draws len(s) scores from every stratum s with
    replacement and applies the statistic to all of them together."""
    if not strata or any(np.size(s) == 0 for s in strata):
        raise ValueError("stratified_bootstrap: every stratum needs at least one score")
    columns = [
        np.asarray(s, dtype=float)[rng.integers(0, len(s), size=(n_resamples, len(s)))] for s in strata
    ]
    return statistic(np.concatenate(columns, axis=1))


def bootstrap_interval(
    strata: list[np.ndarray],
    statistic: Statistic,
    n_resamples: int = 2000,
    confidence: float = 0.95,
    rng: np.random.Generator | None = None,
) -> Interval:
    """Point estimate on all scores and the percentile interval over stratified resamples."""
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence: must be in (0, 1), got {confidence}")
    if n_resamples < 1:
        raise ValueError(f"n_resamples: must be at least 1, got {n_resamples}")
    rng = np.random.default_rng(0) if rng is None else rng
    estimate = float(statistic(np.concatenate([np.asarray(s, dtype=float) for s in strata])))
    values = stratified_bootstrap(strata, statistic, n_resamples, rng)
    tail = 100.0 * (1.0 - confidence) / 2.0
    low, high = np.percentile(values, [tail, 100.0 - tail])
    return Interval(estimate, float(low), float(high))


def aggregate(
    runs: list[RunCurve],
    group_by: str = "method",
    last_k: int = 1,
    n_resamples: int = 2000,
    confidence: float = 0.95,
    seed: int = 0,
) -> list[AggregateRow]:
    """Per value of ``group_by`` (``method``, ``observed_points``, ``demo_episodes`` or a DDPGConfig
    field), in first-seen order: the mean and IQM of the runs' scores over all tasks, each with a
    stratified-bootstrap interval."""
    check_group_by(group_by)
    if not runs:
        raise ValueError("aggregate: no runs given")
    by_label: dict[str, list] = {}
    for group in group_curves(runs, group_by=group_by):
        by_label.setdefault(group.label, []).append(group)
    rows = []
    for label, groups in by_label.items():
        strata = [np.array([run_score(run, last_k) for run in group.runs]) for group in groups]
        members = [run for group in groups for run in group.runs]
        lengths = [len(run.epochs) for run in members]
        # One generator per statistic, seeded alike: each interval is reproducible on its own.
        intervals = {
            name: bootstrap_interval(strata, statistic, n_resamples, confidence, np.random.default_rng(seed))
            for name, statistic in (("mean", mean), ("iqm", iqm))
        }
        rows.append(
            AggregateRow(
                group=label,
                tasks=tuple(group.env_id for group in groups),
                runs_per_task=tuple(len(group.runs) for group in groups),
                epochs=(min(lengths), max(lengths)),
                mean=intervals["mean"],
                iqm=intervals["iqm"],
            )
        )
    return rows


def markdown_table(rows: list[AggregateRow], confidence: float = 0.95) -> str:
    percent = f"{100 * confidence:g} %"
    lines = [
        f"| group | tasks | runs | epochs | mean [{percent} CI] | IQM [{percent} CI] |",
        "|---|---|---|---|---|---|",
    ]
    for row in rows:
        epochs = str(row.epochs[0]) if row.epochs[0] == row.epochs[1] else f"{row.epochs[0]}-{row.epochs[1]}"
        lines.append(
            f"| {row.group} | {len(row.tasks)} | {'+'.join(map(str, row.runs_per_task))} | {epochs} | "
            f"{_interval(row.mean)} | {_interval(row.iqm)} |"
        )
    return "\n".join(lines) + "\n"


def _interval(interval: Interval) -> str:
    return f"{interval.estimate:.2f} [{interval.low:.2f}, {interval.high:.2f}]"
