"""The ``table1`` sub-command."""

from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import Any

from dynacloth.demos.randomisation import MODES
from dynacloth.experiments.table1 import TASKS, Table1Config, markdown_table, run_table1, write_table1


def add_table1_parser(subparsers: Any) -> argparse.ArgumentParser:
    parser = subparsers.add_parser(
        "table1",
        help="the paper's Table 1: demonstrator success under speed/trajectory randomisation",
        description="Play every task's scripted demonstrator under every randomisation mode; write "
        "table1.json and table1.md (mean ± std over repeats, beside the paper's figures) to --out.",
    )
    parser.add_argument("--episodes", type=int, default=Table1Config.episodes, help="episodes per cell")
    parser.add_argument("--repeats", type=int, default=Table1Config.repeats)
    parser.add_argument("--tasks", nargs="+", default=list(TASKS), choices=TASKS)
    parser.add_argument("--modes", nargs="+", default=list(MODES), choices=MODES)
    parser.add_argument("--noise", type=float, default=Table1Config.action_noise, help="action noise std")
    parser.add_argument("--seed", type=int, default=Table1Config.seed)
    parser.add_argument("--workers", type=int, default=1, help="processes playing cells side by side")
    parser.add_argument("--out", type=Path, default=Path("results/table1"))
    parser.add_argument("--no-progress", action="store_true")
    parser.set_defaults(func=run_table1_command)
    return parser


def run_table1_command(args: argparse.Namespace) -> int:
    config = Table1Config(
        episodes=args.episodes,
        repeats=args.repeats,
        tasks=tuple(args.tasks),
        modes=tuple(args.modes),
        action_noise=args.noise,
        seed=args.seed,
        workers=args.workers,
    )
    start = time.perf_counter()
    cells = run_table1(config, progress_bar=not args.no_progress)
    out = write_table1(args.out, config, cells)
    print(markdown_table(cells), end="")
    print(
        f"wall time {time.perf_counter() - start:.0f} s; wrote {out / 'table1.json'} and {out / 'table1.md'}"
    )
    return 0
