"""Hindsight Experience Replay, "future" strategy, as pure functions of an explicit generator."""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple

import numpy as np

from dynacloth.replay.episode import EpisodeBatch

RewardFn = Callable[[np.ndarray, np.ndarray], np.ndarray]
"""(achieved_goal (B, g), desired_goal (B, g)) -> reward (B,): the env's ``compute_reward``."""


class TransitionBatch(NamedTuple):
    """B transitions (o_t, a_t, r_t, o_{t+1}) under goal g, all float32; with n-step returns,
    (o_t, a_t, r_t + gamma r_{t+1} + ... , o_{t+m}) with m = steps."""

    obs: np.ndarray
    """(B, obs_dim) observation at step t."""
    action: np.ndarray
    """(B, action_dim) action taken at step t."""
    reward: np.ndarray
    """(B,) reward of reaching next_obs under ``goal`` (n-step: the discounted sum of the m rewards on
    the way to next_obs)."""
    next_obs: np.ndarray
    """(B, obs_dim) observation at step t + 1 (n-step: t + m)."""
    goal: np.ndarray
    """(B, goal_dim) goal the transition is evaluated under (relabelled or original)."""
    steps: np.ndarray | None = None
    """(B,) int64 m, the steps from obs to next_obs, so the TD target bootstraps with gamma ** m; None
    where every row is one step (one-step returns)."""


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


def gather_transitions(
    episodes: EpisodeBatch, indices: HerIndices, reward_fn: RewardFn, n_step: int = 1, gamma: float = 1.0
) -> TransitionBatch:
    """Read the indexed transitions out of episode-major arrays and recompute their rewards. With
    n_step > 1, each row runs m = min(n_step, T - t) steps under its (relabelled) goal: its reward is
    the gamma-discounted sum of those steps' rewards and next_obs is o_{t+m} (uncorrected n-step
    returns: the steps were taken by the behaviour policy of then, not by today's)."""
    if n_step < 1:
        raise ValueError(f"n_step must be at least 1, got {n_step}")
    ep, t = indices.episode, indices.step
    relabelled = indices.goal_step >= 0
    goal = episodes.desired_goal[ep, t].copy()
    goal[relabelled] = episodes.achieved_goal[ep[relabelled], indices.goal_step[relabelled]]

    def step_reward(k: int) -> np.ndarray:
        # The reward of (o_s, a_s) depends on the *next* achieved goal, the one a_s led to.
        after = np.minimum(t + k + 1, episodes.horizon)
        reward = np.asarray(reward_fn(episodes.achieved_goal[ep, after], goal), dtype=np.float32)
        if reward.shape != ep.shape:
            raise ValueError(
                f"compute_reward returned shape {reward.shape} for a batch of {ep.shape[0]} goals"
            )
        return reward

    reward = step_reward(0)
    if n_step == 1:
        return TransitionBatch(
            episodes.obs[ep, t], episodes.action[ep, t], reward, episodes.obs[ep, t + 1], goal
        )
    steps = np.minimum(n_step, episodes.horizon - t).astype(np.int64)
    for k in range(1, n_step):
        reward = reward + np.where(k < steps, np.float32(gamma**k) * step_reward(k), np.float32(0.0))
    return TransitionBatch(
        episodes.obs[ep, t], episodes.action[ep, t], reward, episodes.obs[ep, t + steps], goal, steps
    )


def sample_her_transitions(
    episodes: EpisodeBatch,
    batch_size: int,
    future_p: float,
    reward_fn: RewardFn,
    rng: np.random.Generator,
    n_step: int = 1,
    gamma: float = 1.0,
) -> TransitionBatch:
    """Sample batch_size transitions, relabelling a share future_p of goals with future achieved goals
    (gather_transitions: n_step and gamma make n-step returns).

    future_p = 0 gives plain uniform replay of the original goals.
    """
    indices = sample_her_indices(episodes.n_episodes, episodes.horizon, batch_size, future_p, rng)
    return gather_transitions(episodes, indices, reward_fn, n_step, gamma)


def concatenate_transitions(first: TransitionBatch, second: TransitionBatch) -> TransitionBatch:
    """Rows of first, then rows of second (steps stays None where both are one-step batches)."""
    if first.steps is None and second.steps is None:
        pairs = zip(first[:-1], second[:-1], strict=True)
    else:
        pairs = zip(_with_steps(first), _with_steps(second), strict=True)
    return TransitionBatch(*(np.concatenate(pair, axis=0) for pair in pairs))


def _with_steps(batch: TransitionBatch) -> TransitionBatch:
    return (
        batch if batch.steps is not None else batch._replace(steps=np.ones(len(batch.reward), dtype=np.int64))
    )
