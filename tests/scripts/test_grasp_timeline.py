"""scripts/grasp_timeline.py replays evaluate's episodes and reports when the grip holds and lets go."""

import json

import gymnasium as gym
import pytest
import torch

from dynacloth.agents.agent import DDPGAgent
from dynacloth.agents.config import DDPGConfig
from dynacloth.training.checkpoint import save_policy
from dynacloth.training.evaluate import evaluate
from dynacloth.training.rollout import env_dims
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


def test_the_timeline_replays_the_episodes_evaluate_plays():
    # A committed DiagonalFold-v1 policy (0.87 of 100 fresh episodes) that holds the corner to the end.
    run = REPO / "results" / "diagonal-fold-v1" / "defaults" / "s0"
    records = timeline.grasp_timeline(run, episodes=1, seed=500)
    result = evaluate(run, episodes=1, seed=500, n_envs=1)
    assert records[0].success == (result.success_rate == 1.0)
    for r in records:
        assert r.first_hold == 0 and r.first_release is None  # it starts within reach and never lets go
        assert r.closest <= r.final


def test_the_summary_splits_episodes_that_let_go_from_those_that_held():
    record = timeline.GraspRecord
    records = [
        record(0, True, 0, None, 0.01, 0.02),
        record(1, False, 0, 15, 0.01, 0.07),
        record(2, True, 0, 17, 0.01, 0.04),
        record(3, False, None, None, 0.3, 0.3),
    ]
    text = timeline.summary(records)
    assert text.startswith("2/4 solved")
    assert "let go during the episode: 2 (1/2 solved, median step 16)" in text
    assert "held to the end: 1 (1/1 solved)" in text


def test_a_task_without_a_grip_command_is_refused(tmp_path):
    run = untrained_run(tmp_path / "run", "PlaceOnTable-v1")
    with pytest.raises(ValueError, match="no grip command"):
        timeline.grasp_timeline(run, episodes=1, seed=0)
