"""scripts/grasp_timeline.py replays evaluate's episodes and reports when the grip holds and lets go."""

import json

import gymnasium as gym
import pytest
import torch

from dynacloth.agents.agent import DDPGAgent
from dynacloth.agents.config import DDPGConfig
from dynacloth.training.checkpoint import save_policy
from dynacloth.training.evaluate import evaluate
from dynacloth.training.rollout import env_dims, env_horizon
from dynacloth.training.run_info import read_params
from tests.script_module import REPO, load_script

timeline = load_script("scripts/grasp_timeline.py")


def untrained_run(run_dir, task):
    env_id = f"dynacloth/{task}"
    env = gym.make(env_id)
    torch.manual_seed(0)
    config = DDPGConfig(hidden_layers=1, hidden_units=8, precision="fp32")
    run_dir.mkdir()
    save_policy(run_dir / "best_policy.pt", DDPGAgent(config, env_dims(env)), epoch=0, test_success_rate=0.0)
    (run_dir / "params.json").write_text(json.dumps({"env_id": env_id, "env_kwargs": {}}))
    env.close()
    return run_dir


def env_horizon_of(run_dir):
    params = read_params(run_dir)
    env = gym.make(params["env_id"], **params["env_kwargs"])
    try:
        return env_horizon(env)
    finally:
        env.close()


def test_the_timeline_replays_the_episodes_evaluate_plays():
    # A committed DiagonalFold-v1 policy (0.87 of 100 fresh episodes) that holds the corner to the end.
    run = REPO / "results" / "diagonal-fold-v1" / "defaults" / "s0"
    records = timeline.grasp_timeline(run, episodes=1, seed=500)
    result = evaluate(run, episodes=1, seed=500, n_envs=1)
    assert records[0].success == (result.success_rate == 1.0)
    for r in records:
        assert r.first_hold == 0 and r.first_release is None  # it starts within reach and never lets go
        assert r.regrasps == 0
        assert r.closest <= r.final
        if r.success:  # solved: the goal holds at the last step, and the grip was recorded from the first
            assert r.first_reached <= r.last_reached == env_horizon_of(run) - 1
            assert r.grip_size is not None and r.grip_size > 0.0


def test_the_summary_splits_episodes_that_let_go_from_those_that_held():
    record = timeline.GraspRecord
    records = [
        record(0, True, 0, None, 0, 10, 199, 0.9, 0.01, 0.02),
        record(1, False, 0, 15, 3, 10, 24, 0.1, 0.01, 0.07),  # left the goal at step 25, 10 after letting go
        record(2, True, 0, 17, 1, 9, 199, 0.2, 0.01, 0.04),
        record(3, False, None, None, 0, None, None, None, 0.3, 0.3),
        record(4, False, 0, 30, 6, None, None, None, 0.06, 0.07),  # let go before ever reaching the goal
    ]
    text = timeline.summary(records)
    assert text.startswith("2/5 solved")
    assert "let go during the episode: 3 (1/3 solved, median step 17)" in text
    assert "held to the end: 1 (1/1 solved)" in text
    assert "grasped again after letting go: 3 times (median)" in text
    assert (
        "failures that let go left the goal for good 10 steps after letting go (median; from 10 to 10" in text
    )


def test_a_task_without_a_grip_command_is_refused(tmp_path):
    run = untrained_run(tmp_path / "run", "PlaceOnTable-v1")
    with pytest.raises(ValueError, match="no grip command"):
        timeline.grasp_timeline(run, episodes=1, seed=0)
