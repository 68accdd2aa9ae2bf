"""Physical sanity of the cloth world: rest, contact, grasp, release, workspace, draping."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from dynacloth.envs.diagonal_fold import DiagonalFoldConfig, DiagonalFoldEnv
from dynacloth.envs.place_on_table import PlaceOnTableEnv
from dynacloth.envs.sideways_fold import SidewaysFoldConfig, SidewaysFoldEnv
from dynacloth.sim.config import GripperConfig
from dynacloth.sim.world import NO_NODE


def zeros(env) -> np.ndarray:
    return np.zeros(env.action_space.shape)


MAX_SPEED = GripperConfig().max_speed


def grip_action(velocity=(0.0, 0.0, 0.0), grip: bool = True) -> np.ndarray:
    """Action for a gripper velocity in m/s (clipped to the maximum speed) and a grip."""
    return np.array([*np.clip(np.asarray(velocity) / MAX_SPEED, -1, 1), 1.0 if grip else -1.0])


def test_cloth_at_rest_stays_flat_and_still() -> None:
    env = DiagonalFoldEnv()
    env.reset(seed=0)
    start = env.world.node_positions()
    for _ in range(100):
        env.step(grip_action(grip=False))
    end = env.world.node_positions()
    radius = env.world_config.cloth.node_radius
    assert np.abs(end[:, 2] - radius).max() < 2e-3  # flat on the table top
    assert np.abs(end - start).max() < 2e-3  # and nowhere it was not put
    assert np.linalg.norm(env.world.node_velocities(), axis=1).max() < 1e-2


def test_grasped_node_follows_gripper_and_released_node_falls() -> None:
    env = DiagonalFoldEnv()
    env.reset(seed=0)
    env.step(grip_action())
    node = env.world.grasped_nodes[0]
    assert node == env.world.index.node_at(0, 0)
    for _ in range(25):  # lift at 0.5 m/s for 0.5 s
        env.step(grip_action((0.0, 0.0, 0.5)))
    for _ in range(10):
        env.step(grip_action())
    gripper = env.world.gripper_positions()[0]
    corner = env.world.node_positions(np.array([node]))[0]
    assert gripper[2] > 0.2
    assert np.linalg.norm(corner - gripper) < 0.01
    env.step(grip_action(grip=False))
    assert env.world.grasped_nodes[0] == NO_NODE
    heights = []
    for _ in range(40):
        env.step(grip_action(grip=False))
        heights.append(env.world.node_positions(np.array([node]))[0, 2])
    # It lands on the rest of the cloth, which lay below it.
    assert heights[-1] < 0.05 and heights[-1] < heights[0] - 0.15


def test_grasp_fails_when_gripper_is_far() -> None:
    env = DiagonalFoldEnv(task_config=DiagonalFoldConfig(gripper_height=0.08))
    env.reset(seed=0)
    obs, *_ = env.step(grip_action())
    assert env.world.grasped_nodes[0] == NO_NODE
    assert obs["observation"][env.observation_layout.fields["grasp_state"]][0] == 0.0
    for _ in range(10):
        env.step(grip_action((0.0, 0.0, 0.5)))
    assert env.world.node_positions()[:, 2].max() < 0.01  # nothing was lifted


def test_no_node_sinks_through_the_table_when_pressed() -> None:
    env = DiagonalFoldEnv()
    env.reset(seed=0)
    env.step(grip_action())
    for _ in range(25):  # drag the corner 0.2 m across the cloth, pressing down hard
        env.step(grip_action((0.4, 0.4, -1.0)))
    nodes = env.world.node_positions()
    # The inextensible v1 cloth is dragged along as a whole, a little past the table's edge; every node
    # still over the table lies on it, none under its surface.
    over_table = np.all(np.abs(nodes[:, :2]) < env.world_config.table.half_size - 0.01, axis=1)
    assert over_table.sum() > 0.8 * len(nodes)
    assert nodes[over_table, 2].min() > -1e-3


def test_fold_lies_on_top_of_the_cloth_with_self_collision() -> None:
    env = DiagonalFoldEnv()
    env.reset(seed=0)
    env.step(grip_action())
    for _ in range(20):
        env.step(grip_action((0.0, 0.0, 0.5)))
    goal = env.goal[0]  # corner A's target
    for _ in range(60):
        gripper = env.world.gripper_positions()[0]
        target = goal + np.array([0.0, 0.0, 0.05])
        env.step(grip_action(np.clip((target - gripper) * 8, -1, 1)))
    for _ in range(30):
        env.step(grip_action((0.0, 0.0, -0.5), grip=False))
    corner = env.world.node_positions(np.array([env.world.index.node_at(0, 0)]))[0]
    radius = env.world_config.cloth.node_radius
    assert corner[2] > 2.5 * radius  # resting on the lower layer, not on the table


@pytest.mark.parametrize("env_cls", [DiagonalFoldEnv, SidewaysFoldEnv, PlaceOnTableEnv])
def test_workspace_limits_hold(env_cls) -> None:
    env = env_cls()
    env.reset(seed=2)
    workspace = env.workspace
    rng = np.random.default_rng(0)
    for _ in range(60):
        action = np.sign(rng.uniform(-1, 1, env.action_space.shape))
        env.step(action)
        assert workspace.contains(env.world.gripper_positions())


def test_sideways_gripper_cannot_reach_the_far_side_half() -> None:
    env = SidewaysFoldEnv()
    env.reset(seed=4)
    limit_x = env.workspace.high[0]
    centre = env.world.node_positions(np.array([env.world.index.node_at(0.5, 0.5)]))[0]
    assert limit_x == pytest.approx(centre[0] - env.task_config.half_cloth_margin, abs=1e-3)
    for _ in range(40):
        env.step(grip_action((MAX_SPEED, MAX_SPEED, 0.0), grip=False))
    gripper = env.world.gripper_positions()[0]
    assert gripper[0] == pytest.approx(limit_x)
    assert gripper[1] > centre[1] + 0.1  # free to cross the fold line


def test_sideways_fold_line_variant_stops_the_gripper_at_the_fold_line() -> None:
    env = SidewaysFoldEnv(task_config=SidewaysFoldConfig(workspace="fold-line"))
    env.reset(seed=4)
    fold_y = env.workspace.high[1]
    centre_y = env.world.node_positions(np.array([env.world.index.node_at(0.5, 0.5)]))[0, 1]
    assert fold_y == pytest.approx(centre_y, abs=1e-3)
    for _ in range(40):
        env.step(grip_action((0.0, MAX_SPEED, 0.0), grip=False))
    assert env.world.gripper_positions()[0, 1] == pytest.approx(fold_y)


def test_place_on_table_grippers_hold_the_top_corners_and_stay_off_the_table() -> None:
    env = PlaceOnTableEnv()
    env.reset(seed=0)
    held = [env.world.index.node_at(u, v) for u, v in env.held_corners_uv]
    np.testing.assert_array_equal(np.sort(env.world.grasped_nodes), np.sort(held))
    for _ in range(50):
        env.step(np.array([1.0, 0.0, 0.0]))
    edge = -env.world_config.table.half_size
    assert np.all(env.world.gripper_positions()[:, 0] <= edge + 1e-9)
    # The cloth still hangs: its free corners below the table top.
    assert np.all(env.world.node_positions(env.goal_nodes)[:, 2] < 0.0)


def test_cloth_over_the_table_edge_drapes() -> None:
    env = DiagonalFoldEnv(task_config=DiagonalFoldConfig(cloth_position_range=0.0))
    env.reset(seed=0)
    half = env.world_config.table.half_size
    # Shift the cloth so a third of it lies beyond the +x table edge, then let it settle.
    env.world.reset(np.array([half - 0.05, 0.0, 0.0]), env.world.gripper_positions(), env.np_random)
    start = env.world.node_positions()
    for _ in range(100):
        env.step(grip_action(grip=False))
    nodes = env.world.node_positions()
    beyond = start[:, 0] > half + 0.05
    assert beyond.sum() >= env.world_config.cloth.nodes_per_side
    assert nodes[beyond, 2].max() < -0.03  # the overhang hangs down
    on_table = start[:, 0] < half - 0.1
    assert np.abs(nodes[on_table, 2]).max() < 0.02  # the rest stays on the table


def test_rendering_shows_cloth_and_red_gripper() -> None:
    env = gym.make("dynacloth/DiagonalFold-v0", render_mode="rgb_array", render_width=160, render_height=120)
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (120, 160, 3) and frame.dtype == np.uint8
    red = (frame[..., 0] > 150) & (frame[..., 1] < 80) & (frame[..., 2] < 80)
    blue = (frame[..., 2] > 150) & (frame[..., 0] < 120)
    assert red.sum() > 3 and blue.sum() > 200
    env.close()


def test_a_gripper_with_a_response_time_approaches_the_commanded_velocity() -> None:
    import dataclasses

    from dynacloth.sim.config import WorldConfig

    tau = 0.05
    base = WorldConfig()
    lagged = dataclasses.replace(base, gripper=dataclasses.replace(base.gripper, response_time=tau))
    ideal_env, lagged_env = DiagonalFoldEnv(world_config=base), DiagonalFoldEnv(world_config=lagged)
    speed, dt = 0.5, base.physics.control_dt

    def heights(env) -> np.ndarray:
        """The gripper's rise after each of 10 steps lifting at `speed` from rest."""
        env.reset(seed=3)
        z0 = env.world.gripper_positions()[0, 2]
        rise = []
        for _ in range(10):
            env.step(grip_action((0, 0, speed)))
            rise.append(env.world.gripper_positions()[0, 2] - z0)
        return np.array(rise)

    assert np.allclose(heights(ideal_env), speed * dt * np.arange(1, 11))
    # From rest, substep k moves at v (1 - exp(-k h / tau)), the first-order response sampled at the
    # substeps; within 1 % of the continuous x(t) = v (t - tau (1 - exp(-t / tau))) after 0.2 s.
    h, substeps = base.physics.timestep, base.physics.substeps
    k = np.arange(1, 10 * substeps + 1)
    expected = np.cumsum(speed * h * (1 - np.exp(-k * h / tau)))[substeps - 1 :: substeps]
    lifted = heights(lagged_env)
    assert np.allclose(lifted, expected, rtol=1e-9, atol=1e-12)
    t = dt * 10
    assert lifted[-1] == pytest.approx(speed * (t - tau * (1 - np.exp(-t / tau))), rel=0.01)
    assert np.array_equal(heights(lagged_env), lifted)  # reset clears the lagged velocity
    with pytest.raises(ValueError, match="response_time"):
        GripperConfig(response_time=-0.01)
