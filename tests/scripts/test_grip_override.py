"""scripts/grip_override.py rewrites a policy's grip command and replays evaluate's episodes."""

import gymnasium as gym
import numpy as np
import pytest

from dynacloth.training.evaluate import evaluate
from tests.script_module import REPO, load_script

override = load_script("scripts/grip_override.py")


class ActionRecorder(gym.Wrapper):
    def __init__(self, env):
        super().__init__(env)
        self.actions = []

    def step(self, action):
        self.actions.append(np.array(action))
        return self.env.step(action)


def commands_seen(mode, grips):
    recorder = ActionRecorder(gym.make("dynacloth/DiagonalFold-v2"))
    env = override.GripOverride(recorder, mode, open_below=0.5)
    env.reset(seed=0)
    try:
        for grip in grips:
            env.step(np.array([0.1, -0.2, 0.0, grip], dtype=np.float32))
    finally:
        env.close()
    assert all(np.allclose(a[:3], [0.1, -0.2, 0.0]) for a in recorder.actions)  # the velocity is untouched
    return [round(float(a[-1]), 3) for a in recorder.actions]


def test_hold_closes_the_grip_at_every_step_and_as_is_passes_it_through():
    grips = [0.3, -0.2, -0.7, 0.1]
    assert commands_seen("hold", grips) == [1.0, 1.0, 1.0, 1.0]
    assert commands_seen("as-is", grips) == grips


def test_latch_keeps_a_closed_grip_closed_until_the_command_falls_below_the_threshold():
    # open -> closes at 0.3; -0.2 is above -0.5, so it stays closed; -0.7 opens it; -0.3 while open stays open
    assert commands_seen("latch", [-0.3, 0.3, -0.2, -0.7, -0.3, 0.1, -0.4]) == [
        -0.3,
        0.3,
        1.0,
        -0.7,
        -0.3,
        0.1,
        1.0,
    ]


def test_as_is_solves_the_episodes_evaluate_solves():
    # A committed DiagonalFold-v2 policy (0.89 of 100 fresh episodes) that fails some of the first few.
    run = REPO / "results" / "sweeps" / "ablation-v2" / "diagonal-fold" / "ddpg-demo-her" / "p8" / "s0"
    solved = override.solved_episodes(run, "as-is", episodes=2, seed=500, policy="selected")
    first = evaluate(run, episodes=1, seed=500, n_envs=1, policy="selected").success_rate
    both = evaluate(run, episodes=2, seed=500, n_envs=1, policy="selected").success_rate
    assert (float(solved[0]), sum(solved) / 2) == (first, both)


def test_bad_modes_and_tasks_without_a_grip_are_refused():
    with pytest.raises(ValueError, match="mode must be one of"):
        override.GripOverride(gym.make("dynacloth/DiagonalFold-v2"), "sticky")
    with pytest.raises(ValueError, match="open_below"):
        override.GripOverride(gym.make("dynacloth/DiagonalFold-v2"), "latch", open_below=-1.0)
    with pytest.raises(ValueError, match="no grip command"):
        override.GripOverride(gym.make("dynacloth/PlaceOnTable-v1"), "hold")
