"""Replay: episode-major storage, HER relabelling and demonstration files (pure numpy)."""

from dynacloth.replay.buffer import EpisodeReplayBuffer
from dynacloth.replay.demos import load_demos, save_demos
from dynacloth.replay.episode import EPISODE_KEYS, EpisodeBatch, concatenate_episodes, validate_episode_batch
from dynacloth.replay.her import (
    HerIndices,
    RewardFn,
    TransitionBatch,
    concatenate_transitions,
    future_probability,
    gather_transitions,
    sample_her_indices,
    sample_her_transitions,
)

__all__ = [
    "EPISODE_KEYS",
    "EpisodeBatch",
    "EpisodeReplayBuffer",
    "HerIndices",
    "RewardFn",
    "TransitionBatch",
    "concatenate_episodes",
    "concatenate_transitions",
    "future_probability",
    "gather_transitions",
    "load_demos",
    "sample_her_indices",
    "sample_her_transitions",
    "save_demos",
    "validate_episode_batch",
]
