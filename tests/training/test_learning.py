"""The agent learns: on PointReach, DDPG+HER solves the task on a budget where plain DDPG does not."""

import pytest

from dynacloth.training.evaluate import evaluate
from dynacloth.training.train import train
from tests.toy_goal_env import register_toy_env, tiny_config

BUDGET_EPOCHS = 5
"""5 epochs x 10 cycles x 2 episodes x 20 steps = 2000 env steps and 1000 updates."""


@pytest.fixture(scope="module")
def success_rates(tmp_path_factory):
    env_id = register_toy_env()
    rates = {}
    for method in ("ddpg-her", "ddpg"):
        run_dir = tmp_path_factory.mktemp(method)
        # The defaults' overlapped collection, as a user's run has it.
        config = tiny_config(method=method, seed=0, n_epochs=BUDGET_EPOCHS, overlap_collection=True)
        train(env_id, config, run_dir, progress_bar=False)
        rates[method] = evaluate(run_dir, episodes=100, policy="last").success_rate
    return rates


def test_ddpg_her_solves_point_reach(success_rates):
    assert success_rates["ddpg-her"] >= 0.9, success_rates


def test_ddpg_without_her_does_worse_on_the_same_budget(success_rates):
    assert success_rates["ddpg"] <= success_rates["ddpg-her"] - 0.4, success_rates


def test_ddpg_her_solves_point_reach_with_episodes_played_two_cycles_ahead(tmp_path):
    # n_collectors=2: each cycle's episodes are played by a policy two cycles old.
    config = tiny_config(
        method="ddpg-her", seed=0, n_epochs=BUDGET_EPOCHS, overlap_collection=True, n_collectors=2
    )
    train(register_toy_env(), config, tmp_path, progress_bar=False)
    assert evaluate(tmp_path, episodes=100, policy="last").success_rate >= 0.9


def test_ddpg_her_solves_point_reach_with_the_options_beyond_the_paper(tmp_path):
    # A layer-normed critic, TD3's target-policy smoothing and 3-step returns, all at once.
    options = {"critic_layer_norm": True, "target_policy_noise": 0.2, "n_step": 3}
    config = tiny_config(method="ddpg-her", seed=0, n_epochs=BUDGET_EPOCHS, **options)
    train(register_toy_env(), config, tmp_path, progress_bar=False)
    assert evaluate(tmp_path, episodes=100, policy="last").success_rate >= 0.9


@pytest.mark.slow
@pytest.mark.parametrize("seed", [1, 2, 3])
def test_the_gap_holds_on_other_seeds(tmp_path, seed):
    env_id = register_toy_env()
    rates = {}
    for method in ("ddpg-her", "ddpg"):
        config = tiny_config(method=method, seed=seed, n_epochs=BUDGET_EPOCHS)
        train(env_id, config, tmp_path / method, progress_bar=False)
        rates[method] = evaluate(tmp_path / method, episodes=100, policy="last").success_rate
    assert rates["ddpg-her"] >= 0.9, rates
    assert rates["ddpg"] <= rates["ddpg-her"] - 0.4, rates


@pytest.mark.slow
def test_paper_sized_config_runs_an_epoch_with_demos(tmp_path):
    """The default 4 x 256 networks, 1024 (896 + 128) batches and 20 x 40 updates, one epoch."""
    from dynacloth.agents.config import DDPGConfig
    from tests.toy_goal_env import record_demos

    config = DDPGConfig(method="ddpg-demo-her", n_epochs=1)
    result = train(register_toy_env(), config, tmp_path, demos=record_demos(20, seed=0), progress_bar=False)
    row = result.progress[0]
    assert row["total/episodes"] == 20 and 0.0 <= row["losses/q_filter_pass_rate"] <= 1.0
