"""Hindsight Experience Replay, "future" strategy, as pure functions of an explicit generator."""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple

import numpy as np

from dynacloth.replay.episode import EpisodeBatch

RewardFn = Callable[[np.ndarray, np.ndarray], np.ndarray]
"""(achieved_goal (B, g), desired_goal (B, g)) -> reward (B,): the env's ``compute_reward``."""


class TransitionBatch(NamedTuple):
    """B transitions (o_t, a_t, r_t, o_{t+1}) under goal g, all float32."""

    obs: np.ndarray
    """(B, obs_dim) observation at step t."""
    action: np.ndarray
    """(B, action_dim) action taken at step t."""
    reward: np.ndarray
    """(B,) reward of reaching next_obs under ``goal``."""
    next_obs: np.ndarray
    """(B, obs_dim) observation at step t + 1."""
    goal: np.ndarray
    """(B, goal_dim) goal the transition is evaluated under (relabelled or original)."""


class HerIndices(NamedTuple):
    """Which transitions a HER batch draws and where its goals come from."""

    episode: np.ndarray
    """(B,) episode index of each transition."""
    step: np.ndarray
    """(B,) step t of each transition, in [0, T)."""
    goal_step: np.ndarray
    """(B,) step whose achieved goal replaces the desired goal, in [t + 1, T]; -1 where not relabelled."""


def future_probability(replay_k: int) -> float:
    """Share of relabelled transitions for k future goals per real one: 1 - 1 / (1 + k)."""
    return 1.0 - 1.0 / (1.0 + replay_k)


def sample_her_indices(
    n_episodes: int, horizon: int, batch_size: int, future_p: float, rng: np.random.Generator
) -> HerIndices:
    """Draw transitions uniformly over (episode, step) and pick future goal steps for a share future_p."""
    episode = rng.integers(0, n_episodes, size=batch_size)
    step = rng.integers(0, horizon, size=batch_size)
    relabel = rng.random(batch_size) < future_p
    # A "future" goal is an achieved goal strictly after o_t: any of o_{t+1} .. o_T, uniformly.
    offset = (rng.random(batch_size) * (horizon - step)).astype(np.int64)
    goal_step = np.where(relabel, step + 1 + offset, -1)
    return HerIndices(episode=episode, step=step, goal_step=goal_step)


def gather_transitions(episodes: EpisodeBatch, indices: HerIndices, reward_fn: RewardFn) -> TransitionBatch:
    """Read the indexed transitions out of episode-major arrays and recompute their rewards."""
    ep, t = indices.episode, indices.step
    relabelled = indices.goal_step >= 0
    goal = episodes.desired_goal[ep, t].copy()
    goal[relabelled] = episodes.achieved_goal[ep[relabelled], indices.goal_step[relabelled]]
    # The reward of (o_t, a_t) depends on the *next* achieved goal, the one a_t led to.
    reward = np.asarray(reward_fn(episodes.achieved_goal[ep, t + 1], goal), dtype=np.float32)
    if reward.shape != ep.shape:
        raise ValueError(f"compute_reward returned shape {reward.shape} for a batch of {ep.shape[0]} goals")
    return TransitionBatch(
        obs=episodes.obs[ep, t],
        action=episodes.action[ep, t],
        reward=reward,
        next_obs=episodes.obs[ep, t + 1],
        goal=goal,
    )


def sample_her_transitions(
    episodes: EpisodeBatch,
    batch_size: int,
    future_p: float,
    reward_fn: RewardFn,
    rng: np.random.Generator,
) -> TransitionBatch:
    """Sample batch_size transitions, relabelling a share future_p of goals with future achieved goals.

    future_p = 0 gives plain uniform replay of the original goals.
    """
    indices = sample_her_indices(episodes.n_episodes, episodes.horizon, batch_size, future_p, rng)
    return gather_transitions(episodes, indices, reward_fn)


def concatenate_transitions(first: TransitionBatch, second: TransitionBatch) -> TransitionBatch:
    """Rows of first, then rows of second."""
    return TransitionBatch(*(np.concatenate(pair, axis=0) for pair in zip(first, second, strict=True)))
