"""scripts/exploration_damage.py plays a run's policy four ways on the same episodes."""

import math

import numpy as np

from dynacloth.training.checkpoint import load_policy
from dynacloth.training.train import train
from tests.script_module import load_script
from tests.toy_goal_env import register_toy_env, tiny_config

exploration_damage = load_script("scripts/exploration_damage.py")


def test_four_ways_on_the_same_episodes(tmp_path):
    train(register_toy_env(), tiny_config(n_epochs=3), tmp_path, progress_bar=False)
    results = exploration_damage.measure(tmp_path, episodes=20)
    names = list(results)
    assert names[0] == "noise-free" and len(names) == 4
    assert all(0 <= solved <= 20 and math.isnan(releases) for solved, releases in results.values())  # no grip
    again = exploration_damage.measure(tmp_path, episodes=20)
    assert [solved for solved, _ in again.values()] == [solved for solved, _ in results.values()]
    # Without a grip, leaving the grip to the policy is the training exploration itself.
    assert results[names[2]][0] == results[names[1]][0]

    agent, _ = load_policy(tmp_path / "best_policy.pt")
    obs, goal = np.zeros((64, agent.dims.obs)), np.zeros((64, agent.dims.goal))
    played = {name: play(obs, goal) for name, play in exploration_damage.ways_to_play(agent, 0, None).items()}
    for name in names[1:]:
        assert not np.allclose(played[name], played["noise-free"]), name
        assert np.abs(played[name]).max() <= agent.config.max_u
