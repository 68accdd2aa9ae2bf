"""Our cloth against PyBullet's soft-body cloth (DEDO's engine), side by side on one CPU core.

The same scene in both: the v1 cloth's geometry (0.3 m square, 9 x 9 nodes, 13.5 g, 4 mm collision
margin, friction 1, self-collision on) dropped 10 cm onto a 0.6 m table, then one corner held and
swung: up at 0.8 m/s for 0.5 s, then sideways at 1 m/s for 0.5 s. Both step at 2 ms (our v1 timestep;
10 substeps a control step). The materials are not the same: ours is near-inextensible edge constraints
with plate bending, PyBullet's is a mass-spring model (the stiffnesses below are DEDO-like choices), so
the figure compares cost per simulated second, not accuracy (PyBullet's stiffness is at its stable
limit for a 2 ms step: twice it blew the cloth up). Printed per engine: wall time per simulated
second, the cloth centre's height after the drop, the largest edge stretch during the swing; then the
ratio. The corner is held kinematically in both (our mocap grasp; a PyBullet anchor to a moved body).

    pip install pybullet   # optional, only this benchmark needs it
    python benchmarks/peer_speed.py [--repeats 3]
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from dataclasses import dataclass

import numpy as np

from dynacloth.sim.scene import ClothPose, SceneLayout
from dynacloth.sim.versions import physics_preset
from dynacloth.sim.world import ClothWorld, Workspace

TIMESTEP = 0.002
DROP_S, LIFT_S, SWING_S = 0.5, 0.5, 0.5
LIFT_SPEED, SWING_SPEED = 0.8, 1.0
DROP_HEIGHT = 0.1


@dataclass(frozen=True)
class Figures:
    wall_per_sim_second: float
    landed_centre_height: float
    max_stretch: float


def gripper_velocity(t: float) -> np.ndarray:
    """The held corner's velocity (m/s) at time t after the drop."""
    if t < LIFT_S:
        return np.array([0.0, 0.0, LIFT_SPEED])
    if t < LIFT_S + SWING_S:
        return np.array([0.0, SWING_SPEED, 0.0])
    return np.zeros(3)


def run_ours() -> Figures:
    config = physics_preset("v1")
    assert config.physics.timestep == TIMESTEP
    cloth = config.cloth
    layout = SceneLayout(ClothPose.FLAT, (0.0, 0.0, cloth.node_radius), n_grippers=1, n_goals=0)
    world = ClothWorld(config, layout)
    corner = world.index.node_at(0, 0)
    start_corner = world.model.body_pos[world.index.node_body[corner]]
    workspace = Workspace(low=np.array([-1.0, -1.0, -1.0]), high=np.array([1.0, 1.0, 1.0]))
    world.reset(np.array([0.0, 0.0, DROP_HEIGHT]), (start_corner + [0, 0, DROP_HEIGHT + 0.02])[None], None)
    control_dt = config.physics.control_dt
    start = time.perf_counter()
    for _ in range(round(DROP_S / control_dt)):
        world.step(np.zeros((1, 3)), workspace)
    landed = float(world.node_positions()[:, 2].mean())
    world.data.mocap_pos[world.index.gripper_mocap[0]] = world.node_positions(np.array([corner]))[0]
    world.set_grip(np.array([True]))
    stretch = 0.0
    for step in range(round((LIFT_S + SWING_S) / control_dt)):
        world.step(gripper_velocity(step * control_dt)[None], workspace)
        stretch = max(stretch, float(world.edge_strain().max()))
    wall = time.perf_counter() - start
    return Figures(wall / (DROP_S + LIFT_S + SWING_S), landed, stretch)


def _grid_obj(path: str, n: int, spacing: float) -> None:
    with open(path, "w") as handle:
        for j in range(n):
            for i in range(n):
                handle.write(
                    f"v {i * spacing - (n - 1) * spacing / 2} {j * spacing - (n - 1) * spacing / 2} 0\n"
                )
        for j in range(n - 1):
            for i in range(n - 1):
                a, b, c, d = j * n + i + 1, j * n + i + 2, (j + 1) * n + i + 1, (j + 1) * n + i + 2
                handle.write(f"f {a} {b} {d}\nf {a} {d} {c}\n")


def run_pybullet(stiffness: float = 100.0) -> Figures:
    import pybullet as p

    cloth = physics_preset("v1").cloth
    client = p.connect(p.DIRECT)
    try:
        p.resetSimulation(p.RESET_USE_DEFORMABLE_WORLD, physicsClientId=client)
        p.setGravity(0, 0, -9.81, physicsClientId=client)
        p.setTimeStep(TIMESTEP, physicsClientId=client)
        table = p.createCollisionShape(p.GEOM_BOX, halfExtents=[0.3, 0.3, 0.02], physicsClientId=client)
        p.createMultiBody(0, table, basePosition=[0, 0, -0.02], physicsClientId=client)
        with tempfile.TemporaryDirectory() as folder:
            mesh = os.path.join(folder, "cloth.obj")
            _grid_obj(mesh, cloth.nodes_per_side, cloth.spacing)
            body = p.loadSoftBody(
                mesh,
                basePosition=[0, 0, cloth.node_radius + DROP_HEIGHT],
                mass=cloth.mass,
                useMassSpring=1,
                useBendingSprings=1,
                springElasticStiffness=stiffness,
                springDampingStiffness=0.1,
                springBendingStiffness=0.05,
                useSelfCollision=int(cloth.self_collision),
                collisionMargin=cloth.node_radius,
                frictionCoeff=cloth.friction,
                useFaceContact=1,
                physicsClientId=client,
            )

        def nodes() -> np.ndarray:
            return np.asarray(
                p.getMeshData(body, -1, flags=p.MESH_DATA_SIMULATION_MESH, physicsClientId=client)[1]
            )

        rest = nodes()
        edges = _mesh_edges(rest, cloth.spacing)
        rest_length = np.linalg.norm(rest[edges[:, 0]] - rest[edges[:, 1]], axis=1)
        corner = int(np.argmin(np.sum((rest[:, :2] - rest[:, :2].min(axis=0)) ** 2, axis=1)))
        start = time.perf_counter()
        for _ in range(round(DROP_S / TIMESTEP)):
            p.stepSimulation(physicsClientId=client)
        landed_nodes = nodes()
        landed = float(landed_nodes[:, 2].mean())
        holder = p.createMultiBody(0, -1, basePosition=landed_nodes[corner].tolist(), physicsClientId=client)
        p.createSoftBodyAnchor(body, corner, holder, -1, physicsClientId=client)
        position = landed_nodes[corner].copy()
        stretch = 0.0
        for step in range(round((LIFT_S + SWING_S) / TIMESTEP)):
            position = position + gripper_velocity(step * TIMESTEP) * TIMESTEP
            p.resetBasePositionAndOrientation(holder, position.tolist(), [0, 0, 0, 1], physicsClientId=client)
            p.stepSimulation(physicsClientId=client)
            if step % 10 == 9:  # once a control step, as ours
                now = nodes()
                length = np.linalg.norm(now[edges[:, 0]] - now[edges[:, 1]], axis=1)
                stretch = max(stretch, float((length / rest_length - 1.0).max()))
        wall = time.perf_counter() - start
        return Figures(wall / (DROP_S + LIFT_S + SWING_S), landed, stretch)
    finally:
        p.disconnect(client)


def _mesh_edges(positions: np.ndarray, spacing: float) -> np.ndarray:
    """Pairs of nodes one grid spacing apart (the cloth's structural edges)."""
    distance = np.linalg.norm(positions[:, None] - positions[None], axis=-1)
    first, second = np.nonzero(np.isclose(distance, spacing, rtol=1e-3))
    keep = first < second
    return np.stack([first[keep], second[keep]], axis=1)


def main(argv: list[str] | None = None) -> dict[str, Figures]:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--repeats", type=int, default=3, help="runs per engine; the fastest is kept")
    parser.add_argument(
        "--pybullet-stiffness",
        type=float,
        default=100.0,
        help="PyBullet's springElasticStiffness (at a 2 ms step, 200 and more blew the cloth up)",
    )
    args = parser.parse_args(argv)
    engines = {
        "dynacloth (MuJoCo)": run_ours,
        "PyBullet soft body": lambda: run_pybullet(args.pybullet_stiffness),
    }
    best: dict[str, Figures] = {}
    for _ in range(args.repeats):  # interleaved, so machine noise hits both alike
        for name, run in engines.items():
            figures = run()
            if name not in best or figures.wall_per_sim_second < best[name].wall_per_sim_second:
                best[name] = figures
    simulated = DROP_S + LIFT_S + SWING_S
    print(
        f"drop {DROP_S} s, lift {LIFT_S} s, swing {SWING_S} s ({simulated} s simulated), "
        f"timestep {TIMESTEP} s"
    )
    print(f"{'engine':<22} {'wall s / sim s':>15} {'landed centre':>14} {'max stretch':>12}")
    for name, figures in best.items():
        diverged = "  (diverged)" if not figures.max_stretch < 1.0 else ""
        print(
            f"{name:<22} {figures.wall_per_sim_second:>15.3f} {100 * figures.landed_centre_height:>11.2f} cm"
            f" {100 * figures.max_stretch:>10.1f} %{diverged}"
        )
    ours, theirs = best["dynacloth (MuJoCo)"], best["PyBullet soft body"]
    print(f"PyBullet / dynacloth wall time: {theirs.wall_per_sim_second / ours.wall_per_sim_second:.2f}x")
    return best


if __name__ == "__main__":
    main()
