"""The cloth skin: a smooth visual surface through the nodes that never changes the physics."""

from __future__ import annotations

from collections import Counter

import gymnasium as gym
import numpy as np
import pytest

from dynacloth.sim.cloth_skin import (
    SKIN_GROUP,
    ClothSkin,
    SkinSpec,
    shell_faces,
    smooth_surface,
    spline_matrices,
)
from dynacloth.sim.scene import CLOTH_NAME

SPEC = SkinSpec()


def make_env(name: str = "SidewaysFold", **kwargs) -> gym.Env:
    return gym.make(f"dynacloth/{name}-v1", **kwargs)


def random_actions(env: gym.Env, count: int, seed: int) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    actions = [rng.uniform(-1, 1, env.action_space.shape) for _ in range(count)]
    for action in actions:
        action[-1] = 1.0  # keep gripping, so the cloth is dragged and deformed
    return actions


def mesh_in_world(env: gym.Env, skin: ClothSkin) -> np.ndarray:
    """The skin's current mesh vertices (2 m m, 3) mapped back to world coordinates."""
    model, data = env.unwrapped.world.model, env.unwrapped.world.data
    start, count = model.mesh_vertadr[skin.mesh_id], model.mesh_vertnum[skin.mesh_id]
    rotation = data.geom_xmat[skin.geom_id].reshape(3, 3)
    return model.mesh_vert[start : start + count] @ rotation.T + data.geom_xpos[skin.geom_id]


def mid_surface_at_nodes(vertices: np.ndarray, n: int) -> np.ndarray:
    """Mid-surface of the shell (front and back averaged) at the node grid points, (n, n, 3)."""
    m = SPEC.samples_per_side(n)
    front, back = vertices[: m * m].reshape(m, m, 3), vertices[m * m :].reshape(m, m, 3)
    step = SPEC.subdivisions
    return (0.5 * (front + back))[::step, ::step]


def test_the_spline_passes_through_the_node_values() -> None:
    values, slopes = spline_matrices(9, 4)
    assert values.shape == slopes.shape == (33, 9)
    np.testing.assert_allclose(values[::4], np.eye(9), atol=1e-12)
    np.testing.assert_allclose(values.sum(axis=1), 1.0, atol=1e-12)  # reproduces constants
    np.testing.assert_allclose(slopes.sum(axis=1), 0.0, atol=1e-12)
    nodes = np.random.default_rng(0).normal(size=(9, 9, 3))
    points, normals = smooth_surface(nodes, values, slopes)
    np.testing.assert_allclose(points[::4, ::4], nodes, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(normals, axis=-1), 1.0, atol=1e-9)


def test_the_shell_is_closed_and_consistently_wound() -> None:
    faces = shell_faces(SPEC.samples_per_side(9))
    edges = (zip(face, np.roll(face, -1), strict=True) for face in faces)
    directed = Counter((int(a), int(b)) for pairs in edges for a, b in pairs)
    assert max(directed.values()) == 1  # no directed edge twice: every face wound the same way
    assert all((b, a) in directed for a, b in directed)  # every edge shared by two faces: no holes


@pytest.mark.parametrize("name", ["SidewaysFold", "PlaceOnTable"])
def test_the_skin_lies_on_the_nodes_of_the_reference_cloth(name: str) -> None:
    env = make_env(name)
    world = env.unwrapped.world
    skin = ClothSkin(world.model, SPEC, CLOTH_NAME)
    n = skin.node_body.shape[0]
    # the flex grid order is the node grid: neighbours in the reference cloth are one spacing apart
    reference = world.model.body_pos[skin.node_body]
    spacing = world.config.cloth.spacing
    np.testing.assert_allclose(np.linalg.norm(np.diff(reference, axis=0), axis=-1), spacing, rtol=1e-6)
    np.testing.assert_allclose(np.linalg.norm(np.diff(reference, axis=1), axis=-1), spacing, rtol=1e-6)
    env.reset(seed=0)
    skin.update(world.model, world.data)
    vertices = mesh_in_world(env, skin)
    np.testing.assert_allclose(mid_surface_at_nodes(vertices, n), world.data.xpos[skin.node_body], atol=1e-5)
    # a flat cloth gives a flat shell of the requested thickness
    _, normals = skin.world_vertices(world.data)
    plane_normal = np.cross(reference[1, 0] - reference[0, 0], reference[0, 1] - reference[0, 0])
    plane_normal /= np.linalg.norm(plane_normal)
    np.testing.assert_allclose(np.abs(normals @ plane_normal), 1.0, atol=1e-4)
    m = SPEC.samples_per_side(n)
    thickness = np.linalg.norm(vertices[: m * m] - vertices[m * m :], axis=-1)
    np.testing.assert_allclose(thickness, 2 * SPEC.half_thickness, atol=1e-5)
    env.close()


def test_the_skin_follows_the_nodes_of_a_deformed_cloth() -> None:
    env = make_env()
    world = env.unwrapped.world
    skin = ClothSkin(world.model, SPEC, CLOTH_NAME)
    env.reset(seed=1)
    start = world.node_positions()
    for action in random_actions(env, 15, seed=1):
        env.step(action)
    assert np.abs(world.node_positions() - start).max() > 0.02  # really deformed
    skin.update(world.model, world.data)
    vertices = mesh_in_world(env, skin)
    nodes = world.data.xpos[skin.node_body]
    np.testing.assert_allclose(mid_surface_at_nodes(vertices, skin.node_body.shape[0]), nodes, atol=1e-5)
    env.close()


def test_the_skin_cannot_collide_and_leaves_the_physics_unchanged() -> None:
    rendered = make_env(render_mode="rgb_array", render_width=160, render_height=120)
    moved = make_env()
    model, index = rendered.unwrapped.world.model, rendered.unwrapped.world.index
    skin = index.skin_geom
    body = model.geom_bodyid[skin]
    assert model.geom_contype[skin] == 0 and model.geom_conaffinity[skin] == 0
    assert model.geom_group[skin] == SKIN_GROUP
    # in its own static, massless body after everything else: no existing id moved
    assert skin == model.ngeom - 1 and body == model.nbody - 1
    assert model.body_parentid[body] == 0 and model.body_jntnum[body] == 0 and model.body_mass[body] == 0
    assert index.node_body.max() < body
    moved.unwrapped.world.model.geom_pos[skin] += 100.0  # far from everything
    rendered.reset(seed=2)
    moved.reset(seed=2)
    for step, action in enumerate(random_actions(rendered, 20, seed=2)):
        rendered.step(action)
        moved.step(action)
        if step % 5 == 0:
            rendered.render()  # re-shapes the skin mesh; must not touch the simulation
    np.testing.assert_array_equal(
        rendered.unwrapped.world.node_positions(), moved.unwrapped.world.node_positions()
    )
    np.testing.assert_array_equal(rendered.unwrapped.world.data.qvel, moved.unwrapped.world.data.qvel)
    rendered.close()
    moved.close()


def test_a_rendered_frame_shows_the_fabric_and_the_red_gripper() -> None:
    env = make_env("DiagonalFold", render_mode="rgb_array", render_width=160, render_height=120)
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (120, 160, 3) and frame.dtype == np.uint8
    red = (frame[..., 0] > 150) & (frame[..., 1] < 80) & (frame[..., 2] < 80)
    blue = (frame[..., 2] > 150) & (frame[..., 0] < 120)
    white = frame.min(axis=-1) > 170  # the gingham's white checks: nothing else in the scene is white
    assert red.sum() > 3 and blue.sum() > 200 and white.sum() > 50
    env.close()
