"""Carry unfinished training runs across machines in a committed folder (results/parked/), and back.

A run folder under runs/ is lost with its machine; a run longer than a machine lives is lost with it.
`park` writes every unfinished run under SOURCE that has a checkpoint into DEST, in the same folder
layout (see dynacloth/training/parking.py: a few MB of state a parking, plus the replay-buffer episodes
added since the last parking), and removes DEST's copies of runs that have finished. `restore` writes
every parked run under DEST back into a run folder under SOURCE, checkpoint included, unless that folder
holds the run at the same or a later epoch; `dynacloth sweep` (or `train --resume`) then continues it.

    python scripts/park_runs.py park runs/sweeps/ablation-v2 results/parked/ablation-v2
    python scripts/park_runs.py restore results/parked/ablation-v2 runs/sweeps/ablation-v2
"""

from __future__ import annotations

import argparse
import shutil
from pathlib import Path

from dynacloth.experiments.curves import read_run
from dynacloth.training.checkpoint import CHECKPOINT_FILE
from dynacloth.training.logger import PROGRESS_FILE, read_progress
from dynacloth.training.parking import PARKED_CHECKPOINT_DIR, STATE_FILE, park_run, restore_run


def _finished(run: Path) -> bool:
    """Whether the run has all its planned epochs; a run in its first epoch (its checkpoint holds that
    epoch's row, progress.csv none yet) has not."""
    progress = run / PROGRESS_FILE
    return progress.is_file() and bool(read_progress(progress)) and read_run(run).finished


def park_all(source: Path, dest: Path) -> None:
    for checkpoint in sorted(source.rglob(CHECKPOINT_FILE)):
        run = checkpoint.parent
        parked = dest / run.relative_to(source)
        if _finished(run):
            if parked.exists():
                shutil.rmtree(parked)
                print(f"{run}: finished; removed its parked copy {parked}")
            continue
        result = park_run(run, parked)
        size = sum(path.stat().st_size for path in result.new_files) / 1e6
        print(
            f"{run} -> {parked}: epoch {result.epoch}, {result.episodes} episodes; "
            f"{len(result.new_files)} files written, {size:.1f} MB"
        )


def restore_all(parked_root: Path, runs_root: Path) -> None:
    for state in sorted(parked_root.rglob(f"{PARKED_CHECKPOINT_DIR}/{STATE_FILE}")):
        parked = state.parent.parent
        run = runs_root / parked.relative_to(parked_root)
        wrote = restore_run(parked, run)
        print(f"{parked} -> {run}" if wrote else f"{run}: holds this run at the parked epoch or later; left")


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("action", choices=("park", "restore"))
    parser.add_argument("source", type=Path, help="park: run folders; restore: parked runs")
    parser.add_argument("dest", type=Path, help="park: parked runs; restore: run folders")
    args = parser.parse_args()
    if not args.source.is_dir():
        if args.action == "restore":
            print(f"park_runs: nothing parked under {args.source}")
            return
        raise SystemExit(f"park_runs: no such folder: {args.source}")
    if args.action == "park":
        park_all(args.source, args.dest)
    else:
        restore_all(args.source, args.dest)


if __name__ == "__main__":
    main()
