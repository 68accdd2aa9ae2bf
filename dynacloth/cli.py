"""The ``dynacloth`` command line: one entry point with sub-commands."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence

from dynacloth.demos.commands import add_rollout_parser
from dynacloth.demos.dataset_commands import add_demos_parser
from dynacloth.experiments.commands import add_plot_parser, add_report_parser, add_table1_parser
from dynacloth.experiments.sweep.commands import add_aggregate_parser, add_sweep_parser

ParserHook = Callable[[argparse._SubParsersAction], None]


def _optional_hooks() -> list[ParserHook]:
    """Sub-commands whose dependencies (e.g. torch) may be missing; absent ones are left out."""
    hooks: list[ParserHook] = []
    try:
        from dynacloth.training.commands import add_evaluate_parser, add_select_parser, add_train_parser
    except ModuleNotFoundError as error:
        if error.name not in ("torch", "tensorboard"):
            raise
        return hooks
    hooks += [add_train_parser, add_evaluate_parser, add_select_parser]
    return hooks


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="dynacloth", description="Dynamic cloth manipulation on MuJoCo: tasks, demonstrations, agents."
    )
    subparsers = parser.add_subparsers(dest="command", required=True)
    for hook in [
        add_rollout_parser,
        add_demos_parser,
        add_table1_parser,
        add_plot_parser,
        add_sweep_parser,
        add_aggregate_parser,
        add_report_parser,
        *_optional_hooks(),
    ]:
        hook(subparsers)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except (ValueError, FileNotFoundError) as error:
        print(f"dynacloth {args.command}: error: {error}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
