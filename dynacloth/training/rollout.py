"""Fixed-horizon episodes from goal envs stepped side by side, and the seeds their resets use."""

from __future__ import annotations

import warnings
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from typing import Any

import gymnasium as gym
import numpy as np

from dynacloth.agents.agent import EnvDims
from dynacloth.replay.episode import EpisodeBatch

PolicyFn = Callable[[np.ndarray, np.ndarray], np.ndarray]
"""(observation (N, o), desired_goal (N, g)) -> action (N, a)."""

TRAIN_STREAM, TEST_STREAM, EVAL_STREAM, EXPLORE_STREAM, VALIDATION_STREAM = 0, 1, 2, 3, 4
"""Seed streams: training episodes, end-of-epoch test episodes, evaluate()'s episodes, (with
DDPGConfig.n_collectors > 1) each training cycle's exploration noise, and select_policy()'s validation
episodes. Whatever the seeds, episodes of two streams never share a reset seed's derivation."""


def episode_seed(run_seed: int, stream: int, index: int) -> int:
    """The env reset seed of episode `index` of a stream: a pure function, so a resumed run
    resets its envs exactly as the uninterrupted run would have."""
    return int(np.random.SeedSequence([run_seed, stream, index]).generate_state(1, dtype=np.uint32)[0])


def make_reward_fn(env: gym.Env) -> Callable[[np.ndarray, np.ndarray], np.ndarray]:
    """The env's own compute_reward, on batches (info=None)."""
    compute_reward = env.unwrapped.compute_reward  # type: ignore[attr-defined]

    def reward_fn(achieved_goal: np.ndarray, desired_goal: np.ndarray) -> np.ndarray:
        return np.asarray(compute_reward(achieved_goal, desired_goal, None), dtype=np.float32)

    return reward_fn


def env_dims(env: gym.Env) -> EnvDims:
    space = env.observation_space
    if not isinstance(space, gym.spaces.Dict) or not {"observation", "achieved_goal", "desired_goal"} <= set(
        space.spaces
    ):
        raise ValueError(f"expected a goal env with a Dict observation space, got {space}")
    if not isinstance(env.action_space, gym.spaces.Box):
        raise ValueError(f"expected a Box action space, got {env.action_space}")
    action = int(np.prod(env.action_space.shape))
    # The cloth tasks with a grip command put it last in the action.
    grip = bool(getattr(env.unwrapped, "grip_action", False))
    return EnvDims(
        obs=int(np.prod(space["observation"].shape)),
        goal=int(np.prod(space["desired_goal"].shape)),
        action=action,
        grip_dim=action - 1 if grip else None,
    )


def env_horizon(env: gym.Env) -> int:
    """T = env.spec.max_episode_steps; the envs this trains on truncate there and never terminate."""
    steps = None if env.spec is None else env.spec.max_episode_steps
    if steps is None or steps < 1:
        raise ValueError("the env needs a fixed horizon: register it with max_episode_steps")
    return int(steps)


def run_episodes(
    envs: Sequence[gym.Env],
    policy: PolicyFn,
    seeds: Sequence[int],
    horizon: int,
    frames: list[Any] | None = None,
    diverged: list[int] | None = None,
    frame_every: int = 1,
    threads: bool = True,
) -> EpisodeBatch:
    """One episode on each of the first len(seeds) envs, in lockstep; frames collects envs[0]'s renders:
    after the reset, after every frame_every-th step and after the last step, so 1 + ceil(T / frame_every)
    frames an episode (as dynacloth.demos' FrameSink renders them).

    With several envs, each step runs them on one thread each (MuJoCo releases the GIL while it steps),
    or one after another with threads=False; the policy sees the same batches either way, so the
    episodes are the same (a batch's width can change the policy's rounding, its threads cannot).
    An episode whose simulation diverges (``info["sim_unstable"]``) is cut there: its last observation is
    repeated to the horizon, it counts as unsuccessful, and its index is appended to ``diverged``.
    """
    active = list(envs[: len(seeds)])
    if frame_every < 1:
        raise ValueError(f"frame_every: must be >= 1 step, got {frame_every}")
    if len(active) != len(seeds):
        raise ValueError(f"{len(seeds)} seeds for {len(envs)} envs")
    dims = env_dims(active[0])
    n = len(active)
    obs, achieved, desired, actions, success = _empty_episodes(n, horizon, dims)
    alive = np.ones(n, dtype=bool)

    def record(i: int, t: int, observation: dict[str, np.ndarray]) -> None:
        obs[i, t] = np.ravel(observation["observation"])
        achieved[i, t] = np.ravel(observation["achieved_goal"])
        if t < horizon:
            desired[i, t] = np.ravel(observation["desired_goal"])

    def step(i: int, t: int) -> None:
        if not alive[i]:  # a diverged episode: hold its last state
            obs[i, t + 1], achieved[i, t + 1] = obs[i, t], achieved[i, t]
            if t + 1 < horizon:
                desired[i, t + 1] = desired[i, t]
            return
        observation, _, terminated, truncated, info = active[i].step(actions[i, t])
        record(i, t + 1, observation)
        success[i, t] = float(info["is_success"])
        if info.get("sim_unstable", False):
            alive[i] = False
            success[i, t] = 0.0
        elif terminated or truncated != (t == horizon - 1):
            raise RuntimeError(
                f"episode ended at step {t + 1} of {horizon} (terminated={terminated}, "
                f"truncated={truncated}); the agent needs fixed-horizon episodes"
            )

    for i, (env, seed) in enumerate(zip(active, seeds, strict=True)):
        observation, _ = env.reset(seed=int(seed))
        record(i, 0, observation)
    if frames is not None:
        frames.append(active[0].render())
    pool = ThreadPoolExecutor(max_workers=n) if n > 1 and threads else None
    try:
        for t in range(horizon):
            actions[:, t] = policy(obs[:, t], desired[:, t])
            if pool is None:
                for i in range(n):
                    step(i, t)
            else:
                list(pool.map(step, range(n), [t] * n))
            if frames is not None and ((t + 1) % frame_every == 0 or t + 1 == horizon):
                frames.append(active[0].render())
    finally:
        if pool is not None:
            pool.shutdown()
    _report_cut(alive, seeds, diverged)
    return EpisodeBatch(obs, achieved, desired, actions, success)


def run_vector_episodes(
    envs: gym.vector.VectorEnv,
    policy: PolicyFn,
    seeds: Sequence[int],
    horizon: int,
    diverged: list[int] | None = None,
) -> EpisodeBatch:
    """One episode on each of the first len(seeds) worlds of a batched vector env (the warp backend),
    in lockstep, as run_episodes plays them on single envs: world i is reset with seeds[i], and an
    episode whose simulation diverges is cut the same way. Worlds beyond len(seeds) are stepped too and
    discarded. The vector env must give NumPy arrays and never autoreset within the horizon."""
    n = len(seeds)
    if not 1 <= n <= envs.num_envs:
        raise ValueError(f"{n} seeds for a vector env of {envs.num_envs} worlds")
    dims = env_dims_of_vector(envs)
    world_seeds = [int(s) for s in seeds] + [int(seeds[-1])] * (envs.num_envs - n)
    observation, _ = envs.reset(seed=world_seeds)
    obs, achieved, desired, actions, success = _empty_episodes(n, horizon, dims)
    alive = np.ones(n, dtype=bool)
    obs[:, 0], achieved[:, 0] = observation["observation"][:n], observation["achieved_goal"][:n]
    batch_actions = np.zeros(envs.action_space.shape, dtype=np.float32)
    for t in range(horizon):
        desired[:, t] = np.where(alive[:, None], observation["desired_goal"][:n], desired[:, t - 1])
        actions[:, t] = policy(obs[:, t], desired[:, t])
        batch_actions[:n] = actions[:, t]
        observation, _, terminated, truncated, info = envs.step(batch_actions)
        unstable = np.asarray(info["sim_unstable"][:n], dtype=bool) & alive
        alive &= ~unstable
        # A diverged episode holds its last state (the env repeats its last observation, then resets it).
        keep = ~alive[:, None]
        obs[:, t + 1] = np.where(keep, obs[:, t], observation["observation"][:n])
        achieved[:, t + 1] = np.where(keep, achieved[:, t], observation["achieved_goal"][:n])
        success[:, t] = np.where(alive, np.asarray(info["is_success"][:n], dtype=np.float32), 0.0)
        ended = np.asarray(terminated[:n]) | (np.asarray(truncated[:n]) & ~unstable)
        if np.any(ended[alive] != (t == horizon - 1)):
            raise RuntimeError(
                f"episode ended at step {t + 1} of {horizon}; the agent needs fixed-horizon episodes"
            )
    _report_cut(alive, seeds, diverged)
    return EpisodeBatch(obs, achieved, desired, actions, success)


def env_dims_of_vector(envs: gym.vector.VectorEnv) -> EnvDims:
    """env_dims of one world of a vector env."""
    single = envs.single_observation_space
    return EnvDims(
        obs=int(np.prod(single["observation"].shape)),
        goal=int(np.prod(single["desired_goal"].shape)),
        action=int(np.prod(envs.single_action_space.shape)),
    )


def _empty_episodes(n: int, horizon: int, dims: EnvDims) -> EpisodeBatch:
    """Zeroed float32 arrays for n episodes of T steps (T + 1 observations)."""
    return EpisodeBatch(
        obs=np.zeros((n, horizon + 1, dims.obs), dtype=np.float32),
        achieved_goal=np.zeros((n, horizon + 1, dims.goal), dtype=np.float32),
        desired_goal=np.zeros((n, horizon, dims.goal), dtype=np.float32),
        action=np.zeros((n, horizon, dims.action), dtype=np.float32),
        is_success=np.zeros((n, horizon), dtype=np.float32),
    )


def _report_cut(alive: np.ndarray, seeds: Sequence[int], diverged: list[int] | None) -> None:
    """Warn about the episodes that diverged, and append their indices to ``diverged``."""
    lost = [i for i in range(len(alive)) if not alive[i]]
    if lost:
        warnings.warn(
            f"episodes {lost} (seeds {[seeds[i] for i in lost]}) diverged and were cut", stacklevel=3
        )
        if diverged is not None:
            diverged += lost
