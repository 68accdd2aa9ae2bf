"""Recording episodes of a scripted motion, with action noise, as an episode-major ``EpisodeBatch``."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from dynacloth.demos.demonstrators import MotionFactory, scripted_demonstrator
from dynacloth.envs import task_entry
from dynacloth.replay.episode import EpisodeBatch, validate_episode_batch

ACTION_NOISE = 0.1
"""Std of the Gaussian noise added to the velocity part of each action (10 % of the [-1, 1] range's
half-width, the paper's "10 % Gaussian noise"); the grip component is left as scripted."""


def record_episodes(
    env: gym.Env,
    make_motion: MotionFactory,
    n_episodes: int,
    seed: int,
    action_noise: float = ACTION_NOISE,
    only_successful: bool = True,
    max_tries: int | None = None,
    rng: np.random.Generator | None = None,
    first_try: int = 0,
) -> tuple[EpisodeBatch, int]:
    """Play the motion until ``n_episodes`` are kept; returns them and how many episodes were played.

    Episode k is reset with seed ``seed + first_try + k``; the action noise and each episode's motion
    (``make_motion`` is called with the generator, so a randomised demonstrator draws from it) come from
    one generator, ``rng`` or else one seeded with ``seed``, so a recording is reproducible. A recording
    may be made in parts: calls that pass on the same generator, each with ``first_try`` the episodes
    played before it, record what one call would.
    """
    if n_episodes < 1:
        raise ValueError(f"n_episodes: must be >= 1, got {n_episodes}")
    unwrapped = env.unwrapped
    velocity_dims = 3
    rng = np.random.default_rng(seed) if rng is None else rng
    max_tries = max_tries if max_tries is not None else 50 * n_episodes
    kept: list[dict[str, np.ndarray]] = []
    tries = 0
    while len(kept) < n_episodes:
        if tries >= max_tries:
            raise RuntimeError(
                f"only {len(kept)} of {n_episodes} successful episodes in {tries} tries; "
                "lower the noise or record unsuccessful episodes too"
            )
        obs, _ = env.reset(seed=seed + first_try + tries)
        tries += 1
        motion = make_motion(rng)
        motion.reset(unwrapped)
        episode = {"obs": [obs["observation"]], "achieved_goal": [obs["achieved_goal"]]}
        episode.update(desired_goal=[], action=[], is_success=[])
        truncated = False
        while not truncated:
            action = motion().astype(np.float64)
            action[:velocity_dims] += rng.normal(0.0, action_noise, size=velocity_dims)
            action = np.clip(action, -1.0, 1.0)
            episode["desired_goal"].append(obs["desired_goal"])
            obs, _, _, truncated, info = env.step(action)
            episode["action"].append(action)
            episode["obs"].append(obs["observation"])
            episode["achieved_goal"].append(obs["achieved_goal"])
            episode["is_success"].append(float(info["is_success"]))
        if info["is_success"] or not only_successful:
            kept.append({key: np.asarray(values) for key, values in episode.items()})
    batch = EpisodeBatch(**{key: np.stack([e[key] for e in kept]) for key in EpisodeBatch._fields})
    return validate_episode_batch(batch, source="recorded demonstrations"), tries


def record_default_demos(
    env_id: str, env_kwargs: dict[str, Any], n_episodes: int = 20, seed: int = 0
) -> EpisodeBatch:
    """The paper's demonstrations: ``n_episodes`` successful noisy runs of the task's reference motion."""
    task = task_entry(env_id)
    env = gym.make(task.env_id, **env_kwargs)
    demonstrator = scripted_demonstrator(task.env_id, max_speed=env.unwrapped.world_config.gripper.max_speed)
    batch, tries = record_episodes(env, demonstrator, n_episodes, seed=10_000 + seed)
    env.close()
    print(f"recorded {n_episodes} successful demonstrations of {task.name} in {tries} episodes")
    return batch
