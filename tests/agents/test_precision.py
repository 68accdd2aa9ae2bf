"""bf16 autocast touches only the networks' matrix products; everything a checkpoint holds stays float32."""

import copy

import pytest
import torch

from dynacloth.agents import precision as precision_module
from dynacloth.agents.agent import DDPGAgent
from dynacloth.agents.config import DDPGConfig
from dynacloth.agents.precision import resolve_precision
from tests.agents.test_agent import DIMS, random_batch, small_config

CPU = torch.device("cpu")
needs_bf16 = pytest.mark.skipif(
    not precision_module.bf16_is_fast(CPU), reason="this CPU has no native bfloat16"
)


def test_auto_falls_back_to_fp32_and_bf16_is_refused_where_it_would_be_emulated(monkeypatch):
    monkeypatch.setattr(precision_module, "bf16_is_fast", lambda device: False)
    assert resolve_precision("auto", CPU) == "fp32"
    assert resolve_precision("fp32", CPU) == "fp32"
    with pytest.raises(ValueError, match="no native bfloat16"):
        resolve_precision("bf16", CPU)
    monkeypatch.setattr(precision_module, "bf16_is_fast", lambda device: True)
    assert resolve_precision("auto", CPU) == "bf16"


def test_an_unknown_precision_is_a_config_error():
    with pytest.raises(ValueError, match="precision must be one of"):
        DDPGConfig(precision="fp16")


@needs_bf16
def test_a_bf16_step_keeps_float32_state_and_matches_float32_losses_closely():
    torch.manual_seed(0)
    fp32 = DDPGAgent(small_config(precision="fp32", hidden_units=64), DIMS)
    bf16 = DDPGAgent(small_config(precision="bf16", hidden_units=64), DIMS)
    bf16.load_state_dict(copy.deepcopy(fp32.state_dict()))
    batch = random_batch(32)
    exact, approximate = fp32.train_step(batch, n_demo=8), bf16.train_step(batch, n_demo=8)

    assert bf16.precision == "bf16"
    for name, tensor in bf16.state_dict()["critic"].items():
        assert tensor.dtype == torch.float32, name
    for state in bf16.critic_optimiser.state.values():
        assert state["exp_avg"].dtype == state["exp_avg_sq"].dtype == torch.float32
    # bfloat16 keeps 8 bits of mantissa: a few parts in a thousand per product.
    assert approximate.critic_loss == pytest.approx(exact.critic_loss, rel=0.05)
    assert approximate.mean_q == pytest.approx(exact.mean_q, rel=0.05, abs=1e-3)
    assert approximate.bc_loss == pytest.approx(exact.bc_loss, rel=0.05)
    # The weights moved by nearly the same step.
    for (name, a), b in zip(fp32.critic.state_dict().items(), bf16.critic.state_dict().values(), strict=True):
        assert torch.allclose(a, b, atol=2e-3), name


@needs_bf16
def test_acting_is_float32_whatever_the_update_precision():
    torch.manual_seed(0)
    agent = DDPGAgent(small_config(precision="bf16"), DIMS)
    batch = random_batch(5)
    actions = agent.act(batch.obs, batch.goal)
    expected = agent.actor(
        agent.obs_norm(torch.as_tensor(batch.obs)), agent.goal_norm(torch.as_tensor(batch.goal))
    )
    assert actions.dtype == expected.detach().numpy().dtype
    assert (actions == expected.detach().numpy()).all()
