"""Training with backend='warp' on Warp's CPU device: the episodes it plays, and a tiny run."""

from __future__ import annotations

import json

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("mujoco_warp")

from dynacloth.agents.config import DDPGConfig  # noqa: E402
from dynacloth.training.rollout import run_episodes, run_vector_episodes  # noqa: E402
from dynacloth.training.train import train, warp_vector_env  # noqa: E402
from tests.toy_goal_env import tiny_config  # noqa: E402

DIAGONAL = "dynacloth/DiagonalFold-v1"
HORIZON = 4


def lift(observation: np.ndarray, goal: np.ndarray) -> np.ndarray:
    """Grip and rise: a fixed policy, so both backends are given the same actions."""
    return np.tile(np.array([0.1, 0.0, 0.2, 1.0], dtype=np.float32), (len(observation), 1))


def test_vector_episodes_are_the_cpu_backends_episodes_within_float32() -> None:
    seeds = [7, 8]
    cpu = [gym.make(DIAGONAL, max_episode_steps=HORIZON) for _ in seeds]
    expected = run_episodes(cpu, lift, seeds, HORIZON)
    envs = warp_vector_env(DIAGONAL, 3, "cpu", {"max_episode_steps": HORIZON})
    got = run_vector_episodes(envs, lift, seeds, HORIZON)
    envs.close()
    for field in ("obs", "achieved_goal", "desired_goal", "action", "is_success"):
        assert getattr(got, field).shape == getattr(expected, field).shape, field
    np.testing.assert_array_equal(got.obs[:, 0], expected.obs[:, 0])  # the same start states
    np.testing.assert_array_equal(got.desired_goal, expected.desired_goal)
    np.testing.assert_allclose(got.achieved_goal, expected.achieved_goal, atol=0.005)
    np.testing.assert_array_equal(got.is_success, expected.is_success)


def test_a_tiny_warp_run_trains_tests_and_records_its_backend(tmp_path) -> None:
    config = tiny_config(
        backend="warp",
        n_cycles=2,
        n_batches=2,
        batch_size=16,
        n_rollout_envs=2,
        n_test_rollouts=3,
        n_test_envs=2,
    )
    result = train(
        DIAGONAL, config, tmp_path / "run", env_kwargs={"max_episode_steps": HORIZON}, progress_bar=False
    )
    (row,) = result.progress
    assert row["total/episodes"] == 4 and row["total/env_steps"] == 4 * HORIZON
    assert 0.0 <= row["test/success_rate"] <= 1.0
    params = json.loads((tmp_path / "run" / "params.json").read_text())
    assert params["config"]["backend"] == "warp"


def test_warp_with_overlapped_collection_is_refused() -> None:
    with pytest.raises(ValueError, match="overlap_collection must be False with backend='warp'"):
        DDPGConfig(backend="warp", overlap_collection=True)
