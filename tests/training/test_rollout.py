import gymnasium as gym
import numpy as np
import pytest

from dynacloth.training.rollout import (
    TEST_STREAM,
    TRAIN_STREAM,
    env_dims,
    env_horizon,
    episode_seed,
    make_reward_fn,
    run_episodes,
)
from tests.toy_goal_env import HORIZON, PointReachEnv, register_toy_env


def zero_policy(obs: np.ndarray, goal: np.ndarray) -> np.ndarray:
    return np.zeros((len(obs), 2), dtype=np.float32)


def towards_goal(obs: np.ndarray, goal: np.ndarray) -> np.ndarray:
    return np.clip((goal - obs) / 0.2, -1, 1).astype(np.float32)


def test_episode_seeds_are_pure_and_distinct():
    seeds = {episode_seed(0, stream, i) for stream in (TRAIN_STREAM, TEST_STREAM) for i in range(500)}
    assert len(seeds) == 1000
    assert episode_seed(3, TRAIN_STREAM, 7) == episode_seed(3, TRAIN_STREAM, 7)
    assert episode_seed(3, TRAIN_STREAM, 7) != episode_seed(4, TRAIN_STREAM, 7)


def test_episodes_are_episode_major_and_reproducible():
    envs = [gym.make(register_toy_env()) for _ in range(3)]
    batch = run_episodes(envs, towards_goal, [11, 12], HORIZON)
    assert batch.obs.shape == (2, HORIZON + 1, 2)
    assert batch.achieved_goal.shape == (2, HORIZON + 1, 2)
    assert batch.desired_goal.shape == (2, HORIZON, 2)
    assert batch.action.shape == (2, HORIZON, 2)
    assert batch.is_success.shape == (2, HORIZON)
    assert np.all(batch.is_success[:, -1] == 1.0)
    # The goal is fixed within an episode; the next state follows from the action.
    assert np.all(batch.desired_goal == batch.desired_goal[:, :1])
    step = np.clip(batch.obs[:, :-1] + 0.2 * batch.action, -1, 1)
    np.testing.assert_allclose(batch.obs[:, 1:], step, atol=1e-6)
    again = run_episodes(envs[::-1], towards_goal, [11, 12], HORIZON)
    for a, b in zip(batch, again, strict=True):
        np.testing.assert_array_equal(a, b)


def test_reward_fn_is_the_envs_batched_compute_reward():
    env = gym.make(register_toy_env())
    reward_fn = make_reward_fn(env)
    achieved = np.zeros((5, 2), dtype=np.float32)
    desired = np.array([[0, 0], [0.1, 0], [0.2, 0], [1, 1], [0, 0.14]], dtype=np.float32)
    np.testing.assert_array_equal(reward_fn(achieved, desired), [0, 0, -1, -1, 0])
    assert env_dims(env) == (2, 2, 2, None)
    assert env_horizon(env) == HORIZON


class EarlyStop(gym.Wrapper):
    def step(self, action):
        obs, reward, _, truncated, info = self.env.step(action)
        return obs, reward, True, truncated, info


def test_early_termination_is_refused():
    env = EarlyStop(gym.make(register_toy_env()))
    with pytest.raises(RuntimeError, match="fixed-horizon"):
        run_episodes([env], zero_policy, [0], HORIZON)
    with pytest.raises(ValueError, match="max_episode_steps"):
        env_horizon(PointReachEnv())
    with pytest.raises(ValueError, match="seeds"):
        run_episodes([env], zero_policy, [0, 1], HORIZON)


class DivergesAt(gym.Wrapper):
    """Reports a diverged simulation (truncated, sim_unstable) at step `at` of every episode."""

    def __init__(self, env, at: int):
        super().__init__(env)
        self.at, self.steps = at, 0

    def reset(self, **kwargs):
        self.steps = 0
        return self.env.reset(**kwargs)

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        self.steps += 1
        if self.steps == self.at:
            return obs, reward, terminated, True, {**info, "sim_unstable": True}
        return obs, reward, terminated, truncated, {**info, "sim_unstable": False}


def test_a_diverged_episode_is_cut_flagged_and_the_others_go_on():
    env_id = register_toy_env()
    envs = [gym.make(env_id), DivergesAt(gym.make(env_id), at=3), gym.make(env_id)]
    diverged: list[int] = []
    with pytest.warns(UserWarning, match=r"episodes \[1\].*diverged"):
        batch = run_episodes(envs, towards_goal, [11, 12, 13], HORIZON, diverged=diverged)
    assert diverged == [1]
    np.testing.assert_array_equal(batch.obs[1, 3:], np.repeat(batch.obs[1, 3:4], HORIZON - 2, axis=0))
    assert batch.is_success[1].sum() == 0
    alone = run_episodes([gym.make(env_id)], towards_goal, [13], HORIZON)
    np.testing.assert_array_equal(batch.obs[2], alone.obs[0])  # threads did not mix the worlds up
    assert np.all(batch.is_success[[0, 2], -1] == 1.0)


@pytest.mark.parametrize("every", [1, 2, 3, 7])
def test_frames_are_the_reset_every_nth_step_and_the_last(every):
    env = gym.make(register_toy_env(), render_mode="rgb_array")
    frames: list[np.ndarray] = []
    run_episodes([env], towards_goal, [0], HORIZON, frames, frame_every=every)
    assert len(frames) == 1 + -(-HORIZON // every)  # 1 + ceil(T / every), as FrameSink
    with pytest.raises(ValueError, match="frame_every"):
        run_episodes([env], towards_goal, [0], HORIZON, frames, frame_every=0)


@pytest.mark.parametrize(("task", "grip_dim"), [("DiagonalFold-v1", 3), ("PlaceOnTable-v1", None)])
def test_env_dims_name_the_grip_command_of_the_cloth_tasks(task, grip_dim):
    env = gym.make(f"dynacloth/{task}")
    assert env_dims(env).grip_dim == grip_dim
    assert env_dims(env).action == (4 if grip_dim is not None else 3)
    env.close()
