import numpy as np
import torch

from dynacloth.agents.agent import DDPGAgent, EnvDims
from dynacloth.replay.buffer import EpisodeReplayBuffer
from dynacloth.replay.episode import EpisodeBatch
from dynacloth.training.checkpoint import (
    CHECKPOINT_FILE,
    load_policy,
    restore_checkpoint,
    save_checkpoint,
    save_policy,
)
from tests.toy_goal_env import tiny_config

DIMS, T = EnvDims(obs=3, goal=2, action=2), 6


def filled_parts(seed: int):
    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)
    agent = DDPGAgent(tiny_config(), DIMS)
    agent.update_normalisers(rng.normal(size=(40, 3)), rng.normal(size=(40, 2)))
    buffer = EpisodeReplayBuffer(100, T)
    buffer.store(
        EpisodeBatch(
            obs=rng.normal(size=(4, T + 1, 3)),
            achieved_goal=rng.normal(size=(4, T + 1, 2)),
            desired_goal=rng.normal(size=(4, T, 2)),
            action=rng.uniform(-1, 1, size=(4, T, 2)),
            is_success=np.zeros((4, T)),
        )
    )
    batch = buffer.sample(16, 0.8, lambda a, d: -np.ones(len(a), dtype=np.float32), rng)
    agent.train_step(batch, n_demo=0)
    rngs = {"explore": np.random.default_rng([seed, 0]), "sample": np.random.default_rng([seed, 1])}
    return agent, buffer, rngs


def assert_same_state(a, b):
    if isinstance(a, dict):
        assert a.keys() == b.keys()
        for key in a:
            assert_same_state(a[key], b[key])
    elif isinstance(a, torch.Tensor):
        assert torch.equal(a, b)
    elif isinstance(a, np.ndarray):
        np.testing.assert_array_equal(a, b)
    elif isinstance(a, (list, tuple)):
        for x, y in zip(a, b, strict=True):
            assert_same_state(x, y)
    else:
        assert a == b


def test_checkpoint_round_trip(tmp_path):
    agent, buffer, rngs = filled_parts(seed=0)
    rngs["sample"].random(5)
    torch.manual_seed(123)
    untested = {"epoch": 6, "train/success_rate": 0.25}
    save_checkpoint(tmp_path, 7, agent, buffer, rngs, best_success_rate=0.6, untested_row=untested)
    expected_torch_draw = torch.rand(3)
    assert not (tmp_path / (CHECKPOINT_FILE + ".tmp")).exists()

    other_agent, other_buffer, other_rngs = filled_parts(seed=1)
    restored = restore_checkpoint(tmp_path, other_agent, other_buffer, other_rngs)
    assert restored == (7, 0.6, untested) and isinstance(restored.untested_row["epoch"], int)
    assert_same_state(agent.state_dict(), other_agent.state_dict())
    for a, b in zip(buffer.episodes(), other_buffer.episodes(), strict=True):
        np.testing.assert_array_equal(a, b)
    for name in rngs:
        assert rngs[name].random() == other_rngs[name].random()
    assert torch.equal(torch.rand(3), expected_torch_draw)


def test_policy_file_acts_like_the_agent(tmp_path):
    agent, _, _ = filled_parts(seed=0)
    save_policy(tmp_path / "policy.pt", agent, epoch=3, test_success_rate=0.9)
    loaded, meta = load_policy(tmp_path / "policy.pt")
    assert meta == {"epoch": 3, "test_success_rate": 0.9}
    obs, goal = np.random.default_rng(5).normal(size=(10, 3)), np.zeros((10, 2))
    np.testing.assert_array_equal(loaded.act(obs, goal), agent.act(obs, goal))
    assert loaded.config == agent.config
