"""An unfinished run as files a git repository can carry to another machine, and back into a run folder.

A run folder's checkpoint.pt holds the whole replay buffer, so it grows by every epoch's episodes and is
rewritten whole at each epoch. A parked run splits it: ``checkpoint/state.pt`` holds everything but the
buffer's arrays (networks, optimisers, generators, counters: 6.9 MB with the paper's networks), and
the buffer's episodes lie in ``checkpoint/episodes_A-B.npz`` files of slots [A, B), compressed
losslessly. Until the buffer first fills, its slots are only ever appended to, so parking the run
again writes one new episodes file for the slots filled since and leaves the earlier ones as they are:
a repository that commits each parking holds each episode once.
Besides the checkpoint, a parked run holds what a resume reads (params.json, progress.csv, demos.npz,
the best and last policies) and the epoch policies that ``dynacloth select`` may still choose (see
kept_epoch_policies). Restoring writes checkpoint.pt back, and ``dynacloth train --resume`` (or the
sweep) continues the run as if it had never moved.
"""

from __future__ import annotations

import json
import lzma
import os
import shutil
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
import torch

from dynacloth.experiments.files import copy_file_atomically
from dynacloth.training.checkpoint import (
    BEST_POLICY_FILE,
    CHECKPOINT_FILE,
    EPOCH_POLICIES_DIR,
    LAST_POLICY_FILE,
    atomic_torch_save,
    load_torch_file,
)
from dynacloth.training.logger import PROGRESS_FILE
from dynacloth.training.select import (
    DEFAULT_CANDIDATES,
    policy_files_by_epoch,
    ranked_candidates,
    tested_epochs,
)

PARKED_CHECKPOINT_DIR = "checkpoint"
STATE_FILE = "state.pt"
RUN_FILES = (
    "params.json",
    PROGRESS_FILE,
    "demos.npz",
    BEST_POLICY_FILE,
    LAST_POLICY_FILE,
    "evaluations.json",
    "sweep_status.json",
)
"""What is copied of a run besides its checkpoint and epoch policies, where the run has it (the sweep's
status file keeps the wall time a per-run budget counts)."""


class Parked(NamedTuple):
    epoch: int
    """Completed epochs in the parked checkpoint."""
    episodes: int
    """Episodes in its replay buffer."""
    new_files: list[Path]
    """Files written by this call (unchanged ones are left as they were)."""


def _episodes_name(start: int, stop: int) -> str:
    return f"episodes_{start:06d}-{stop:06d}.npz"


def _episode_files(checkpoint_dir: Path) -> list[tuple[int, int, Path]]:
    """(start, stop, path) of the parked episodes files, by start."""
    found = []
    for path in checkpoint_dir.glob("episodes_*.npz"):
        start, stop = path.stem.removeprefix("episodes_").split("-")
        found.append((int(start), int(stop), path))
    return sorted(found)


def _pack(array: np.ndarray) -> np.ndarray:
    """A float32 array of episodes, losslessly as lzma bytes: each dimension's values over time side by
    side, split into byte planes, so that lzma finds the slowly changing sign and exponent bytes (0.47
    of the raw size on a SidewaysFold-v2 run's buffer: benchmarks/park_size.py)."""
    if array.dtype != np.float32:
        raise TypeError(f"parked episodes are float32, got {array.dtype}")
    by_dimension = np.moveaxis(array, -1, 0) if array.ndim == 3 else array
    planes = np.ascontiguousarray(by_dimension).view(np.uint8).reshape(-1, 4).T
    return np.frombuffer(lzma.compress(np.ascontiguousarray(planes).tobytes()), dtype=np.uint8)


def _unpack(packed: np.ndarray, shape: tuple[int, ...]) -> np.ndarray:
    by_dimension_shape = (shape[-1], *shape[:-1]) if len(shape) == 3 else shape
    planes = np.frombuffer(lzma.decompress(packed.tobytes()), dtype=np.uint8).reshape(4, -1)
    by_dimension = np.ascontiguousarray(planes.T).view(np.float32).reshape(by_dimension_shape)
    return np.ascontiguousarray(np.moveaxis(by_dimension, 0, -1) if len(shape) == 3 else by_dimension)


def write_episodes(path: Path, arrays: dict[str, np.ndarray]) -> None:
    packed = {key: _pack(a) for key, a in arrays.items()}
    shapes = {f"{key}.shape": np.asarray(a.shape, dtype=np.int64) for key, a in arrays.items()}
    temporary = path.with_name(path.name + ".tmp.npz")
    np.savez(temporary, **packed, **shapes)
    os.replace(temporary, path)


def read_episodes(path: Path) -> dict[str, np.ndarray]:
    with np.load(path) as stored:
        keys = [name for name in stored.files if not name.endswith(".shape")]
        return {key: _unpack(stored[key], tuple(stored[f"{key}.shape"])) for key in keys}


def _run_identity(folder: Path) -> tuple[Any, ...] | None:
    """Which run a folder holds: its params.json's start time (to the second), env and config."""
    path = folder / "params.json"
    if not path.is_file():
        return None
    params = json.loads(path.read_text())
    return params.get("started"), params.get("env_id"), json.dumps(params.get("config"), sort_keys=True)


def kept_epoch_policies(run_dir: Path, progress_file: Path, count: int = DEFAULT_CANDIDATES) -> list[Path]:
    """The epoch policies that select_policy(count) may still choose once the run has finished, by the
    tested epochs of progress_file: the count - 1 best-tested epochs so far (an epoch outside them now
    stays outside, since later epochs only add rivals) and the last tested one, which selection always
    plays if the run ends here."""
    if not progress_file.is_file():
        return []
    chosen = ranked_candidates(tested_epochs(progress_file), policy_files_by_epoch(run_dir), count)
    return [c.policy_file for c in chosen if c.policy_file.parent.name == EPOCH_POLICIES_DIR]


def park_run(run_dir: Path, parked_dir: Path, candidate_count: int = DEFAULT_CANDIDATES) -> Parked:
    """Write (or bring up to date) run_dir's parked copy in parked_dir. A parked copy of another run (its
    params.json names another start, env or config) is replaced."""
    checkpoint_path = run_dir / CHECKPOINT_FILE
    if not checkpoint_path.is_file():
        raise FileNotFoundError(f"{run_dir} holds no {CHECKPOINT_FILE} to park")
    if parked_dir.exists() and _run_identity(parked_dir) != _run_identity(run_dir):
        shutil.rmtree(parked_dir)
    target = parked_dir / PARKED_CHECKPOINT_DIR
    target.mkdir(parents=True, exist_ok=True)
    state = load_torch_file(checkpoint_path)
    buffer = state["buffer"]
    arrays: dict[str, torch.Tensor] = buffer["arrays"]
    size, max_episodes = int(buffer["size"]), int(buffer["max_episodes"])
    new_files: list[Path] = []

    # Slots below `kept_until` are parked already and unchanged; the rest goes to one new file.
    existing = _episode_files(target)
    kept_until = 0
    if size < max_episodes:  # never filled, so never overwritten: earlier files still hold their slots
        for start, stop, path in existing:
            if start != kept_until or stop > size or not _same_episodes(path, arrays, start, stop):
                break
            kept_until = stop
    for _start, stop, path in existing:
        if stop > kept_until:
            path.unlink()
    if size > kept_until:
        path = target / _episodes_name(kept_until, size)
        write_episodes(path, {k: a[kept_until:size].numpy() for k, a in arrays.items()})
        new_files.append(path)

    without_arrays = {**state, "buffer": {**buffer, "arrays": {}}}
    atomic_torch_save(without_arrays, target / STATE_FILE)
    new_files.append(target / STATE_FILE)

    for name in RUN_FILES:
        if (run_dir / name).is_file():
            copy_file_atomically(run_dir / name, parked_dir / name)
            new_files.append(parked_dir / name)
    # A run parked while it trains may be appending a row: keep whole rows only (a resume drops rows
    # past its checkpoint anyway).
    if (parked_dir / PROGRESS_FILE).is_file():
        progress = (parked_dir / PROGRESS_FILE).read_bytes()
        (parked_dir / PROGRESS_FILE).write_bytes(progress[: progress.rfind(b"\n") + 1])
    wanted = {path.name for path in kept_epoch_policies(run_dir, parked_dir / PROGRESS_FILE, candidate_count)}
    policies = parked_dir / EPOCH_POLICIES_DIR
    policies.mkdir(exist_ok=True)
    for path in policies.glob("epoch_*.pt"):
        if path.name not in wanted:
            path.unlink()
    for name in sorted(wanted):
        source, copy = run_dir / EPOCH_POLICIES_DIR / name, policies / name
        if not copy.is_file() or copy.read_bytes() != source.read_bytes():
            copy_file_atomically(source, copy)
            new_files.append(copy)
    return Parked(int(state["epoch"]), size, new_files)


def _same_episodes(path: Path, arrays: dict[str, torch.Tensor], start: int, stop: int) -> bool:
    parked = read_episodes(path)
    if set(parked) != set(arrays):
        return False
    return all(np.array_equal(parked[key], arrays[key][start:stop].numpy()) for key in arrays)


def parked_epoch(parked_dir: Path) -> int | None:
    """Completed epochs of the parked checkpoint, or None where parked_dir holds none."""
    path = parked_dir / PARKED_CHECKPOINT_DIR / STATE_FILE
    return int(load_torch_file(path)["epoch"]) if path.is_file() else None


def checkpoint_epoch(run_dir: Path) -> int | None:
    path = run_dir / CHECKPOINT_FILE
    return int(load_torch_file(path)["epoch"]) if path.is_file() else None


def restore_run(parked_dir: Path, run_dir: Path) -> bool:
    """Write parked_dir's run into run_dir, checkpoint.pt included, unless run_dir holds the same run at
    the same or a later epoch. Returns whether it wrote. A run folder of another run is an error: nothing
    of it is overwritten."""
    epoch = parked_epoch(parked_dir)
    if epoch is None:
        raise FileNotFoundError(f"{parked_dir} holds no parked checkpoint")
    if (run_dir / "params.json").is_file():
        if _run_identity(run_dir) != _run_identity(parked_dir):
            raise FileExistsError(f"{run_dir} holds another run than the one parked in {parked_dir}")
        here = checkpoint_epoch(run_dir)
        if here is not None and here >= epoch:
            return False
    source = parked_dir / PARKED_CHECKPOINT_DIR
    state: dict[str, Any] = load_torch_file(source / STATE_FILE)
    buffer = state["buffer"]
    pieces: dict[str, list[np.ndarray]] = {}
    covered = 0
    for start, stop, path in _episode_files(source):
        if start != covered:
            raise ValueError(f"{source}: episodes {covered}-{start} are missing")
        for key, array in read_episodes(path).items():
            if len(array) != stop - start:
                raise ValueError(f"{path} holds {len(array)} episodes, its name says {stop - start}")
            pieces.setdefault(key, []).append(array)
        covered = stop
    if covered != int(buffer["size"]):
        raise ValueError(f"{source}: holds {covered} episodes, the checkpoint {buffer['size']}")
    arrays = {key: torch.from_numpy(np.concatenate(parts)) for key, parts in pieces.items()}
    run_dir.mkdir(parents=True, exist_ok=True)
    (run_dir / EPOCH_POLICIES_DIR).mkdir(exist_ok=True)
    for path in (parked_dir / EPOCH_POLICIES_DIR).glob("epoch_*.pt"):
        copy_file_atomically(path, run_dir / EPOCH_POLICIES_DIR / path.name)
    for name in RUN_FILES:
        if (parked_dir / name).is_file():
            copy_file_atomically(parked_dir / name, run_dir / name)
    # The checkpoint goes last: a run folder with a checkpoint is complete.
    atomic_torch_save({**state, "buffer": {**buffer, "arrays": arrays}}, run_dir / CHECKPOINT_FILE)
    return True
