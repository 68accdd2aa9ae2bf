"""Invariants every registered task must satisfy, for every observation setting."""

from __future__ import annotations

import copy
import pickle
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gym_check_env

from dynacloth.envs import TASKS

ALL = [(task.env_id, points) for task in TASKS for points in (4, 8, 12)]


def make(env_id: str, points: int = 8, **kwargs) -> gym.Env:
    return gym.make(env_id, observed_points=points, **kwargs)


def rollout(env: gym.Env, seed: int, steps: int) -> list[np.ndarray]:
    obs, _ = env.reset(seed=seed)
    env.action_space.seed(seed)
    trace = [obs["observation"]]
    for _ in range(steps):
        obs, *_ = env.step(env.action_space.sample())
        trace.append(obs["observation"])
    return trace


@pytest.mark.parametrize(("env_id", "points"), ALL)
def test_gymnasium_check_env(env_id: str, points: int) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # check_env warns about unbounded Box observations, by design
        gym_check_env(make(env_id, points).unwrapped, skip_render_check=True)


@pytest.mark.parametrize(("env_id", "points"), ALL)
def test_stable_baselines3_check_env(env_id: str, points: int) -> None:
    sb3_env_checker = pytest.importorskip("stable_baselines3.common.env_checker")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sb3_env_checker.check_env(make(env_id, points).unwrapped, warn=False)


@pytest.mark.parametrize(("env_id", "points"), ALL)
def test_spaces_match_observations_and_documented_layout(env_id: str, points: int) -> None:
    env = make(env_id, points)
    obs, info = env.reset(seed=3)
    assert env.observation_space.contains(obs)
    layout = env.unwrapped.observation_layout
    assert layout.size == obs["observation"].shape[0]
    assert layout.n_points == points
    fields = layout.fields
    grippers = obs["observation"][fields["gripper_positions"]].reshape(-1, 3)
    np.testing.assert_allclose(grippers, env.unwrapped.world.gripper_positions())
    for _ in range(3):
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        assert env.observation_space.contains(obs)
        assert not terminated and isinstance(reward, float)
        assert set(info) >= {"is_success", "sim_unstable"}


@pytest.mark.parametrize("env_id", [t.env_id for t in TASKS])
def test_reward_equals_compute_reward_single_and_batched(env_id: str) -> None:
    env = make(env_id)
    obs, _ = env.reset(seed=0)
    unwrapped = env.unwrapped
    rewards, achieved, desired = [], [], []
    for _ in range(5):
        obs, reward, _, _, info = env.step(env.action_space.sample())
        assert reward == unwrapped.compute_reward(obs["achieved_goal"], obs["desired_goal"], info)
        assert info["is_success"] == (reward == 0.0)
        rewards.append(reward)
        achieved.append(obs["achieved_goal"])
        desired.append(obs["desired_goal"])
    achieved, desired = np.array(achieved), np.array(desired)
    # Relabel with goals on top of the achieved points: every one of them must count as reached.
    batch = unwrapped.compute_reward(achieved, achieved, None)
    assert batch.shape == (5,) and np.all(batch == 0.0)
    np.testing.assert_array_equal(unwrapped.compute_reward(achieved, desired, None), rewards)
    grid = unwrapped.compute_reward(np.stack([achieved] * 2), np.stack([desired, achieved]), None)
    assert grid.shape == (2, 5)
    np.testing.assert_array_equal(grid[0], rewards)
    # A goal moved just beyond the threshold along one axis is missed.
    far = achieved.copy()
    far[:, 0] += unwrapped.distance_threshold * 1.01
    assert np.all(unwrapped.compute_reward(achieved, far, None) == -1.0)


@pytest.mark.parametrize("env_id", [t.env_id for t in TASKS])
def test_same_seed_same_episode_and_different_seed_differs(env_id: str) -> None:
    a = rollout(make(env_id), seed=11, steps=15)
    b = rollout(make(env_id), seed=11, steps=15)
    c = rollout(make(env_id), seed=12, steps=15)
    np.testing.assert_array_equal(np.array(a), np.array(b))
    assert not np.allclose(a[0], c[0])


@pytest.mark.parametrize("env_id", [t.env_id for t in TASKS])
def test_pickle_and_deepcopy_continue_identically(env_id: str) -> None:
    env = make(env_id).unwrapped
    env.reset(seed=5)
    for _ in range(5):
        env.step(env.action_space.sample())
    action = env.action_space.sample()
    for duplicate in (lambda e: pickle.loads(pickle.dumps(e)), copy.deepcopy):
        clone = duplicate(env)
        expected = env.step(action)[0]["observation"]
        got = clone.step(action)[0]["observation"]
        np.testing.assert_array_equal(expected, got)


@pytest.mark.parametrize("env_id", [t.env_id for t in TASKS])
def test_horizon_truncates_and_never_terminates(env_id: str) -> None:
    env = make(env_id)
    env.reset(seed=0)
    horizon = env.unwrapped.horizon
    assert env.spec.max_episode_steps == horizon
    zero = np.zeros(env.action_space.shape, dtype=np.float32)
    for step in range(1, horizon + 1):
        _, _, terminated, truncated, _ = env.step(zero)
        assert not terminated
        assert truncated == (step == horizon)


@pytest.mark.parametrize("env_id", [t.env_id for t in TASKS])
def test_anchor_points_start_where_they_are_and_are_not_goal_points(env_id: str) -> None:
    env = make(env_id).unwrapped
    env.reset(seed=0)
    anchors = set(env.anchor_points_uv)
    assert anchors.isdisjoint(env.goal_points_uv)
    assert all(0.0 <= u <= 1.0 and 0.0 <= v <= 1.0 for u, v in anchors)
    assert env.anchor_drift() == (0.0 if anchors else None)
