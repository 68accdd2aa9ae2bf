"""v2's folding tasks: success also needs the fold's anchor points where they started.

v1's success only checked the moved corners, and the policies learnt on v1 reach them by sliding the whole
cloth across the table. v2 appends the anchor points' start positions to the desired goal (so HER relabels
them like any goal point) and keeps v1's physics, start and goal distribution.
"""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

from dynacloth.training.checkpoint import load_policy
from dynacloth.training.rollout import EVAL_STREAM, episode_seed

FOLDING = ("DiagonalFold", "SidewaysFold")
SLIDING_POLICY = (
    Path(__file__).parents[2] / "results/sweeps/ablation/sideways-fold/ddpg-demo-her/p8/s1/best_policy.pt"
)


def _pair(task: str) -> tuple:
    return gym.make(f"dynacloth/{task}-v1").unwrapped, gym.make(f"dynacloth/{task}-v2").unwrapped


@pytest.mark.parametrize("task", FOLDING)
def test_the_v2_goal_is_v1s_then_the_anchor_points_start_positions(task: str) -> None:
    v1, v2 = _pair(task)
    obs1, _ = v1.reset(seed=4)
    obs2, _ = v2.reset(seed=4)
    n_goal = len(v2.goal_points_uv)
    np.testing.assert_array_equal(v2.goal[:n_goal], v1.goal)
    np.testing.assert_array_equal(v2.goal[n_goal:], v2.start_node_positions[v2.anchor_nodes])
    np.testing.assert_array_equal(obs2["achieved_goal"][: 3 * n_goal], obs1["achieved_goal"])
    assert obs2["desired_goal"].shape == (3 * (n_goal + len(v2.anchor_points_uv)),)
    assert v2.observation_space["desired_goal"].shape == obs2["desired_goal"].shape


@pytest.mark.parametrize("task", FOLDING)
def test_v2_plays_v1s_episodes(task: str) -> None:
    v1, v2 = _pair(task)
    obs1, _ = v1.reset(seed=2)
    obs2, _ = v2.reset(seed=2)
    rng = np.random.default_rng(0)
    for _ in range(15):
        action = rng.uniform(-1, 1, v1.action_space.shape).astype(np.float32)
        obs1, *_ = v1.step(action)
        obs2, *_ = v2.step(action)
    np.testing.assert_array_equal(obs2["observation"], obs1["observation"])


@pytest.mark.parametrize("task", FOLDING)
def test_a_v2_success_needs_every_anchor_point_within_the_threshold(task: str) -> None:
    env = gym.make(f"dynacloth/{task}-v2").unwrapped
    obs, _ = env.reset(seed=0)
    desired = obs["desired_goal"]
    delta = env.distance_threshold
    reached = desired.copy()
    assert env.compute_reward(reached, desired) == 0.0
    last_anchor = slice(len(desired) - 3, len(desired) - 2)  # its x coordinate
    near, far = reached.copy(), reached.copy()
    near[last_anchor] += 0.9 * delta
    far[last_anchor] += 1.1 * delta
    assert env.compute_reward(near, desired) == 0.0
    assert env.compute_reward(far, desired) == -1.0
    # A batch of HER-relabelled goals is rewarded row by row, as v1's are.
    batch = np.stack([near, far])
    np.testing.assert_array_equal(env.compute_reward(batch, np.stack([desired, desired])), [0.0, -1.0])


def test_placing_is_not_changed_by_v2() -> None:
    from dynacloth.envs import task_entry

    assert task_entry("place-on-table").env_id == "dynacloth/PlaceOnTable-v1"
    assert "dynacloth/PlaceOnTable-v2" not in gym.registry
    assert not gym.make("dynacloth/PlaceOnTable-v1").unwrapped.goal_includes_anchors


def test_the_slide_a_v1_policy_learnt_fails_v2() -> None:
    # SidewaysFold-v1's seed-1 best policy solves this evaluation episode by flinging the whole cloth
    # about 30 cm forward: the near corners land on their goals and the far ones go with them. Replayed
    # action for action on v2 (same physics, same start), the same episode is a failure.
    agent, _ = load_policy(SLIDING_POLICY)
    v1, v2 = _pair("SidewaysFold")
    seed = episode_seed(500, EVAL_STREAM, 0)
    obs, _ = v1.reset(seed=seed)
    v2.reset(seed=seed)
    info1 = info2 = {}
    for _ in range(v1.horizon):
        action = agent.act(obs["observation"][None], obs["desired_goal"][None])[0]
        obs, _, _, _, info1 = v1.step(action)
        _, _, _, _, info2 = v2.step(action)
    assert info1["is_success"], "the v1 policy no longer solves its episode: pick another one"
    assert v2.anchor_drift() > 0.1
    assert not info2["is_success"]
