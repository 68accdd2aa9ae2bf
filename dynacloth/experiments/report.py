"""A Markdown report of the paper's experiments from what our runs wrote: Table 1, the learning curves,
and each of the paper's claims checked against the runs that can test it.

A claim is "supported" or "not supported" only when the runs it needs exist; otherwise it is reported as
"not tested" with what is missing. Scores are final test success rates (the mean of the last 3 epochs of
each run), summarised per task by the median over seeds.
"""

from __future__ import annotations

import json
import math
import os
import re
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from dynacloth.experiments.curves import RunCurve, group_curves, read_runs
from dynacloth.experiments.files import write_text_atomically
from dynacloth.training.evaluation_log import anchor_drift_evaluation, policy_evaluation

LAST_EPOCHS = 3
SOLVED = 0.8
"""A task counts as solved by a method when its median final success is at least this."""
UNSOLVED = 0.1
"""... and as not solved when at most this."""
ROUNDING = 1e-9
"""Slack in those comparisons: a mean of test success rates (0.9, 0.7, 0.8) is 0.7999999999999999."""
PAPER_SEEDS = 3
"""Seeds the paper trains of each method and observation space; a cell with fewer is provisional."""
SIGNIFICANCE = 0.05
"""Level of the test behind "randomisation hurts a dynamic task significantly" (the paper's word)."""
TASK_NAMES = {
    "dynacloth/DiagonalFold": "DiagonalFold",
    "dynacloth/SidewaysFold": "SidewaysFold",
    "dynacloth/PlaceOnTable": "PlaceOnTable",
}
"""Tasks by their id without its version: a report's runs all share one version (write_report)."""
STATIC, DYNAMIC = ("dynacloth/DiagonalFold",), ("dynacloth/SidewaysFold", "dynacloth/PlaceOnTable")


def _task_versions(runs: list[RunCurve]) -> dict[str, list[str]]:
    """Each task's (id without version) versions among the runs, sorted."""
    versions: dict[str, set[str]] = {}
    for run in runs:
        task, version = split_version(run.env_id)
        versions.setdefault(task, set()).add(version)
    return {task: sorted(found) for task, found in versions.items()}


def _refuse_mixed_versions(runs: list[RunCurve]) -> None:
    """ValueError if some task's runs are of several versions: a report compares each task's runs on one
    version (tasks may differ: v2 changed the folding tasks only, so its study has PlaceOnTable-v1)."""
    mixed = {task: found for task, found in _task_versions(runs).items() if len(found) > 1}
    if mixed:
        named = "; ".join(
            f"{TASK_NAMES.get(task, task)}: {', '.join(found)}" for task, found in mixed.items()
        )
        raise ValueError(
            f"the runs of a task are of several env versions ({named}): a report compares each task's "
            "runs on one version; give the runs of each version a report of its own"
        )


def _measured_on(runs: list[RunCurve]) -> str:
    """The sentence naming the versions the report's runs are of ("" without versioned runs)."""
    versions = _task_versions(runs)
    if not any(found[0] for found in versions.values()):
        return ""
    if len({found[0] for found in versions.values()}) == 1:
        return f"Runs on the tasks' {next(iter(versions.values()))[0]}.\n\n"
    order = list(TASK_NAMES)
    tasks = sorted(versions, key=lambda task: (order.index(task) if task in order else len(order), task))
    ids = [f"{TASK_NAMES.get(task, task)}-{versions[task][0]}" for task in tasks]
    return f"Runs on {', '.join(ids)}.\n\n"


def split_version(env_id: str) -> tuple[str, str]:
    """("dynacloth/SidewaysFold", "v1") for "dynacloth/SidewaysFold-v1"; (env_id, "") without a version."""
    match = re.fullmatch(r"(.+)-(v\d+)", env_id)
    return (match.group(1), match.group(2)) if match else (env_id, "")


@dataclass(frozen=True)
class Verdict:
    claim: str
    status: str
    """``supported``, ``not supported`` or ``not tested``."""
    evidence: str
    short_of_seeds: bool = False
    """A cell it rests on has fewer than the paper's PAPER_SEEDS seeds: the verdict may yet change."""


Scores = dict[tuple[str, str], list[float]]
"""(env id without its version, method or "N points") -> final success of each seed."""


def final_scores(runs: list[RunCurve], group_by: str) -> Scores:
    scores: Scores = {}
    for group in group_curves(runs, group_by=group_by):
        finals = [float(np.mean(run.success[-LAST_EPOCHS:])) for run in group.runs]
        scores[(split_version(group.env_id)[0], group.label)] = finals
    return scores


def _median(scores: Scores, task: str, label: str) -> float | None:
    values = scores.get((task, label))
    return None if not values else float(np.median(values))


def _describe(scores: Scores, cells: list[tuple[str, str]]) -> str:
    parts = []
    for task, label in cells:
        value = _median(scores, task, label)
        name = TASK_NAMES.get(task, task)
        if value is None:
            parts.append(f"{name} {label}: no runs")
            continue
        seeds = len(scores[(task, label)])
        short = f" ({seeds} of {PAPER_SEEDS} seeds)" if seeds < PAPER_SEEDS else ""
        parts.append(f"{name} {label}: {value:.2f}{short}")
    return "; ".join(parts)


def _short_of_seeds(scores: Scores, cells: list[tuple[str, str]]) -> bool:
    return any(len(scores.get(cell, [])) < PAPER_SEEDS for cell in cells)


def _check(claim: str, cells: list[tuple[str, str]], scores: Scores, test: Callable[[list[float]], bool]):
    values = [_median(scores, task, label) for task, label in cells]
    if any(value is None for value in values):
        missing = [cell for cell, value in zip(cells, values, strict=True) if value is None]
        present = [cell for cell, value in zip(cells, values, strict=True) if value is not None]
        names = ", ".join(f"{TASK_NAMES.get(task, task)} {label}" for task, label in missing)
        evidence = f"no runs of {names}"
        if present:
            evidence += "; median final success so far: " + _describe(scores, present)
        return Verdict(claim, "not tested", evidence)
    status = "supported" if test([v for v in values if v is not None]) else "not supported"
    evidence = "median final success: " + _describe(scores, cells)
    return Verdict(claim, status, evidence, short_of_seeds=_short_of_seeds(scores, cells))


def method_claims(scores: Scores) -> list[Verdict]:
    every = list(STATIC + DYNAMIC)
    return [
        _check(
            "DDPG alone solves no task",
            [(t, "ddpg") for t in every],
            scores,
            lambda v: max(v) <= UNSOLVED + ROUNDING,
        ),
        _check(
            "Without HER (DDPG + demonstrations) no task is solved",
            [(t, "ddpg-demo") for t in every],
            scores,
            lambda v: max(v) <= UNSOLVED + ROUNDING,
        ),
        _check(
            "DDPG + HER solves the static task",
            [(t, "ddpg-her") for t in STATIC],
            scores,
            lambda v: min(v) >= SOLVED - ROUNDING,
        ),
        _check(
            "DDPG + HER does not solve the dynamic tasks",
            [(t, "ddpg-her") for t in DYNAMIC],
            scores,
            lambda v: max(v) < SOLVED - ROUNDING,
        ),
        _check(
            "DDPG + HER + demonstrations solves all three tasks",
            [(t, "ddpg-demo-her") for t in every],
            scores,
            lambda v: min(v) >= SOLVED - ROUNDING,
        ),
    ]


def observation_claims(scores: Scores) -> list[Verdict]:
    # Every task is a cell of the claim, so a task without runs makes it "not tested", by name.
    tasks = list(STATIC + DYNAMIC)
    verdicts = []
    for fewer in ("4 points", "12 points"):
        cells = [(t, label) for t in tasks for label in ("8 points", fewer)]
        verdicts.append(
            _check(
                f"8 observed points do at least as well as {fewer[:-7]} on every task",
                cells,
                scores,
                lambda v: all(v[i] >= v[i + 1] - ROUNDING for i in range(0, len(v), 2)),
            )
        )
    return verdicts


def table1_claims(summary: dict[str, dict[str, dict[str, float]]]) -> list[Verdict]:
    def cell(mode: str, task: str) -> dict[str, float] | None:
        return summary.get(mode, {}).get(task)

    def rate(mode: str, task: str) -> float | None:
        return (cell(mode, task) or {}).get("mean")

    verdicts = []
    for task, floor in (("diagonal-fold", 0.95), ("sideways-fold", 0.95), ("place-on-table", 0.5)):
        value = rate("none", task)
        status = "not tested" if value is None else ("supported" if value >= floor else "not supported")
        verdicts.append(
            Verdict(
                f"Without randomisation the {task} demonstrator succeeds >= {floor:.0%}",
                status,
                "no Table 1 cell" if value is None else f"measured {value:.2f}",
            )
        )
    modes = ("speed", "trajectory", "speed+trajectory")
    base = rate("none", "diagonal-fold")
    drops = [
        None if base is None or rate(m, "diagonal-fold") is None else base - rate(m, "diagonal-fold")
        for m in modes
    ]
    if base is None or any(d is None for d in drops):
        verdicts.append(
            Verdict("Randomisation leaves the static task nearly untouched", "not tested", "cells missing")
        )
    else:
        verdicts.append(
            Verdict(
                "Randomisation leaves the static task nearly untouched (drop <= 5 points)",
                "supported" if max(drops) <= 0.05 else "not supported",
                "drops: " + ", ".join(f"{m} {d:+.2f}" for m, d in zip(modes, drops, strict=True)),
            )
        )
    for task in ("sideways-fold", "place-on-table"):
        cells = [cell(m, task) for m in ("none", *modes)]
        if any(c is None or "episodes" not in c for c in cells):
            verdicts.append(
                Verdict(f"Randomisation hurts {task} significantly", "not tested", "cells missing")
            )
            continue
        base, *others = cells
        tests = [drop_p_value(base, other) for other in others]
        verdicts.append(
            Verdict(
                f"Speed and trajectory randomisation hurt {task} significantly (each mode: one-sided "
                f"two-proportion z-test, p < {SIGNIFICANCE})",
                "supported" if max(tests) < SIGNIFICANCE else "not supported",
                "drops: "
                + ", ".join(
                    f"{m} {base['mean'] - o['mean']:+.2f} (p {p:.2g})"
                    for m, o, p in zip(modes, others, tests, strict=True)
                ),
            )
        )
    return verdicts


def drop_p_value(base: dict[str, float], other: dict[str, float]) -> float:
    """One-sided p-value of "other's success rate is lower than base's", from the pooled episodes of each
    cell (a two-proportion z-test; its normal approximation holds for Table 1's 150-300 episodes a cell)."""
    n0, n1 = base["episodes"], other["episodes"]
    pooled = (base["mean"] * n0 + other["mean"] * n1) / (n0 + n1)
    se = math.sqrt(pooled * (1.0 - pooled) * (1.0 / n0 + 1.0 / n1))
    drop = base["mean"] - other["mean"]
    if se == 0.0:  # both cells all successes or all failures: no drop at all
        return 1.0
    return 0.5 * math.erfc(drop / se / math.sqrt(2.0))


def _verdict_table(verdicts: list[Verdict]) -> str:
    lines = ["| claim (paper) | our runs | evidence |", "|---|---|---|"]
    lines += [f"| {v.claim} | **{v.status}** | {v.evidence} |" for v in verdicts]
    return "\n".join(lines) + "\n"


def _compute_table(runs: list[RunCurve]) -> str:
    lines = ["| run | epochs | env steps | wall time | CPU time |", "|---|---|---|---|---|"]
    for run in runs:
        steps = run.env_steps[-1] if len(run.env_steps) else float("nan")
        epochs = f"{len(run.epochs)}" if run.finished else f"{len(run.epochs)} of {run.planned_epochs}"
        cpu = "not recorded" if run.cpu_seconds is None else f"{run.cpu_seconds / 3600:.2f} h"
        lines.append(
            f"| `{run.run_dir}` | {epochs} | {steps:,.0f} | {run.wall_seconds / 3600:.2f} h | {cpu} |"
        )
    wall = sum(run.wall_seconds for run in runs) / 3600
    steps = sum(run.env_steps[-1] for run in runs if len(run.env_steps) and not math.isnan(run.env_steps[-1]))
    timed = [run.cpu_seconds for run in runs if run.cpu_seconds is not None]
    total = f"Total: {wall:.1f} h of wall time and {steps:,.0f} env steps over {len(runs)} runs"
    if timed:
        total += f"; {sum(timed) / 3600:.1f} h of CPU time ({len(timed)} of the runs record it)"
    return "\n".join(lines) + f"\n\n{total}.\n"


def _evaluation_table(runs: list[RunCurve], policy: str = "best_policy.pt") -> str | None:
    """The recorded evaluations of the runs' best policies (or of the policy file named `policy`) on
    fresh episodes (``dynacloth evaluate --save``), a row per run and the median over the seeds of each
    task, method and observation size; None when no run has one."""
    which = policy.removesuffix("_policy.pt")
    lines = [
        f"| run | task | method | points | seed | {which} policy's epoch "
        "| success on fresh episodes (95 % CI) "
        "| anchor points moved (median); successes that moved them beyond the goal threshold |",
        "|---|---|---|---|---|---|---|---|",
    ]
    groups: dict[tuple[str, str, str], list[float]] = {}
    for run in runs:
        entry = policy_evaluation(run.run_dir, policy)
        if entry is None:
            continue
        task = TASK_NAMES.get(split_version(run.env_id)[0], run.env_id)
        points = "" if run.observed_points is None else str(run.observed_points)
        lines.append(
            f"| `{run.run_dir}` | {task} | {run.method} | {points} | {run.seed} | {entry['policy_epoch']} | "
            f"{entry['success_rate']:.2f} ({entry['ci_low']:.2f}-{entry['ci_high']:.2f}) on "
            f"{entry['episodes']}, seed {entry['seed']} | {_anchor_cell(run.run_dir, policy)} |"
        )
        groups.setdefault((task, run.method, points), []).append(entry["success_rate"])
    if not groups:
        return None
    medians = [
        f"{task} {method}" + (f" ({points} points)" if points else "") + f": {np.median(values):.2f} over "
        f"{len(values)} seed{'s' if len(values) > 1 else ''}"
        for (task, method, points), values in sorted(groups.items())
    ]
    return "\n".join(lines) + "\n\nMedian over seeds: " + "; ".join(medians) + ".\n"


def _anchor_cell(run_dir: Path, policy: str) -> str:
    entry = anchor_drift_evaluation(run_dir, policy)
    if entry is None:
        return "-"
    solved = round(entry["success_rate"] * entry["episodes"])
    return (
        f"{100 * entry['anchor_drift_median']:.1f} cm; {entry['drifted_successes']} of {solved} "
        f"(on {entry['episodes']}, seed {entry['seed']})"
    )


def write_report(
    out_dir: str | os.PathLike[str],
    table1_dir: str | os.PathLike[str] | None = None,
    ablation: list[str | Path] | None = None,
    observation: list[str | Path] | None = None,
) -> Path:
    """Write ``report.md`` (and its figures) to out_dir; returns the report's path."""
    from dynacloth.experiments.plot import plot_groups  # lazy: matplotlib

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    sections = ["# dynacloth: the paper's experiments, reproduced\n"]
    verdicts: list[Verdict] = []
    if table1_dir is not None and (Path(table1_dir) / "table1.json").is_file():
        record = json.loads((Path(table1_dir) / "table1.json").read_text())
        sections.append(
            "## Table 1: scripted demonstrators\n\n" + (Path(table1_dir) / "table1.md").read_text()
        )
        verdicts += table1_claims(record["summary"])
    else:
        sections.append(
            "## Table 1: scripted demonstrators\n\nNo Table 1 results (run `dynacloth table1`).\n"
        )
        verdicts += table1_claims({})
    all_runs: list[RunCurve] = []
    for title, paths, group_by, name in (
        ("Ablation", ablation, "method", "ablation"),
        ("Observation study", observation, "observed_points", "observation"),
    ):
        runs, skipped = read_runs(list(paths)) if paths else ([], [])
        for reason in skipped:
            warnings.warn(f"{title}: skipped {reason}", stacklevel=2)
        if not runs:
            sections.append(
                f"## {title}\n\n" + ("No run has finished an epoch yet.\n" if paths else "No runs given.\n")
            )
            scores: Scores = {}
        else:
            seen = {run.run_dir.resolve() for run in all_runs}
            all_runs += [run for run in runs if run.run_dir.resolve() not in seen]
            _refuse_mixed_versions(all_runs)
            figure = plot_groups(group_curves(runs, group_by=group_by), out / f"{name}.png", title=title)
            sections.append(f"## {title}\n\n![{title}]({figure.name})\n")
            scores = final_scores(runs, group_by)
        verdicts += method_claims(scores) if group_by == "method" else observation_claims(scores)
    measured_on = _measured_on(all_runs)
    sections.append("## The paper's claims against our runs\n\n" + measured_on + _verdict_table(verdicts))
    caveat = ""
    unfinished = [run for run in all_runs if not run.finished]
    if unfinished:
        caveat = (
            f" {len(unfinished)} of {len(all_runs)} runs stopped before their planned epochs (see Compute): "
            "verdicts that rest on them are provisional."
        )
    short = [v for v in verdicts if v.short_of_seeds]
    if short:
        caveat += (
            f" Verdicts resting on a cell of fewer than the paper's {PAPER_SEEDS} seeds ({len(short)} of "
            f"{len(verdicts)}, their seeds named in the evidence) are provisional too."
        )
    sections.append(
        f"A task is solved when its median final success (mean of the last {LAST_EPOCHS} epochs of each "
        f"seed) is >= {SOLVED}, and not solved when <= {UNSOLVED}.{caveat}\n"
    )
    evaluations = _evaluation_table(all_runs)
    if evaluations is not None:
        sections.append(
            "## Best policies on fresh episodes\n\n"
            "Each run's best policy (by its test success), played without noise on fresh episodes by "
            "`dynacloth evaluate --save`: a steadier score than the last epochs' 10 test episodes. "
            "The anchor points are the cloth points the task's fold leaves where they were (none on "
            "Placing); a success that moved them beyond the goal threshold reached the goals by moving "
            "the whole cloth, not by folding it.\n\n" + evaluations
        )
    selected = _evaluation_table(all_runs, policy="selected_policy.pt")
    if selected is not None:
        sections.append(
            "## Selected policies on fresh episodes\n\n"
            "Each run's policy chosen by `dynacloth select` (its last epoch and its epochs of highest test "
            "success, played on validation episodes that no evaluation plays), evaluated as above.\n\n"
            + selected
        )
    if all_runs:
        sections.append("## Compute\n\n" + _compute_table(all_runs))
    return write_text_atomically(out / "report.md", "\n".join(sections))
