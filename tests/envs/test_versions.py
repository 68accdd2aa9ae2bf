"""Environment versions: v0 stays frozen, names resolve to the latest version, ids to their own."""

from __future__ import annotations

import importlib
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

from dynacloth.envs import LATEST_TASKS, TASK_NAMES, TASKS, task_entry
from dynacloth.sim.config import WorldConfig
from dynacloth.sim.versions import LATEST_VERSION, VERSIONS, goal_includes_anchors, physics_preset

V0_TRAJECTORIES = Path(__file__).parent / "data" / "v0_trajectories.npz"
V0_IDS = {
    "diagonal": "dynacloth/DiagonalFold-v0",
    "sideways": "dynacloth/SidewaysFold-v0",
    "place": "dynacloth/PlaceOnTable-v0",
}


@pytest.mark.parametrize("name", sorted(V0_IDS))
def test_v0_replays_the_trajectories_recorded_before_v1_existed(name: str) -> None:
    expected = np.load(V0_TRAJECTORIES)[name]
    env = gym.make(V0_IDS[name]).unwrapped
    obs, _ = env.reset(seed=3)
    rng = np.random.default_rng(3)
    played = [obs["observation"]]
    for _ in range(len(expected) - 1):
        action = rng.uniform(-1, 1, env.action_space.shape).astype(np.float32)
        if action.shape[0] == 4:
            action[3] = 1.0
        obs, *_ = env.step(action)
        played.append(obs["observation"])
    # Bit-identical on one machine; the tolerance leaves room for another CPU's rounding, which random
    # bang-bang actions amplify within a few steps. Any change of physics moves these by millimetres.
    np.testing.assert_allclose(np.array(played)[:6], expected[:6], atol=1e-6)


def test_the_dataclass_defaults_are_the_latest_preset() -> None:
    assert WorldConfig() == physics_preset(LATEST_VERSION)
    assert physics_preset("v0") != physics_preset(LATEST_VERSION)


def test_every_task_is_registered_in_each_version_that_changed_it() -> None:
    registered = {(t.name, t.version) for t in TASKS}
    folding = {(n, v) for n in ("diagonal-fold", "sideways-fold") for v in VERSIONS}
    assert registered == folding | {("place-on-table", "v0"), ("place-on-table", "v1")}
    for task in TASKS:
        env = gym.make(task.env_id).unwrapped
        assert env.version == task.version
        assert env.world_config == physics_preset(task.version)


def test_names_mean_the_latest_version_and_ids_their_own() -> None:
    assert [t.name for t in LATEST_TASKS] == list(TASK_NAMES)
    assert task_entry("sideways-fold").env_id == f"dynacloth/SidewaysFold-{LATEST_VERSION}"
    assert task_entry("place-on-table").env_id == "dynacloth/PlaceOnTable-v1"
    assert task_entry("dynacloth/SidewaysFold-v0").version == "v0"
    with pytest.raises(ValueError, match="unknown task"):
        task_entry("dynacloth/SidewaysFold-v9")


def test_a_name_at_a_version_is_the_task_as_that_version_of_the_suite_had_it() -> None:
    assert task_entry("sideways-fold", "v1").env_id == "dynacloth/SidewaysFold-v1"
    assert task_entry("place-on-table", "v2").env_id == "dynacloth/PlaceOnTable-v1"
    assert task_entry("place-on-table", "v0").env_id == "dynacloth/PlaceOnTable-v0"
    with pytest.raises(ValueError, match="unknown environment version 'v9'"):
        task_entry("sideways-fold", "v9")


@pytest.mark.parametrize("task", LATEST_TASKS, ids=lambda t: t.name)
def test_an_env_built_without_a_version_is_its_tasks_latest(task) -> None:
    module, _, name = task.entry_point.partition(":")
    env_class = getattr(importlib.import_module(module), name)
    assert env_class.latest_version == task.version


def test_v2_changed_the_success_of_the_folding_tasks_not_the_physics() -> None:
    assert physics_preset("v2") == physics_preset("v1")
    assert [goal_includes_anchors(v) for v in VERSIONS] == [False, False, True]


def test_an_unknown_version_is_refused_by_name() -> None:
    with pytest.raises(ValueError, match="unknown environment version 'v9'"):
        physics_preset("v9")


def test_a_vector_env_of_an_old_version_builds_that_version() -> None:
    vec = gym.make_vec("dynacloth/DiagonalFold-v0", num_envs=2, vectorization_mode="vector_entry_point")
    assert all(env.unwrapped.version == "v0" for env in vec.envs)
    vec.close()


def test_a_world_spec_is_a_preset_with_fields_changed() -> None:
    from dynacloth.sim.versions import physics_preset, world_config_from_spec

    assert world_config_from_spec("v0") == ("v0", physics_preset("v0"))
    version, config = world_config_from_spec("v1:gripper.response_time=0.05,cloth.self_collision=false")
    assert version == "v1" and config.gripper.response_time == 0.05 and config.cloth.self_collision is False
    assert config.cloth.mass == physics_preset("v1").cloth.mass
    with pytest.raises(ValueError, match="not section.field=value"):
        world_config_from_spec("v1:gripper.no_such_field=1")
    with pytest.raises(ValueError, match="unknown environment version"):
        world_config_from_spec("v9")
