"""Table 1's randomisation modes change how the gripper travels, never where a motion starts or ends."""

from __future__ import annotations

import json
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

from dynacloth.demos import motions
from dynacloth.demos.demonstrators import scripted_demonstrator
from dynacloth.demos.randomisation import MODES, MotionRandomisation, randomise
from dynacloth.envs import task_entry


def gripper_path(mode: str, seed: int = 0) -> tuple[np.ndarray, list[int], dict]:
    """Noise-free rollout of the diagonal demonstrator: gripper positions, segment index per step, info."""
    env = gym.make("dynacloth/DiagonalFold-v0").unwrapped
    env.reset(seed=seed)
    motion = scripted_demonstrator("dynacloth/DiagonalFold-v0", mode)(np.random.default_rng(7))
    motion.reset(env)
    positions, segments, info = [], [], {}
    for _ in range(env.horizon):
        action = motion()
        segments.append(motion._segment)
        _, _, _, _, info = env.step(action)
        positions.append(env.world.gripper_positions()[0].copy())
    return np.array(positions), segments, info


def segment_ends(positions: np.ndarray, segments: list[int]) -> np.ndarray:
    """Gripper position at the last step of every segment, and the final one."""
    ends = [positions[i] for i in range(1, len(segments)) if segments[i] != segments[i - 1]]
    return np.array([*ends, positions[-1]])


@pytest.mark.parametrize("mode", MODES[1:])
def test_modes_keep_the_waypoints_but_change_the_path(mode: str) -> None:
    reference, reference_segments, _ = gripper_path("none")
    randomised, segments, info = gripper_path(mode)  # success is Table 1's measure, not an invariant
    ends, reference_ends = segment_ends(randomised, segments), segment_ends(reference, reference_segments)
    assert ends.shape == reference_ends.shape
    # Every segment ends within the MoveTo tolerance (5 mm) of the same waypoint, plus the cloth's
    # slightly different response to a different path (the carry's start is the grasped corner).
    np.testing.assert_allclose(ends, reference_ends, atol=0.015)
    length = min(len(reference), len(randomised))
    if "trajectory" in mode:
        assert np.max(np.linalg.norm(randomised[:length] - reference[:length], axis=1)) > 0.01
    if "speed" in mode:
        assert segments != reference_segments  # segments end on other steps
    assert not info["sim_unstable"]


def test_sweeps_bend_and_come_back() -> None:
    sweep = motions.Sweep((0.0, 1.0, 0.2), steps=6, grip=True)
    motion = randomise(
        motions.ScriptedMotion([sweep]), MotionRandomisation(mode="trajectory"), np.random.default_rng(3)
    )
    (bent,) = motion.segments
    velocity, wobble = np.array(bent.velocity), np.array(bent.wobble)
    assert np.linalg.norm(wobble) > 0 and abs(np.dot(wobble, velocity)) < 1e-9
    half = bent.steps // 2
    displacement = half * (velocity + wobble) + half * (velocity - wobble)
    np.testing.assert_allclose(displacement, 6 * np.array(sweep.velocity))


def test_speed_keeps_a_sweeps_distance_and_the_speed_cap() -> None:
    sweep = motions.Sweep((0.0, 1.5, 0.0), steps=4, grip=True)
    rng = np.random.default_rng(0)
    for _ in range(20):
        (fast,) = randomise(motions.ScriptedMotion([sweep]), MotionRandomisation(mode="speed"), rng).segments
        np.testing.assert_allclose(np.array(fast.velocity) * fast.steps, np.array(sweep.velocity) * 4)
        assert np.max(np.abs(fast.velocity)) <= 2.0 + 1e-9


def test_speed_and_trajectory_keep_a_glides_end_and_change_its_timing_or_path() -> None:
    glide = motions.Glide(motions.gripper_start((0.0, 0.3, 0.0)), steps=20, grip=True)
    rng = np.random.default_rng(0)
    for mode in ("speed", "trajectory"):
        (changed,) = randomise(motions.ScriptedMotion([glide]), MotionRandomisation(mode=mode), rng).segments
        assert changed.target is glide.target
        if mode == "speed":
            assert 13 <= changed.steps <= 40 and changed.via_offset is None
        else:
            assert changed.steps == 20 and np.max(np.abs(changed.via_offset)) <= 0.04


def test_a_glide_ends_on_its_target_in_its_steps_through_its_detour() -> None:
    env = gym.make("dynacloth/DiagonalFold-v1").unwrapped
    env.reset(seed=0)
    start = env.world.gripper_positions()[0]
    glide = motions.Glide(
        motions.gripper_start((0.0, 0.1, 0.1)), steps=10, grip=False, via_offset=(0.05, 0, 0)
    )
    motion = motions.ScriptedMotion([glide, motions.Hold(1, grip=False)])
    motion.reset(env)
    path = []
    for _ in range(10):
        env.step(motion())
        path.append(env.world.gripper_positions()[0])
    assert motion._segment == 0
    np.testing.assert_allclose(path[-1], start + [0.0, 0.1, 0.1], atol=2e-3)
    np.testing.assert_allclose(path[4], start + [0.05, 0.05, 0.05], atol=5e-3)  # the bent midpoint


def test_same_generator_state_same_perturbation() -> None:
    make = scripted_demonstrator("sideways-fold", "speed+trajectory")
    first, second = make(np.random.default_rng(5)), make(np.random.default_rng(5))

    def drawn(segment) -> tuple:
        names = ("speed", "via_offset", "velocity", "wobble", "steps", "expected_steps")
        return tuple(getattr(segment, name, None) for name in names)

    assert [drawn(s) for s in first.segments] == [drawn(s) for s in second.segments]
    assert [drawn(s) for s in first.segments] != [drawn(s) for s in make(np.random.default_rng(6)).segments]


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"mode": "fast"}, "mode"),
        ({"speed_range": (0.0, 1.0)}, "speed_range"),
        ({"detour": -0.1}, "detour"),
    ],
)
def test_bad_randomisation_is_refused(kwargs, message) -> None:
    with pytest.raises(ValueError, match=message):
        MotionRandomisation(**kwargs)


def test_unknown_task_is_refused() -> None:
    with pytest.raises(ValueError, match="no scripted demonstrator"):
        scripted_demonstrator("fold-a-shirt")


@pytest.mark.parametrize(
    ("env_id", "seed"),
    [
        ("dynacloth/DiagonalFold-v0", 0),
        ("dynacloth/DiagonalFold-v0", 1),
        ("dynacloth/PlaceOnTable-v0", 0),
        ("dynacloth/DiagonalFold-v1", 0),
        ("dynacloth/DiagonalFold-v1", 1),
        ("dynacloth/SidewaysFold-v1", 2),
        ("dynacloth/SidewaysFold-v1", 3),
        ("dynacloth/PlaceOnTable-v1", 0),
        ("dynacloth/PlaceOnTable-v1", 1),
    ],
)
def test_demonstrators_succeed_without_randomisation(env_id: str, seed: int) -> None:
    # v0's Sideways demonstrator succeeds in about a quarter of the episodes (the fling is chaotic);
    # tests/envs/test_dynamic.py checks that some of seeds 0-9 are solved.
    _assert_demonstrator_succeeds(env_id, seed, "swing")


def test_the_tight_sideways_swing_succeeds_without_randomisation() -> None:
    _assert_demonstrator_succeeds("dynacloth/SidewaysFold-v2", 4, "tight-swing")


def test_the_tight_sideways_swing_is_the_searched_one() -> None:
    # The named motion's keywords are the search's best, which its evaluation (0.64 with noise) measured.
    search = Path(__file__).parents[2] / "results/demonstrators-v1-search/sideways-gain50.json"
    record = json.loads(search.read_text())
    keywords = {k: tuple(v) if isinstance(v, list) else v for k, v in record["keywords"].items()}
    assert motions.reference_motion("sideways-fold", "tight-swing").keywords == keywords


def test_an_unknown_motion_is_refused_with_the_tasks_motions() -> None:
    with pytest.raises(ValueError, match="diagonal-fold has no reference motion 'tight-swing'; it has swing"):
        scripted_demonstrator("diagonal-fold", motion="tight-swing")


def _assert_demonstrator_succeeds(env_id: str, seed: int, motion_name: str) -> None:
    task = task_entry(env_id).name
    env = gym.make(env_id).unwrapped
    env.reset(seed=seed)
    motion = scripted_demonstrator(env_id, "none", motion=motion_name)(np.random.default_rng(seed))
    motion.reset(env)
    info: dict = {}
    grasped = []
    for _ in range(env.horizon):
        _, _, _, _, info = env.step(motion())
        grasped.append(env.world.grasped_nodes[0])
    assert info["is_success"] and not info["sim_unstable"]
    if task == "diagonal-fold":  # the corner is grasped from the first step to the last, as in the paper
        assert grasped == [env.world.index.node_at(0.0, 0.0)] * env.horizon
