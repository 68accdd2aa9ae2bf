"""Bad actions, bad configs and a diverging simulation give clear errors or a clean truncation."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from dynacloth.envs import TASKS, task_entry
from dynacloth.sim.config import ClothConfig, DomainRandomisation, PhysicsConfig, WorldConfig

IDS = [t.env_id for t in TASKS]


@pytest.mark.parametrize("env_id", IDS)
@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_action_is_refused(env_id: str, bad: float) -> None:
    env = gym.make(env_id)
    env.reset(seed=0)
    action = np.zeros(env.action_space.shape)
    action[0] = bad
    with pytest.raises(ValueError, match="action: must be finite"):
        env.step(action)


@pytest.mark.parametrize("env_id", IDS)
def test_wrong_action_shape_is_refused(env_id: str) -> None:
    env = gym.make(env_id)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action: expected shape"):
        env.step(np.zeros(env.action_space.shape[0] + 1))


@pytest.mark.parametrize("env_id", IDS)
def test_out_of_range_action_is_clipped(env_id: str) -> None:
    big, clipped = gym.make(env_id).unwrapped, gym.make(env_id).unwrapped
    big.reset(seed=1)
    clipped.reset(seed=1)
    action = np.full(big.action_space.shape, 7.0)
    a = big.step(action)[0]["observation"]
    b = clipped.step(np.ones(big.action_space.shape))[0]["observation"]
    np.testing.assert_array_equal(a, b)


def test_unknown_observed_points_names_the_field() -> None:
    with pytest.raises(ValueError, match="observed_points"):
        gym.make("dynacloth/DiagonalFold-v0", observed_points=6)


@pytest.mark.parametrize(
    ("build", "field"),
    [
        (lambda: ClothConfig(mass=-0.1), "ClothConfig.mass"),
        (lambda: ClothConfig(nodes_per_side=2), "ClothConfig.nodes_per_side"),
        (lambda: ClothConfig(friction=float("nan")), "ClothConfig.friction"),
        (lambda: PhysicsConfig(substeps=0), "PhysicsConfig.substeps"),
        (lambda: PhysicsConfig(timestep=0.0), "PhysicsConfig.timestep"),
        (lambda: DomainRandomisation(mass_scale=(1.2, 0.8)), "DomainRandomisation.mass_scale"),
    ],
)
def test_invalid_config_names_the_field(build, field: str) -> None:
    with pytest.raises(ValueError, match=field.replace(".", r"\.")):
        build()


def test_wrong_config_type_is_refused() -> None:
    with pytest.raises(TypeError, match="world_config"):
        gym.make("dynacloth/DiagonalFold-v0", world_config={"mass": 1.0})


def test_unknown_task_name_lists_the_known_ones() -> None:
    with pytest.raises(ValueError, match="sideways-fold"):
        task_entry("napkin-origami")


@pytest.mark.parametrize("env_id", IDS)
def test_diverging_simulation_truncates_with_finite_observation(env_id: str) -> None:
    env = gym.make(env_id).unwrapped
    obs, _ = env.reset(seed=0)
    env.step(np.zeros(env.action_space.shape))
    # Kick the cloth far beyond anything physical: one node at 1000 m/s.
    env.world.data.qvel[env.world.index.node_dof[0]] = 1000.0
    with pytest.warns(UserWarning, match="diverged"):
        obs, reward, terminated, truncated, info = env.step(np.zeros(env.action_space.shape))
    assert truncated and not terminated
    assert info["sim_unstable"] is True
    for value in obs.values():
        assert np.all(np.isfinite(value))
    # The environment recovers on reset.
    obs, info = env.reset(seed=1)
    obs, *_, info = env.step(np.zeros(env.action_space.shape))
    assert info["sim_unstable"] is False


def test_randomised_physics_changes_between_episodes_and_stays_seeded() -> None:
    config = WorldConfig(randomisation=DomainRandomisation(mass_scale=(0.5, 2.0), friction_scale=(0.5, 1.5)))
    env = gym.make("dynacloth/DiagonalFold-v1", world_config=config).unwrapped
    nominal = config.cloth.mass
    masses = []
    for seed in (0, 1, 0):
        env.reset(seed=seed)
        masses.append(env.world.model.body_mass[env.world.index.node_body].sum())
    assert masses[0] != pytest.approx(masses[1])
    assert masses[0] == pytest.approx(masses[2])
    assert 0.5 * nominal <= min(masses) and max(masses) <= 2.0 * nominal
