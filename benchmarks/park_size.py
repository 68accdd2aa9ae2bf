"""What parking a run costs: the parked copy's size against the checkpoint's, per part, and the time.

Parks RUN (a run folder with a checkpoint) into a temporary folder twice in a row, as
scripts/park_runs.py does, restores it, and prints: the raw size of the
replay buffer's arrays, their packed size (and the ratio), the rest of the checkpoint (networks,
optimisers, generators), the other files, and the seconds each parking and a restore took. The second
parking writes no episodes file unless the run checkpointed in between: what a repository adds per
parking is state.pt and the episodes collected since the last one.

    python benchmarks/park_size.py runs/sweeps/ablation-v2/sideways-fold/ddpg-demo-her/p8/s0
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from dynacloth.training.checkpoint import CHECKPOINT_FILE, load_torch_file
from dynacloth.training.parking import PARKED_CHECKPOINT_DIR, STATE_FILE, park_run, restore_run


def megabytes(paths: list[Path]) -> float:
    return sum(path.stat().st_size for path in paths) / 1e6


def main(argv: list[str] | None = None) -> float:
    """Prints the figures; returns the packed / raw ratio of the buffer."""
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("run", type=Path)
    args = parser.parse_args(argv)
    checkpoint = args.run / CHECKPOINT_FILE
    if not checkpoint.is_file():
        raise SystemExit(f"park_size: {args.run} holds no {CHECKPOINT_FILE}")
    state = load_torch_file(checkpoint)
    arrays = state["buffer"]["arrays"]
    raw = sum(a.numel() * a.element_size() for a in arrays.values()) / 1e6
    with tempfile.TemporaryDirectory() as scratch:
        parked = Path(scratch) / "parked"
        start = time.perf_counter()
        first = park_run(args.run, parked)
        first_s = time.perf_counter() - start
        start = time.perf_counter()
        second = park_run(args.run, parked)
        second_s = time.perf_counter() - start
        start = time.perf_counter()
        restore_run(parked, Path(scratch) / "restored")
        restore_s = time.perf_counter() - start
        held = parked / PARKED_CHECKPOINT_DIR
        episodes = megabytes(sorted(held.glob("episodes_*.npz")))
        others = [p for p in parked.rglob("*") if p.is_file() and p.parent != held]
        print(f"run: {args.run}, epoch {first.epoch}, {first.episodes} episodes in the buffer")
        print(f"checkpoint.pt: {checkpoint.stat().st_size / 1e6:.1f} MB")
        print(f"buffer arrays: {raw:.1f} MB raw -> {episodes:.1f} MB packed ({episodes / raw:.2f})")
        print(f"state.pt (all but the buffer): {megabytes([held / STATE_FILE]):.1f} MB")
        print(f"other files (policies, demos, params, progress): {megabytes(others):.1f} MB")
        new_episodes = [p.name for p in second.new_files if p.name.startswith("episodes_")]
        print(f"parking: {first_s:.1f} s; again: {second_s:.1f} s (new episodes files: {new_episodes})")
        print(f"restoring: {restore_s:.1f} s")
    return episodes / raw


if __name__ == "__main__":
    main()
