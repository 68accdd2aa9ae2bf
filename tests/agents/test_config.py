import dataclasses
import inspect

import pytest

from dynacloth.agents import config as config_module
from dynacloth.agents.config import METHODS, DDPGConfig


def test_defaults_are_the_papers():
    config = DDPGConfig()
    assert (config.hidden_layers, config.hidden_units) == (4, 256)
    assert (config.batch_size, config.demo_batch_size, config.agent_batch_size) == (1024, 128, 896)
    assert (config.q_weight, config.bc_weight) == (0.001, 0.0078)
    assert config.future_p == pytest.approx(0.8)
    assert (config.n_cycles, config.n_batches, config.n_test_rollouts) == (20, 40, 10)
    assert (config.polyak, config.norm_eps, config.norm_clip, config.clip_obs) == (0.8, 0.01, 5.0, 200.0)


@pytest.mark.parametrize(
    ("method", "her", "demos", "q_weight", "bc_weight", "agent_rows"),
    [
        ("ddpg", False, False, 1.0, 0.0, 1024),
        ("ddpg-her", True, False, 1.0, 0.0, 1024),
        ("ddpg-demo", False, True, 0.001, 0.0078, 896),
        ("ddpg-demo-her", True, True, 0.001, 0.0078, 896),
    ],
)
def test_methods_switch_her_demos_and_loss_weights(method, her, demos, q_weight, bc_weight, agent_rows):
    config = DDPGConfig(method=method)
    assert (config.use_her, config.use_demos) == (her, demos)
    assert (config.q_weight, config.bc_weight, config.agent_batch_size) == (q_weight, bc_weight, agent_rows)
    assert config.future_p == (pytest.approx(0.8) if her else 0.0)
    assert set(METHODS) == {"ddpg", "ddpg-her", "ddpg-demo", "ddpg-demo-her"}


def test_explicit_lambdas_override_the_method_defaults():
    config = DDPGConfig(method="ddpg-demo-her", lambda1=0.5, lambda2=0.25)
    assert (config.q_weight, config.bc_weight) == (0.5, 0.25)
    assert DDPGConfig(method="ddpg", lambda2=0.25).bc_weight == 0.0


@pytest.mark.parametrize(
    ("overrides", "field"),
    [
        ({"actor_lr": -1e-3}, "actor_lr"),
        ({"critic_lr": 0.0}, "critic_lr"),
        ({"method": "td3"}, "method"),
        ({"batch_size": 64, "demo_batch_size": 128}, "demo_batch_size"),
        ({"batch_size": 128, "demo_batch_size": 128}, "demo_batch_size"),
        ({"gamma": 1.0}, "gamma"),
        ({"polyak": 1.5}, "polyak"),
        ({"random_eps": -0.1}, "random_eps"),
        ({"noise_eps": float("nan")}, "noise_eps"),
        ({"replay_k": -1}, "replay_k"),
        ({"hidden_layers": 0}, "hidden_layers"),
        ({"n_batches": 0}, "n_batches"),
        ({"device": "tpu"}, "device"),
        ({"batch_size": 1024.0}, "batch_size"),
        ({"buffer_size": 1e6}, "buffer_size"),
        ({"q_filter": 1}, "q_filter"),
        ({"lambda2": -1.0}, "lambda2"),
        ({"torch_threads": 0}, "torch_threads"),
        ({"n_collectors": 0}, "n_collectors"),
        ({"n_collectors": 2, "overlap_collection": False}, "n_collectors"),
    ],
)
def test_invalid_values_name_the_field(overrides, field):
    with pytest.raises(ValueError, match=rf"DDPGConfig\.{field} "):
        DDPGConfig(**overrides)


def test_demo_batch_may_exceed_batch_without_demos():
    assert DDPGConfig(method="ddpg-her", batch_size=64, demo_batch_size=128).agent_batch_size == 64


def test_ints_are_accepted_for_floats_and_dict_round_trip():
    config = DDPGConfig(actor_lr=1, max_u=2)
    assert DDPGConfig.from_dict(config.to_dict()) == config
    with pytest.raises(ValueError, match="no fields"):
        DDPGConfig.from_dict({**config.to_dict(), "learning_starts": 10})


def test_every_field_has_a_docstring():
    source = inspect.getsource(config_module)
    for field in dataclasses.fields(DDPGConfig):
        declaration = source.index(f"    {field.name}: ")
        assert source[source.index("\n", declaration) + 1 :].lstrip().startswith('"""'), field.name


def test_command_line_overrides_are_typed_by_field():
    overrides = config_module.parse_overrides(
        ["batch_size=256", "actor-lr=3e-4", "lambda2=none", "q_filter=false", "method=ddpg-her"]
    )
    assert overrides == {
        "batch_size": 256,
        "actor_lr": 3e-4,
        "lambda2": None,
        "q_filter": False,
        "method": "ddpg-her",
    }
    assert DDPGConfig(**overrides).batch_size == 256


@pytest.mark.parametrize(
    ("assignment", "message"),
    [
        ("batch_size", "field=value"),
        ("learning_starts=5", "no field 'learning_starts'"),
        ("batch_size=2.5", r"batch_size must be int"),
        ("q_filter=maybe", r"q_filter must be bool"),
        ("gamma=none", r"gamma must be float"),
    ],
)
def test_bad_overrides_name_the_field(assignment, message):
    with pytest.raises(ValueError, match=message):
        config_module.parse_overrides([assignment])
