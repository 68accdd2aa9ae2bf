import copy
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

from dynacloth.agents.agent import DDPGAgent, EnvDims, resolve_device
from dynacloth.agents.config import DDPGConfig
from dynacloth.replay.her import TransitionBatch

DIMS = EnvDims(obs=4, goal=2, action=3)


def small_config(**overrides) -> DDPGConfig:
    """Small networks in float32, so the loss formulas can be checked to float32 rounding."""
    sizes = {"hidden_layers": 2, "hidden_units": 16, "batch_size": 32, "demo_batch_size": 8}
    return DDPGConfig(**{**sizes, "precision": "fp32", **overrides})


def random_batch(n: int, seed: int = 0) -> TransitionBatch:
    rng = np.random.default_rng(seed)
    return TransitionBatch(
        obs=rng.normal(size=(n, DIMS.obs)).astype(np.float32),
        action=rng.uniform(-1, 1, size=(n, DIMS.action)).astype(np.float32),
        reward=-rng.integers(0, 2, size=n).astype(np.float32),
        next_obs=rng.normal(size=(n, DIMS.obs)).astype(np.float32),
        goal=rng.normal(size=(n, DIMS.goal)).astype(np.float32),
    )


def test_actions_are_bounded_by_max_u():
    torch.manual_seed(0)
    agent = DDPGAgent(small_config(max_u=2.0), DIMS)
    for layer in agent.actor.net:
        if isinstance(layer, torch.nn.Linear):
            layer.weight.data.mul_(50.0)
    actions = agent.act(100 * np.random.default_rng(0).normal(size=(200, 4)), np.zeros((200, 2)))
    assert np.abs(actions).max() <= 2.0
    assert np.abs(actions).max() > 1.5


def test_an_action_computed_row_by_row_does_not_depend_on_the_other_rows():
    # The paper's network size, where a batched product's rounding is seen to depend on the batch's width.
    torch.manual_seed(0)
    agent = DDPGAgent(DDPGConfig(precision="fp32"), EnvDims(obs=40, goal=24, action=4))
    rng = np.random.default_rng(0)
    obs, goal = rng.normal(size=(8, 40)), rng.normal(size=(8, 24))
    alone = agent.act(obs[:1], goal[:1])[0]
    assert np.array_equal(agent.act_row_by_row(obs, goal)[0], alone)
    assert np.array_equal(agent.act_row_by_row(obs, goal), agent.act_row_by_row(obs[::-1], goal[::-1])[::-1])
    np.testing.assert_allclose(agent.act(obs, goal), agent.act_row_by_row(obs, goal), atol=1e-5)


def test_critic_sees_actions_divided_by_max_u():
    torch.manual_seed(0)
    agent = DDPGAgent(small_config(max_u=2.0), DIMS)
    o, g, a = torch.randn(5, 4), torch.randn(5, 2), torch.rand(5, 3) * 4 - 2
    direct = agent.critic.net(torch.cat([o, g, a / 2.0], dim=-1)).squeeze(-1)
    torch.testing.assert_close(agent.critic(o, g, a), direct)


def test_exploration():
    torch.manual_seed(0)
    obs, goal = np.zeros((4000, 4)), np.zeros((4000, 2))
    greedy = DDPGAgent(small_config(noise_eps=0.0, random_eps=0.0), DIMS)
    np.testing.assert_array_equal(greedy.explore(obs, goal, np.random.default_rng(0)), greedy.act(obs, goal))
    noisy = DDPGAgent(small_config(noise_eps=0.2, random_eps=0.0), DIMS)
    deviation = noisy.explore(obs, goal, np.random.default_rng(0)) - noisy.act(obs, goal)
    assert np.std(deviation) == pytest.approx(0.2, rel=0.1)
    uniform = DDPGAgent(small_config(random_eps=1.0), DIMS).explore(obs, goal, np.random.default_rng(0))
    assert np.abs(uniform).max() <= 1.0
    assert np.var(uniform) == pytest.approx(1 / 3, rel=0.1)
    mixed = DDPGAgent(small_config(noise_eps=0.0, random_eps=0.3), DIMS)
    replaced = np.any(mixed.explore(obs, goal, np.random.default_rng(0)) != mixed.act(obs, goal), axis=1)
    assert replaced.mean() == pytest.approx(0.3, abs=0.03)


def test_polyak_is_the_weight_on_the_target():
    torch.manual_seed(0)
    agent = DDPGAgent(small_config(polyak=0.8), DIMS)
    for p in agent.actor.parameters():
        p.data.fill_(1.0)
    for p in agent.actor_target.parameters():
        p.data.fill_(0.0)
    agent.update_targets()
    for p in agent.actor_target.parameters():
        torch.testing.assert_close(p, torch.full_like(p, 0.2))


def test_targets_start_equal_and_only_the_online_nets_learn():
    torch.manual_seed(0)
    agent = DDPGAgent(small_config(), DIMS)
    before = copy.deepcopy(agent.state_dict())
    agent.train_step(random_batch(32), n_demo=0)
    for name in ("actor_target", "critic_target"):
        for key, value in agent.state_dict()[name].items():
            torch.testing.assert_close(value, before[name][key])
            torch.testing.assert_close(value, before[name.removesuffix("_target")][key])
    assert not torch.equal(agent.actor.net[0].weight, before["actor"]["net.0.weight"])
    assert not torch.equal(agent.critic.net[0].weight, before["critic"]["net.0.weight"])


def test_q_filter_pass_rate_uses_the_critic_on_demo_rows():
    torch.manual_seed(0)
    agent = DDPGAgent(small_config(method="ddpg-demo-her"), DIMS)
    batch, n_demo = random_batch(32), 8
    actor_before = copy.deepcopy(agent.actor)
    stats = agent.train_step(batch, n_demo)
    # The critic is not changed by the actor step, so it can be re-queried afterwards.
    demo = slice(32 - n_demo, None)
    obs, goal = agent._inputs(batch.obs[demo], batch.goal[demo])
    with torch.no_grad():
        q_demo = agent.critic(obs, goal, torch.as_tensor(batch.action[demo]))
        q_pi = agent.critic(obs, goal, actor_before(obs, goal))
        mask = (q_demo > q_pi).float()
        expected_bc = (
            mask[:, None] * (actor_before(obs, goal) - torch.as_tensor(batch.action[demo])) ** 2
        ).sum()
    assert stats.q_filter_pass_rate == pytest.approx(mask.mean().item())
    assert stats.bc_loss == pytest.approx(expected_bc.item(), rel=1e-5)


def test_without_q_filter_every_demo_row_is_cloned():
    torch.manual_seed(0)
    agent = DDPGAgent(small_config(method="ddpg-demo", q_filter=False, lambda1=0.0, lambda2=1.0), DIMS)
    batch = random_batch(32)
    with torch.no_grad():
        obs, goal = agent._inputs(batch.obs[-8:], batch.goal[-8:])
        expected = ((agent.actor(obs, goal) - torch.as_tensor(batch.action[-8:])) ** 2).sum().item()
    stats = agent.train_step(batch, n_demo=8)
    assert stats.bc_loss == pytest.approx(expected, rel=1e-5)
    assert stats.actor_loss == pytest.approx(expected, rel=1e-5)


def test_the_grip_command_can_be_left_out_of_the_action_penalty():
    dims = EnvDims(obs=4, goal=2, action=3, grip_dim=2)
    for penalise_grip, penalised_columns in ((True, slice(None)), (False, slice(0, 2))):
        torch.manual_seed(0)
        agent = DDPGAgent(small_config(method="ddpg-her", penalise_grip=penalise_grip), dims)
        batch = random_batch(32)
        with torch.no_grad():
            pi = agent.actor(*agent._inputs(batch.obs, batch.goal))
        # The left-out column counts as 0 in the mean: the other columns keep their weight.
        expected_penalty = (pi[:, penalised_columns] ** 2).sum().item() / pi.numel()
        stats = agent.train_step(batch, n_demo=0)  # without demos: actor loss = -mean Q + penalty
        assert stats.actor_loss + stats.mean_q == pytest.approx(expected_penalty, rel=1e-4)


def test_no_demo_rows_report_nan_bc_statistics():
    torch.manual_seed(0)
    stats = DDPGAgent(small_config(method="ddpg-her"), DIMS).train_step(random_batch(32), n_demo=0)
    assert np.isnan(stats.bc_loss) and np.isnan(stats.q_filter_pass_rate)
    assert np.isfinite(stats.critic_loss) and np.isfinite(stats.actor_loss)


def test_state_dict_round_trip_continues_identically():
    torch.manual_seed(0)
    agent = DDPGAgent(small_config(method="ddpg-demo-her"), DIMS)
    agent.update_normalisers(np.random.default_rng(0).normal(size=(50, 4)), np.ones((50, 2)))
    agent.train_step(random_batch(32, seed=1), n_demo=8)
    torch.manual_seed(1)
    clone = DDPGAgent(small_config(method="ddpg-demo-her"), DIMS)
    clone.load_state_dict(copy.deepcopy(agent.state_dict()))
    batch = random_batch(32, seed=2)
    assert agent.train_step(batch, 8) == clone.train_step(batch, 8)
    np.testing.assert_array_equal(agent.act(batch.obs, batch.goal), clone.act(batch.obs, batch.goal))


def test_an_n_step_row_bootstraps_with_gamma_to_its_steps():
    torch.manual_seed(0)
    agent = DDPGAgent(small_config(gamma=0.9, clip_return=False), DIMS)
    batch = random_batch(32)._replace(steps=np.array([1, 2, 3, 1] * 8, dtype=np.int64))
    reward, action = torch.as_tensor(batch.reward), torch.as_tensor(batch.action)
    with torch.no_grad():
        next_obs = agent.obs_norm(torch.as_tensor(batch.next_obs))
        obs, goal = agent._inputs(batch.obs, batch.goal)
        next_q = agent.critic_target(next_obs, goal, agent.actor_target(next_obs, goal))
        q = agent.critic(obs, goal, action)

    def loss(discount: torch.Tensor | float) -> float:
        target = torch.clamp(reward + discount * next_q, max=0.0)  # returns of 0/-1 rewards are <= 0
        return torch.mean((target - q) ** 2).item()

    expected = loss(0.9 ** torch.as_tensor(batch.steps, dtype=torch.float32))
    assert agent.train_step(batch, n_demo=0).critic_loss == pytest.approx(expected, rel=1e-5)
    assert expected != pytest.approx(loss(0.9), rel=1e-3)


def test_target_policy_noise_draws_from_torchs_generator_and_is_off_by_default():
    def critic_loss(seed: int, **options) -> float:
        torch.manual_seed(0)
        agent = DDPGAgent(small_config(**options), DIMS)
        torch.manual_seed(seed)
        return agent.train_step(random_batch(32), n_demo=0).critic_loss

    assert critic_loss(1) == critic_loss(2)
    smoothed = critic_loss(1, target_policy_noise=0.3)
    assert smoothed == critic_loss(1, target_policy_noise=0.3)
    assert smoothed != critic_loss(2, target_policy_noise=0.3) and smoothed != critic_loss(1)


def test_a_layer_normed_critic_has_a_norm_per_hidden_layer_and_round_trips():
    torch.manual_seed(0)
    config = small_config(method="ddpg-demo-her", critic_layer_norm=True, target_policy_noise=0.2, n_step=3)
    agent = DDPGAgent(config, DIMS)
    norms = [layer for layer in agent.critic.net if isinstance(layer, torch.nn.LayerNorm)]
    assert len(norms) == config.hidden_layers
    assert not any(isinstance(layer, torch.nn.LayerNorm) for layer in agent.actor.net)
    agent.train_step(random_batch(32, seed=1), n_demo=8)
    clone = DDPGAgent(config, DIMS)
    clone.load_state_dict(copy.deepcopy(agent.state_dict()))
    batch = random_batch(32, seed=2)
    torch.manual_seed(5)
    first = agent.train_step(batch, 8)
    torch.manual_seed(5)
    assert clone.train_step(batch, 8) == first
    with pytest.raises(ValueError, match="n_step must be at least 1"):
        small_config(n_step=0)
    with pytest.raises(ValueError, match="target_policy_noise must be a non-negative"):
        small_config(target_policy_noise=-0.1)


def test_cuda_is_refused_without_a_device():
    if torch.cuda.is_available():
        pytest.skip("a CUDA device is present")
    with pytest.raises(ValueError, match="cuda"):
        resolve_device("cuda")
    assert resolve_device("auto") == torch.device("cpu")


def test_layering_agents_do_not_import_mujoco_and_replay_does_not_import_torch():
    code = (
        "import sys, dynacloth.replay; assert 'torch' not in sys.modules, 'replay imported torch'\n"
        "import dynacloth.agents.agent; assert 'mujoco' not in sys.modules, 'agents imported mujoco'\n"
        "import dynacloth.training.commands"
    )
    subprocess.run([sys.executable, "-c", code], check=True, cwd=Path(__file__).parents[2])
