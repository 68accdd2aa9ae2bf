"""The dynamic tasks really are dynamic: a slow pick-and-place fails them, a fast swing solves them.

The static task is the control: the same kind of slow carry solves Diagonal Folding. The full success
rates over 20 seeds come from ``python scripts/check_dynamic.py`` (see the README). Every claim is
checked on the latest version; v0's own reference swings keep their checks on v0.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from dynacloth.demos import motions

SEEDS = (0, 1)
VERSIONS = ("v0", "v1")


def final_info(env_id: str, make_motion, seed: int) -> dict:
    env = gym.make(env_id).unwrapped
    env.reset(seed=seed)
    motion = make_motion()
    motion.reset(env)
    info: dict = {}
    for _ in range(env.horizon):
        _, _, _, _, info = env.step(motion())
    info["distance"] = np.linalg.norm(env.world.node_positions(env.goal_nodes) - env.goal, axis=1)
    return info


@pytest.mark.parametrize("version", VERSIONS)
@pytest.mark.parametrize("seed", SEEDS)
def test_slow_carry_solves_the_static_task(version: str, seed: int) -> None:
    info = final_info(f"dynacloth/DiagonalFold-{version}", lambda: motions.diagonal_carry(speed=0.1), seed)
    assert info["is_success"], info["distance"]


@pytest.mark.parametrize("version", VERSIONS)
@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize(
    ("task", "slow"),
    [
        ("SidewaysFold", motions.sideways_quasi_static),
        ("SidewaysFold", lambda: motions.sideways_quasi_static(grasp_u=0.5)),
        ("PlaceOnTable", motions.place_quasi_static),
    ],
    ids=["sideways-corner", "sideways-edge-midpoint", "placing"],
)
def test_quasi_static_motion_fails_the_dynamic_tasks(task: str, slow, seed: int, version: str) -> None:
    info = final_info(f"dynacloth/{task}-{version}", slow, seed)
    assert not info["is_success"], info["distance"]
    assert not info["sim_unstable"]


@pytest.mark.parametrize("version", VERSIONS)
@pytest.mark.parametrize("seed", SEEDS)
def test_fast_swing_solves_placing(version: str, seed: int) -> None:
    env_id = f"dynacloth/PlaceOnTable-{version}"
    info = final_info(env_id, motions.reference_motions(env_id)["swing"], seed)
    assert info["is_success"], info["distance"]
    assert not info["sim_unstable"]


@pytest.mark.parametrize("seed", SEEDS)
def test_corner_holding_swing_solves_sideways_on_v1(seed: int) -> None:
    env_id = "dynacloth/SidewaysFold-v1"
    info = final_info(env_id, motions.reference_motions(env_id)["swing"], seed)
    assert info["is_success"], info["distance"]
    assert not info["sim_unstable"]


def test_fast_swing_solves_some_sideways_episodes_on_v0() -> None:
    # On v0 the fling is chaotic: where the unreachable corner lands varies from episode to episode, and
    # the reference swing solves about a quarter of them (seeds 1, 2, 6 and 8 of 0-9, some by millimetres,
    # so ten seeds keep the claim robust to floating-point differences between machines).
    outcomes = [final_info("dynacloth/SidewaysFold-v0", motions.sideways_swing, seed) for seed in range(10)]
    assert any(info["is_success"] for info in outcomes), [info["distance"] for info in outcomes]
    assert not any(info["sim_unstable"] for info in outcomes)
