"""The dynamic tasks really are dynamic: a slow pick-and-place fails them, a fast swing solves them.

The static task is the control: the same kind of slow carry solves Diagonal Folding up to v1 (on v2 it drags
the corner that should stay, and the 0.5 m/s demonstrator's carry is the control). The full success
rates over 20 seeds come from ``python scripts/check_dynamic.py`` (see the README). Every claim is
checked on each distinct environment of v1 and v2; v0's own reference swings keep their checks on v0 in
the default run, and its other checks (frozen since v1) are slow tests (``-m slow``). The default run plays
each claim on seed 0; seed 1 replays them all as slow tests (an episode costs seconds of cloth simulation).
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from dynacloth.demos import motions
from dynacloth.envs import task_entry

SEEDS = (0, pytest.param(1, marks=pytest.mark.slow))
VERSIONS = ("v0", "v1", "v2")
"""Every version of the suite; a task a version did not change is played at its newest before it."""


def env_ids(task: str) -> list[str]:
    """The task's environment in every version of the suite, each once (PlaceOnTable-v1 is v2's too)."""
    return list(dict.fromkeys(task_entry(task, version).env_id for version in VERSIONS))


def final_info(env_id: str, make_motion, seed: int) -> dict:
    env = gym.make(env_id).unwrapped
    env.reset(seed=seed)
    motion = make_motion()
    motion.reset(env)
    info: dict = {}
    for _ in range(env.horizon):
        _, _, _, _, info = env.step(motion())
    info["distance"] = np.linalg.norm(env.world.node_positions(env.goal_nodes) - env.goal, axis=1)
    info["anchor_drift"] = env.anchor_drift()
    return info


@pytest.mark.parametrize("version", ["v0", "v1"])
@pytest.mark.parametrize("seed", SEEDS)
def test_slow_carry_solves_the_static_task(version: str, seed: int) -> None:
    info = final_info(f"dynacloth/DiagonalFold-{version}", lambda: motions.diagonal_carry(speed=0.1), seed)
    assert info["is_success"], info["distance"]


@pytest.mark.parametrize("seed", SEEDS)
def test_on_v2_the_slow_carry_drags_corner_c_out_of_its_threshold(seed: int) -> None:
    # Laying corner A slowly next to C drags C along (6-8 cm on these seeds): v2 counts it a failure,
    # while the 0.5 m/s demonstrator below folds in place.
    info = final_info("dynacloth/DiagonalFold-v2", lambda: motions.diagonal_carry(speed=0.1), seed)
    assert info["anchor_drift"] > 0.05
    assert not info["is_success"]


@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize("version", ["v1", "v2"])
def test_the_diagonal_demonstrator_folds_the_cloth_in_place(seed: int, version: str) -> None:
    # Its 0.5 m/s carry leaves corner C within the goal threshold of where it was (the 0.1 m/s carry
    # above pushes it 6-8 cm on v1: laying the corner slowly next to C drags C along).
    env_id = f"dynacloth/DiagonalFold-{version}"
    info = final_info(env_id, motions.reference_motions(env_id)["swing"], seed)
    assert info["is_success"], info["distance"]
    assert info["anchor_drift"] <= 0.05, info["anchor_drift"]


QUASI_STATIC = {
    "sideways-corner": motions.sideways_quasi_static,
    "sideways-edge-midpoint": lambda: motions.sideways_quasi_static(grasp_u=0.5),
    "placing": motions.place_quasi_static,
}


@pytest.mark.parametrize("seed", SEEDS)
@pytest.mark.parametrize(
    ("env_id", "slow"),
    [
        pytest.param(
            env_id,
            QUASI_STATIC[name],
            id=f"{name}-{env_id.rsplit('-', 1)[1]}",
            marks=[pytest.mark.slow] if env_id.endswith("-v0") else [],  # frozen: v1 and v2 stay checked
        )
        for name, task in [
            ("sideways-corner", "sideways-fold"),
            ("sideways-edge-midpoint", "sideways-fold"),
            ("placing", "place-on-table"),
        ]
        for env_id in env_ids(task)
    ],
)
def test_quasi_static_motion_fails_the_dynamic_tasks(env_id: str, slow, seed: int) -> None:
    info = final_info(env_id, slow, seed)
    assert not info["is_success"], info["distance"]
    assert not info["sim_unstable"]


@pytest.mark.parametrize("env_id", env_ids("place-on-table"))
@pytest.mark.parametrize("seed", SEEDS)
def test_fast_swing_solves_placing(env_id: str, seed: int) -> None:
    info = final_info(env_id, motions.reference_motions(env_id)["swing"], seed)
    assert info["is_success"], info["distance"]
    assert not info["sim_unstable"]


@pytest.mark.parametrize("version", ["v1", "v2"])
@pytest.mark.parametrize("seed", SEEDS)
def test_corner_holding_swing_solves_sideways(seed: int, version: str) -> None:
    env_id = f"dynacloth/SidewaysFold-{version}"
    info = final_info(env_id, motions.reference_motions(env_id)["swing"], seed)
    assert info["is_success"], info["distance"]
    assert not info["sim_unstable"]
    assert info["anchor_drift"] <= 0.05  # a fold: the far corners stay where they were


@pytest.mark.parametrize("task", ["DiagonalFold", "SidewaysFold"])
def test_dragging_the_cloth_moves_its_anchor_points(task: str) -> None:
    # The goals can be reached without a fold by sliding the whole cloth (a light cloth slides easily);
    # anchor_drift is what tells the two apart, so it must see a drag.
    env = gym.make(f"dynacloth/{task}-v1").unwrapped
    env.reset(seed=0)
    assert env.anchor_drift() == 0.0
    drag = motions.ScriptedMotion(
        [motions.Hold(1, grip=True), motions.Sweep((-0.5, -0.5, 0.0), steps=30, grip=True)]
    )
    drag.reset(env)
    for _ in range(60):
        env.step(drag())
    assert env.anchor_drift() > 0.1


def test_placing_has_no_anchor_points() -> None:
    env = gym.make("dynacloth/PlaceOnTable-v1").unwrapped
    env.reset(seed=0)
    assert env.anchor_drift() is None


@pytest.mark.slow  # ten full v0 episodes, about a minute: a frozen version's property
def test_fast_swing_solves_some_sideways_episodes_on_v0() -> None:
    # On v0 the fling is chaotic: where the unreachable corner lands varies from episode to episode, and
    # the reference swing solves about a quarter of them (seeds 1, 2, 6 and 8 of 0-9, some by millimetres,
    # so ten seeds keep the claim robust to floating-point differences between machines).
    outcomes = [final_info("dynacloth/SidewaysFold-v0", motions.sideways_swing, seed) for seed in range(10)]
    assert any(info["is_success"] for info in outcomes), [info["distance"] for info in outcomes]
    assert not any(info["sim_unstable"] for info in outcomes)
