"""ActionNoise adds the demonstrations' Gaussian noise to velocity actions, drawn from the reset seed."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from dynacloth.envs.action_noise import ActionNoise
from tests.toy_goal_env import PointReachEnv


class ActionLog(PointReachEnv):
    """PointReach with an optional grip command last in its action, keeping every action it was given."""

    def __init__(self, grip: bool = False) -> None:
        super().__init__()
        self.grip_action = grip
        self.action_space = gym.spaces.Box(-1.0, 1.0, shape=(3 if grip else 2,), dtype=np.float32)
        self.received: list[np.ndarray] = []

    def step(self, action: np.ndarray):
        self.received.append(np.array(action))
        return super().step(np.asarray(action)[:2])


def played(env: ActionNoise, seed: int, action: np.ndarray, steps: int) -> np.ndarray:
    env.reset(seed=seed)
    log: ActionLog = env.unwrapped  # type: ignore[assignment]
    log.received.clear()
    for _ in range(steps):
        env.step(action)
    return np.stack(log.received)


def test_the_noise_has_the_asked_std_and_leaves_the_grip_alone():
    env = ActionNoise(ActionLog(grip=True), std=0.1)
    actions = played(env, seed=3, action=np.array([0.0, 0.5, 1.0], dtype=np.float32), steps=4000)
    assert actions.dtype == np.float32
    assert np.all(actions[:, 2] == 1.0)  # the grip command as given
    # 4000 draws: the sample std is within 0.003 of 0.1 with overwhelming probability.
    assert np.std(actions[:, 0]) == pytest.approx(0.1, abs=0.01)
    assert np.mean(actions[:, 1]) == pytest.approx(0.5, abs=0.01)
    # Clipped to the action space: the last component of velocity is never beyond its bound.
    clipped = played(env, seed=3, action=np.array([1.0, -1.0, -1.0], dtype=np.float32), steps=500)
    assert clipped[:, 0].max() <= 1.0 and clipped[:, 1].min() >= -1.0
    assert np.mean(clipped[:, 0] < 1.0) == pytest.approx(0.5, abs=0.1)


def test_an_episodes_noise_depends_on_its_reset_seed_alone():
    env = ActionNoise(ActionLog(), std=0.2)
    zero = np.zeros(2, dtype=np.float32)
    first = played(env, seed=11, action=zero, steps=20)
    played(env, seed=12, action=zero, steps=7)  # another episode in between
    assert np.array_equal(played(env, seed=11, action=zero, steps=20), first)
    assert not np.array_equal(played(env, seed=12, action=zero, steps=20), first)
    other_env = ActionNoise(ActionLog(), std=0.2)
    assert np.array_equal(played(other_env, seed=11, action=zero, steps=20), first)


def test_bad_noise_is_refused():
    for std in (-0.1, float("nan"), float("inf")):
        with pytest.raises(ValueError, match="action noise: must be a finite std >= 0"):
            ActionNoise(ActionLog(), std=std)
    discrete = PointReachEnv()
    discrete.action_space = gym.spaces.Discrete(3)
    with pytest.raises(ValueError, match="Box action space"):
        ActionNoise(discrete, std=0.1)
