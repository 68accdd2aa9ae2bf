"""The in-memory format of recorded episodes: episode-major arrays, one NamedTuple."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

EPISODE_KEYS: tuple[str, ...] = ("obs", "achieved_goal", "desired_goal", "action", "is_success")


class EpisodeBatch(NamedTuple):
    """E fixed-horizon episodes of T steps, stored episode-major.

    States carry T + 1 entries (the reset state, then one after each step); per-step
    quantities carry T. Goals are the env's flat goal vectors.
    """

    obs: np.ndarray
    """(E, T + 1, obs_dim) float: ``observation`` at reset and after each step."""
    achieved_goal: np.ndarray
    """(E, T + 1, goal_dim) float: ``achieved_goal`` at reset and after each step."""
    desired_goal: np.ndarray
    """(E, T, goal_dim) float: the goal the policy was given at step t."""
    action: np.ndarray
    """(E, T, action_dim) float: the action taken at step t."""
    is_success: np.ndarray
    """(E, T) float in {0, 1}: ``info["is_success"]`` returned by step t."""

    @property
    def n_episodes(self) -> int:
        return int(self.action.shape[0])

    @property
    def horizon(self) -> int:
        return int(self.action.shape[1])


def validate_episode_batch(batch: EpisodeBatch, source: str = "episode batch") -> EpisodeBatch:
    """Check shapes, dtypes and finiteness; return a float32 copy. Raises ValueError naming the key."""
    arrays = {key: np.asarray(getattr(batch, key)) for key in EPISODE_KEYS}
    for key, ndim in (
        ("obs", 3),
        ("achieved_goal", 3),
        ("desired_goal", 3),
        ("action", 3),
        ("is_success", 2),
    ):
        if arrays[key].ndim != ndim:
            raise ValueError(f"{source}: '{key}' must have {ndim} dimensions, got shape {arrays[key].shape}")
        if arrays[key].dtype.kind not in "fiub":
            raise ValueError(f"{source}: '{key}' must be numeric, got dtype {arrays[key].dtype}")
    n_episodes, horizon = arrays["action"].shape[:2]
    if n_episodes == 0 or horizon == 0:
        raise ValueError(
            f"{source}: needs at least one episode of at least one step, got {n_episodes} x {horizon}"
        )
    expected_lead = {
        "obs": (n_episodes, horizon + 1),
        "achieved_goal": (n_episodes, horizon + 1),
        "desired_goal": (n_episodes, horizon),
        "is_success": (n_episodes, horizon),
    }
    for key, lead in expected_lead.items():
        if arrays[key].shape[:2] != lead:
            raise ValueError(
                f"{source}: '{key}' has shape {arrays[key].shape}, expected leading dimensions {lead} "
                f"(E={n_episodes} episodes of T={horizon} steps, taken from 'action'); "
                "the file may be truncated or its arrays mismatched"
            )
    if arrays["achieved_goal"].shape[2] != arrays["desired_goal"].shape[2]:
        raise ValueError(
            f"{source}: 'achieved_goal' has goal size {arrays['achieved_goal'].shape[2]} but "
            f"'desired_goal' has {arrays['desired_goal'].shape[2]}"
        )
    for key, array in arrays.items():
        if not np.all(np.isfinite(array)):
            raise ValueError(f"{source}: '{key}' contains NaN or infinite values")
    if not np.all((arrays["is_success"] == 0) | (arrays["is_success"] == 1)):
        raise ValueError(f"{source}: 'is_success' must contain only 0 and 1")
    return EpisodeBatch(**{key: array.astype(np.float32) for key, array in arrays.items()})


def concatenate_episodes(batches: list[EpisodeBatch]) -> EpisodeBatch:
    """Stack several batches of the same horizon along the episode axis."""
    return EpisodeBatch(*(np.concatenate(arrays, axis=0) for arrays in zip(*batches, strict=True)))
