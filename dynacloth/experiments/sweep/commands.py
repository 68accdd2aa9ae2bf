"""The ``sweep`` and ``aggregate`` sub-commands.

Each parser sets ``func``: a handler taking the parsed namespace and returning an exit code.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import shutil
import sys
import time
from pathlib import Path
from typing import Any

from dynacloth.experiments.curves import GROUP_BY_HELP, group_by_argument, read_runs

DEFAULT_SWEEP_OUT = Path("runs/sweeps")


def add_sweep_parser(subparsers: Any) -> argparse.ArgumentParser:
    parser = subparsers.add_parser(
        "sweep",
        help="train every run of a sweep file (tasks x methods x seeds x ...), resuming unfinished ones",
        description="Expand a TOML sweep file into runs and train each one into its own run folder under "
        "OUT/NAME; finished runs are skipped, unfinished ones resume from their checkpoint, a failing run "
        "does not stop the others. Writes OUT/NAME/sweep_summary.json. See docs/experiments.md.",
    )
    parser.add_argument("sweep_file", type=Path, help="sweep file, e.g. experiments/ablation.toml")
    parser.add_argument(
        "--engine", choices=("ray", "local"), default=None, help="default: ray if installed, else local"
    )
    parser.add_argument("--address", default=None, help="Ray cluster address (default: a local Ray)")
    parser.add_argument("--num-cpus", type=int, default=None, help="CPUs of a local Ray (default: all)")
    parser.add_argument(
        "--epochs", type=int, default=None, help="n_epochs of every run (default: the file's)"
    )
    parser.add_argument(
        "--max-hours-per-run",
        type=float,
        default=None,
        help="wall-time budget per run over all invocations (default: the file's; none: no limit)",
    )
    parser.add_argument("--out", type=Path, default=DEFAULT_SWEEP_OUT, help="folder holding sweep folders")
    parser.add_argument(
        "--only",
        action="append",
        default=[],
        metavar="FIELD=VALUE[,VALUE...]",
        help="train only the runs whose task, method, observed_points, seed or grid field has one of these "
        "values (repeatable; every filter must match), e.g. --only method=ddpg-demo-her --only seed=0,1",
    )
    parser.add_argument(
        "--kept",
        type=Path,
        default=None,
        metavar="DIR",
        help="a folder of kept runs in the same layout as --out (scripts/keep_runs.py's copies, e.g. "
        "results/sweeps): a run finished there but not under --out is read back, not trained again",
    )
    parser.add_argument("--dry-run", action="store_true", help="list the runs and their state; train nothing")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.set_defaults(func=run_sweep_command)
    return parser


def run_sweep_command(args: argparse.Namespace) -> int:
    from dynacloth.experiments.sweep.config import load_sweep
    from dynacloth.experiments.sweep.engine import choose_engine, run_sweep
    from dynacloth.experiments.sweep.plan import expand_sweep, select_runs, use_kept_runs
    from dynacloth.experiments.sweep.summary import summary_table, write_summary

    sweep = load_sweep(args.sweep_file)
    # The sweep file's `register` modules import from the current directory, as under `python -m` and
    # as in the workers of a local Ray (which start in the driver's directory).
    if os.getcwd() not in sys.path:
        sys.path.insert(0, os.getcwd())
    if args.epochs is not None and args.epochs < 0:
        raise ValueError(f"--epochs: must be non-negative, got {args.epochs}")
    specs = expand_sweep(sweep, args.out, epochs=args.epochs, max_hours_per_run=args.max_hours_per_run)
    specs = select_runs(specs, args.only)
    sweep_dir = args.out.resolve() / sweep.name
    kept_dir = None if args.kept is None else args.kept.resolve() / sweep.name
    if kept_dir is not None:
        if kept_dir == sweep_dir:
            raise ValueError("--kept: must be another folder than --out")
        specs = use_kept_runs(specs, kept_dir)
    if args.dry_run:
        print(plan_table(specs, kept_dir), end="")
        print(f"{len(specs)} runs under {sweep_dir}")
        return 0
    engine, note = choose_engine(args.engine)
    if note is not None:
        print(f"note: {note}")
    if args.address is not None and engine != "ray":
        raise ValueError("--address needs --engine ray")
    sweep_dir.mkdir(parents=True, exist_ok=True)
    if args.sweep_file.resolve() != (sweep_dir / "sweep.toml").resolve():
        shutil.copyfile(args.sweep_file, sweep_dir / "sweep.toml")  # what the runs were made from
    start = time.perf_counter()
    try:
        statuses = run_sweep(
            specs, engine, address=args.address, num_cpus=args.num_cpus, progress_bar=not args.no_progress
        )
    except KeyboardInterrupt:
        print("\ninterrupted: every run keeps its last checkpoint; rerun the same command to resume")
        return 130
    meta = {
        "sweep": sweep.name,
        "sweep_file": str(args.sweep_file.resolve()),
        "engine": engine,
        "address": args.address,
        "only": args.only,
        "kept": None if kept_dir is None else str(kept_dir),
        "epochs": specs[0].config.n_epochs if specs else sweep.epochs,
        "max_seconds_per_run": specs[0].max_seconds if specs else None,
        "wall_seconds": time.perf_counter() - start,
    }
    path = write_summary(sweep_dir, statuses, meta)
    print(summary_table(statuses), end="")
    print(f"wrote {path}")
    return 1 if any(status.status == "failed" for status in statuses) else 0


def plan_table(specs: list, kept_dir: Path | None = None) -> str:
    """Markdown: every run with its env, what it asks a scheduler for, and how far it already is (a run
    read back from ``kept_dir`` is "finished, kept")."""
    from dynacloth.experiments.sweep.run import is_finished, progress_rows
    from dynacloth.experiments.sweep.status import read_status

    lines = ["| run | env | env kwargs | cpus | gpus | state |", "|---|---|---|---|---|---|"]
    for spec in specs:
        status = read_status(spec.run_dir)
        if is_finished(spec, status):
            state = (
                "finished, kept"
                if kept_dir is not None and spec.run_dir.is_relative_to(kept_dir)
                else "finished"
            )
        elif status is not None:
            epochs = max(status.epochs, len(progress_rows(spec.run_dir)))  # a live run is further on
            state = f"{status.status}, {epochs}/{spec.config.n_epochs} epochs"
        else:
            state = "new"
        lines.append(
            f"| {spec.name} | {spec.env_id} | {spec.env_kwargs} | {spec.num_cpus} | {spec.num_gpus} "
            f"| {state} |"
        )
    return "\n".join(lines) + "\n"


def add_aggregate_parser(subparsers: Any) -> argparse.ArgumentParser:
    parser = subparsers.add_parser(
        "aggregate",
        help="mean and IQM of final test success over seeds and tasks, with stratified-bootstrap CIs",
        description="Score every run under the given folders by its final test success (the mean of its "
        "last --last-k epochs) and print, per group, the mean and interquartile mean over all runs with "
        "percentile intervals of a bootstrap that resamples runs within each task.",
    )
    parser.add_argument("runs", nargs="+", type=Path, help="run directories or folders holding them")
    parser.add_argument("--group-by", type=group_by_argument, default="method", help=GROUP_BY_HELP)
    parser.add_argument(
        "--last-k", type=int, default=1, help="score = mean test success of the last k epochs"
    )
    parser.add_argument("--resamples", type=int, default=2000, help="bootstrap resamples")
    parser.add_argument("--confidence", type=float, default=0.95)
    parser.add_argument("--seed", type=int, default=0, help="seed of the bootstrap's generator")
    parser.add_argument("--json", type=Path, default=None, help="also write the table as JSON here")
    parser.set_defaults(func=run_aggregate_command)
    return parser


def run_aggregate_command(args: argparse.Namespace) -> int:
    from dynacloth.experiments.aggregate import aggregate, markdown_table

    runs, skipped = read_runs(args.runs)
    for reason in skipped:
        print(f"skipped: {reason}", file=sys.stderr)
    rows = aggregate(
        runs,
        group_by=args.group_by,
        last_k=args.last_k,
        n_resamples=args.resamples,
        confidence=args.confidence,
        seed=args.seed,
    )
    print(markdown_table(rows, args.confidence), end="")
    print(f"{len(runs)} runs; score: mean test success of the last {args.last_k} epoch(s)")
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps([dataclasses.asdict(row) for row in rows], indent=2) + "\n")
        print(f"wrote {args.json}")
    return 0
