"""Atomic checkpoint and policy files, and what goes into them."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
import torch

from dynacloth.agents.agent import DDPGAgent, EnvDims
from dynacloth.agents.config import DDPGConfig
from dynacloth.replay.buffer import EpisodeReplayBuffer

CHECKPOINT_FILE = "checkpoint.pt"
BEST_POLICY_FILE = "best_policy.pt"
LAST_POLICY_FILE = "last_policy.pt"
SELECTED_POLICY_FILE = "selected_policy.pt"
"""The policy select_policy() chose among a run's epochs on validation episodes."""
EPOCH_POLICIES_DIR = "policies"
"""Every tested epoch's policy, as epoch_0007.pt: the candidates select_policy() chooses from."""
FORMAT_VERSION = 1


def atomic_torch_save(obj: Any, path: Path) -> None:
    """torch.save to a temporary file beside path, fsync, then os.replace: readers never see half a file."""
    temporary = path.with_name(path.name + ".tmp")
    with open(temporary, "wb") as handle:
        torch.save(obj, handle)
        handle.flush()
        os.fsync(handle.fileno())
    os.replace(temporary, path)


def load_torch_file(path: Path) -> dict[str, Any]:
    """Load a file written here; weights_only suffices because only tensors and plain types are saved."""
    return torch.load(path, map_location="cpu", weights_only=True)


def _buffer_state(buffer: EpisodeReplayBuffer) -> dict[str, Any]:
    state = buffer.state_dict()
    arrays = state["arrays"]
    assert isinstance(arrays, dict)
    return {**state, "arrays": {key: torch.from_numpy(np.ascontiguousarray(a)) for key, a in arrays.items()}}


def save_checkpoint(
    run_dir: Path,
    epoch: int,
    agent: DDPGAgent,
    buffer: EpisodeReplayBuffer,
    rngs: dict[str, np.random.Generator],
    best_success_rate: float,
    untested_row: dict[str, float] | None = None,
) -> None:
    """Everything needed to continue after `epoch` completed epochs as if never stopped. untested_row:
    the last epoch's progress.csv fields but for its test, when that test is still running
    (overlap_test); best_success_rate then counts the epochs before it."""
    state = {
        "format_version": FORMAT_VERSION,
        "epoch": epoch,
        "best_success_rate": best_success_rate,
        "untested_row": untested_row,
        "agent": agent.state_dict(),
        "buffer": _buffer_state(buffer),
        "numpy_rngs": {name: rng.bit_generator.state for name, rng in rngs.items()},
        "torch_rng": torch.get_rng_state(),
    }
    atomic_torch_save(state, run_dir / CHECKPOINT_FILE)


class Restored(NamedTuple):
    epoch: int
    """Completed epochs."""
    best_success_rate: float
    untested_row: dict[str, float] | None
    """See save_checkpoint (None in checkpoints written before it existed)."""


def restore_checkpoint(
    run_dir: Path,
    agent: DDPGAgent,
    buffer: EpisodeReplayBuffer,
    rngs: dict[str, np.random.Generator],
) -> Restored:
    """Load run_dir's checkpoint into the given objects."""
    state = load_torch_file(run_dir / CHECKPOINT_FILE)
    if state.get("format_version") != FORMAT_VERSION:
        raise ValueError(
            f"{run_dir / CHECKPOINT_FILE}: unknown checkpoint format {state.get('format_version')}"
        )
    agent.load_state_dict(state["agent"])
    buffer.load_state_dict(state["buffer"])
    for name, rng in rngs.items():
        rng.bit_generator.state = state["numpy_rngs"][name]
    torch.set_rng_state(state["torch_rng"])
    return Restored(int(state["epoch"]), float(state["best_success_rate"]), state.get("untested_row"))


def save_policy(path: Path, agent: DDPGAgent, epoch: int, test_success_rate: float) -> None:
    """A self-contained policy file: config, dims, actor and normalisers."""
    atomic_torch_save(
        {
            "format_version": FORMAT_VERSION,
            "config": agent.config.to_dict(),
            "dims": list(agent.dims),
            "epoch": epoch,
            "test_success_rate": test_success_rate,
            "policy": agent.policy_state_dict(),
        },
        path,
    )


def epoch_policy_path(run_dir: Path, epoch: int) -> Path:
    """Where epoch `epoch`'s policy is kept (run_dir/policies/epoch_0007.pt)."""
    return run_dir / EPOCH_POLICIES_DIR / f"epoch_{epoch:04d}.pt"


def load_policy(path: Path, device: str = "cpu") -> tuple[DDPGAgent, dict[str, Any]]:
    """An agent whose actor and normalisers come from a policy file, and the file's metadata."""
    state = load_torch_file(path)
    config = DDPGConfig.from_dict({**state["config"], "device": device})
    agent = DDPGAgent(config, EnvDims(*state["dims"]))
    agent.load_policy_state_dict(state["policy"])
    return agent, {"epoch": state["epoch"], "test_success_rate": state["test_success_rate"]}
