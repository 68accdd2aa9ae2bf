"""The ``table1`` and ``plot`` sub-commands."""

from __future__ import annotations

import argparse
import shutil
import sys
import time
from pathlib import Path
from typing import Any

from dynacloth.demos.randomisation import MODES
from dynacloth.envs.registration import task_entry
from dynacloth.experiments.curves import GROUP_BY_HELP, group_by_argument, group_curves, read_runs
from dynacloth.experiments.table1 import (
    CELLS_IN_PROGRESS,
    CHUNK_EPISODES,
    TASKS,
    Cell,
    Table1Config,
    check_mergeable,
    markdown_table,
    merge_tables,
    missing_cells,
    read_table1,
    run_table1,
    write_table1,
)
from dynacloth.sim.versions import VERSIONS


def add_table1_parser(subparsers: Any) -> argparse.ArgumentParser:
    parser = subparsers.add_parser(
        "table1",
        help="the paper's Table 1: demonstrator success under speed/trajectory randomisation",
        description="Play every task's scripted demonstrator under every randomisation mode; write "
        "table1.json and table1.md (mean ± std over repeats, beside the paper's figures) to --out.",
    )
    parser.add_argument("--episodes", type=int, default=Table1Config.episodes, help="episodes per cell")
    parser.add_argument("--repeats", type=int, default=Table1Config.repeats)
    parser.add_argument(
        "--tasks",
        nargs="+",
        default=list(TASKS),
        type=_task_name,
        metavar="TASK",
        help="task names (default: all three)",
    )
    parser.add_argument("--modes", nargs="+", default=list(MODES), choices=MODES)
    parser.add_argument("--noise", type=float, default=Table1Config.action_noise, help="action noise std")
    parser.add_argument("--seed", type=int, default=Table1Config.seed)
    parser.add_argument("--workers", type=int, default=1, help="processes playing cells side by side")
    parser.add_argument(
        "--version", default=Table1Config.version, choices=VERSIONS, help="environment version to play"
    )
    parser.add_argument(
        "--motion",
        default=Table1Config.motion,
        help="the reference motion each demonstrator plays (default: swing, the version's demonstrator; "
        "e.g. tight-swing for sideways-fold from v1 on)",
    )
    parser.add_argument("--out", type=Path, default=Path("results/table1"))
    parser.add_argument(
        "--update",
        action="store_true",
        help="keep the other cells of the table already in --out; replace only the cells played now",
    )
    parser.add_argument(
        "--resume",
        action="store_true",
        help="continue the table in --out (if any): keep its cells and play only those it lacks; every "
        "cell is written to --out as soon as it is played, and a cell in flight records its progress "
        f"every {CHUNK_EPISODES} episodes in --out/{CELLS_IN_PROGRESS}/, which a resumed cell goes on from",
    )
    parser.add_argument("--no-progress", action="store_true")
    parser.set_defaults(func=run_table1_command)
    return parser


def _task_name(value: str) -> str:
    """A task's command-line name (aliases accepted); the version is --version's."""
    try:
        name = task_entry(value).name
    except ValueError as error:
        raise argparse.ArgumentTypeError(str(error)) from None
    if "/" in value:
        raise argparse.ArgumentTypeError(f"give a task name such as {name!r}, and its version with --version")
    return name


def run_table1_command(args: argparse.Namespace) -> int:
    config = Table1Config(
        episodes=args.episodes,
        repeats=args.repeats,
        tasks=tuple(args.tasks),
        modes=tuple(args.modes),
        action_noise=args.noise,
        seed=args.seed,
        workers=args.workers,
        version=args.version,
        motion=args.motion,
    )
    resuming = args.resume and (args.out / "table1.json").exists()
    kept = read_table1(args.out) if args.update or resuming else None
    if kept is not None:
        check_mergeable(kept[0], config)  # before playing, so a refused update costs nothing
    played: list[Cell] = []

    def table_so_far(cells: list[Cell]) -> tuple[Table1Config, list[Cell]]:
        return merge_tables(kept, (config, cells)) if kept is not None else (config, cells)

    def write_cell(cell: Cell) -> None:
        played.append(cell)
        write_table1(args.out, *table_so_far(played))

    start = time.perf_counter()
    done = kept[1] if resuming and kept is not None else ()
    if done and missing_cells(config, done) == 0:
        print(f"{args.out / 'table1.json'} already holds every cell asked for; nothing to play")
    partial_dir = args.out / CELLS_IN_PROGRESS
    if not args.resume and partial_dir.is_dir():  # a table played afresh goes on from no earlier progress
        shutil.rmtree(partial_dir)
    cells = run_table1(
        config, progress_bar=not args.no_progress, done=done, on_cell=write_cell, partial_dir=partial_dir
    )
    config, cells = table_so_far(cells)
    out = write_table1(args.out, config, cells)
    print(markdown_table(cells), end="")
    print(
        f"wall time {time.perf_counter() - start:.0f} s; wrote {out / 'table1.json'} and {out / 'table1.md'}"
    )
    return 0


def add_plot_parser(subparsers: Any) -> argparse.ArgumentParser:
    parser = subparsers.add_parser(
        "plot",
        help="learning curves of training runs (median over seeds bold, each seed lighter)",
        description="Read progress.csv and params.json of every run under the given folders; write "
        "NAME.png (one subplot per task) and NAME.md (a summary table) to --out.",
    )
    parser.add_argument("runs", nargs="+", type=Path, help="run directories or folders holding them")
    parser.add_argument("--out", type=Path, default=Path("figures"))
    parser.add_argument("--name", default="learning_curves", help="file name stem of the outputs")
    parser.add_argument("--group-by", type=group_by_argument, default="method", help=GROUP_BY_HELP)
    parser.add_argument("--title", default="")
    parser.set_defaults(func=run_plot_command)
    return parser


def run_plot_command(args: argparse.Namespace) -> int:
    from dynacloth.experiments.plot import curve_table, plot_groups  # lazy: matplotlib

    runs, skipped = read_runs(args.runs)
    for reason in skipped:
        print(f"skipped: {reason}", file=sys.stderr)
    if not runs:
        raise ValueError(f"no run under {[str(path) for path in args.runs]} has finished an epoch yet")
    groups = group_curves(runs, group_by=args.group_by)
    figure = plot_groups(groups, args.out / f"{args.name}.png", title=args.title)
    table = curve_table(groups)
    (args.out / f"{args.name}.md").write_text(table)
    print(table, end="")
    print(f"wrote {figure} and {args.out / (args.name + '.md')}")
    return 0


def add_report_parser(subparsers: Any) -> argparse.ArgumentParser:
    parser = subparsers.add_parser(
        "report",
        help="a Markdown report: Table 1, learning curves, the paper's claims checked against our runs",
        description="Write report.md and its figures to --out from a table1 folder and sweep run folders.",
    )
    parser.add_argument("--table1", type=Path, default=Path("results/table1"))
    parser.add_argument("--ablation", nargs="*", type=Path, default=[], help="ablation run folders")
    parser.add_argument("--observation", nargs="*", type=Path, default=[], help="observation-study runs")
    parser.add_argument("--out", type=Path, default=Path("results/report"))
    parser.set_defaults(func=run_report_command)
    return parser


def run_report_command(args: argparse.Namespace) -> int:
    from dynacloth.experiments.report import write_report

    path = write_report(args.out, args.table1, args.ablation, args.observation)
    print(path.read_text(), end="")
    print(f"wrote {path}")
    return 0
