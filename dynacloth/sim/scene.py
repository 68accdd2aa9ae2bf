"""Builds the MuJoCo model of a cloth world and the name index used to query it.

The world frame has its origin at the centre of the table top, +z up. Everything the tasks need is
looked up through :class:`SceneIndex` by name (``cloth_<k>`` node bodies, ``gripper_<i>`` mocap bodies,
``goal_<j>`` markers, ``grasp_<i>_<k>`` equalities); no code outside this module uses raw indices into
MuJoCo arrays without going through it.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

import mujoco
import numpy as np

from dynacloth.sim.cloth_skin import SKIN_GROUP, SKIN_NAME, SkinSpec, skin_mesh_xml
from dynacloth.sim.config import WorldConfig

CLOTH_NAME = "cloth"
TABLE_NAME = "table"
WORKSPACE_NAME = "workspace_limit"


class ClothPose(Enum):
    """How the cloth's reference (undeformed) configuration is placed."""

    FLAT = "flat"
    """Lying in a horizontal plane; grid axis u along +x, v along +y."""
    HANGING = "hanging"
    """Hanging in a vertical plane x = const; grid axis u along +y, v along +z (v = 1 is the top edge)."""


@dataclass(frozen=True)
class SceneLayout:
    """What a task puts into the world besides the cloth and the table."""

    cloth_pose: ClothPose = ClothPose.FLAT
    """Orientation of the cloth's reference configuration."""
    cloth_centre: tuple[float, float, float] = (0.0, 0.0, 0.0)
    """Centre of the cloth's reference configuration in world coordinates (m)."""
    n_grippers: int = 1
    """Number of manipulator spheres."""
    n_goals: int = 1
    """Number of green goal markers."""
    workspace_plane: tuple[str, float] | None = None
    """Render a translucent green plane at the workspace limit: ("x" or "y", size in m); None for none."""


@dataclass(frozen=True)
class SceneIndex:
    """Ids of the named things in a compiled model."""

    node_body: np.ndarray
    """Body id of each cloth node, shape (N,)."""
    node_qpos: np.ndarray
    """qpos address of each node's 3 slide joints (x, y, z), shape (N,)."""
    node_dof: np.ndarray
    """qvel address of each node's 3 slide joints, shape (N,)."""
    node_uv: np.ndarray
    """Each node's coordinates in the cloth grid, as fractions of the side in [0, 1], shape (N, 2)."""
    gripper_mocap: np.ndarray
    """mocap id of each gripper, shape (n_grippers,)."""
    goal_mocap: np.ndarray
    """mocap id of each goal marker, shape (n_goals,)."""
    workspace_mocap: int | None
    """mocap id of the workspace plane marker, if any."""
    grasp_eq: np.ndarray
    """Equality id attaching gripper i to node k, shape (n_grippers, N)."""
    flex_id: int
    """Id of the cloth flex."""
    skin_geom: int
    """Geom id of the cloth's visual-only skin (last geom; never collides, see dynacloth.sim.cloth_skin)."""

    def node_at(self, u: float, v: float) -> int:
        """Index of the node nearest the grid point (u, v), both fractions of the side in [0, 1]."""
        return int(np.argmin(np.sum((self.node_uv - np.array([u, v])) ** 2, axis=1)))


def _cloth_euler(pose: ClothPose) -> str:
    # flexcomp grids lie in the local x-y plane; rotating -90 degrees about y stands the grid up in the
    # world y-z plane (node grid coordinates are recovered geometrically in _index, so the sign is free).
    return "0 0 0" if pose is ClothPose.FLAT else "0 -90 0"


def _world_xml(config: WorldConfig, layout: SceneLayout) -> str:
    cloth, table, gripper, physics = config.cloth, config.table, config.gripper, config.physics
    n = cloth.nodes_per_side
    sp = cloth.spacing
    cx, cy, cz = layout.cloth_centre
    selfcollide = "auto" if cloth.self_collision else "none"
    skin = SkinSpec()
    # MuJoCo's default solimp is (0.9, 0.95, 0.001); only dmax is exposed, dmin follows it down by 0.05.
    edge_solimp = f"{max(round(cloth.edge_impedance - 0.05, 9), 0.0001)} {cloth.edge_impedance} 0.001"
    bending = (
        f'<elasticity young="{cloth.bending_young}" poisson="{cloth.poisson}" '
        f'thickness="{cloth.bending_thickness}" elastic2d="bend" damping="{cloth.damping}"/>'
        if cloth.bending_young > 0
        else ""
    )
    grippers = "\n".join(
        f"""<body name="gripper_{i}" mocap="true" pos="0 0 0.2">
              <geom type="sphere" size="{gripper.radius}" contype="0" conaffinity="0" rgba="0.9 0.1 0.1 1"/>
              <site name="gripper_{i}" size="0.001"/>
            </body>"""
        for i in range(layout.n_grippers)
    )
    goals = "\n".join(
        f"""<body name="goal_{j}" mocap="true" pos="0 0 -1">
              <geom type="sphere" size="0.01" contype="0" conaffinity="0" rgba="0.1 0.8 0.1 0.9"/>
            </body>"""
        for j in range(layout.n_goals)
    )
    workspace = ""
    if layout.workspace_plane is not None:
        axis, size = layout.workspace_plane
        half = (f"0.0005 {size / 2} {size / 2}", f"{size / 2} 0.0005 {size / 2}")[axis == "y"]
        workspace = f"""<body name="{WORKSPACE_NAME}" mocap="true" pos="0 0 0">
              <geom type="box" size="{half}" contype="0" conaffinity="0" rgba="0.1 0.8 0.1 0.12"/>
            </body>"""
    return f"""
<mujoco model="dynacloth">
  <option timestep="{physics.timestep}" integrator="discrete" solver="CG" cone="elliptic"
          iterations="{physics.solver_iterations}" tolerance="{physics.solver_tolerance}"
          gravity="0 0 {-physics.gravity}"/>
  <visual>
    <global offwidth="640" offheight="480"/>
    <quality shadowsize="2048"/>
  </visual>
  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.35 0.35 0.38" rgb2="0.3 0.3 0.33"
             width="256" height="256"/>
    <material name="floor" texture="grid" texrepeat="8 8"/>
    <material name="wood" rgba="0.55 0.4 0.28 1"/>
    <texture name="{SKIN_NAME}" type="2d" builtin="flat" rgb1="0.25 0.45 0.85"
             width="{skin.texture_size}" height="{skin.texture_size}"/>
    <material name="{SKIN_NAME}" texture="{SKIN_NAME}" specular="0.05" shininess="0.05" reflectance="0"/>
    {skin_mesh_xml(skin, n, sp)}
  </asset>
  <worldbody>
    <light pos="0 -0.5 2.0" dir="0 0.25 -1" diffuse="0.8 0.8 0.8"/>
    <geom name="floor" type="plane" size="3 3 0.1" pos="0 0 {-table.height}" material="floor"/>
    <geom name="{TABLE_NAME}" type="box" size="{table.half_size} {table.half_size} {table.thickness / 2}"
          pos="0 0 {-table.thickness / 2}" material="wood" friction="{table.friction} 0.005 0.0001"/>
    {grippers}
    {goals}
    {workspace}
    <flexcomp name="{CLOTH_NAME}" type="grid" dim="2" count="{n} {n} 1" spacing="{sp} {sp} {sp}"
              radius="{cloth.node_radius}" mass="{cloth.mass}" pos="{cx} {cy} {cz}"
              euler="{_cloth_euler(layout.cloth_pose)}" rgba="0.25 0.45 0.85 1">
      <edge equality="true" solref="{cloth.edge_timeconst} 1" solimp="{edge_solimp}"/>
      {bending}
      <contact selfcollide="{selfcollide}" condim="3" friction="{cloth.friction} 0.005 0.0001"/>
    </flexcomp>
    <body name="{SKIN_NAME}">
      <geom name="{SKIN_NAME}" type="mesh" mesh="{SKIN_NAME}" material="{SKIN_NAME}" group="{SKIN_GROUP}"
            contype="0" conaffinity="0" mass="0" pos="{cx} {cy} {cz}"
            euler="{_cloth_euler(layout.cloth_pose)}"/>
    </body>
  </worldbody>
</mujoco>"""


def build_scene(config: WorldConfig, layout: SceneLayout) -> tuple[mujoco.MjModel, SceneIndex]:
    """Compile the world and index its named parts."""
    spec = mujoco.MjSpec.from_string(_world_xml(config, layout))
    n_nodes = config.cloth.node_count
    grasp_solref = [config.gripper.grasp_timeconst, 1.0]
    for k in range(n_nodes):
        spec.body(f"{CLOTH_NAME}_{k}").add_site(name=f"node_{k}", size=[0.001, 0, 0])
    for i in range(layout.n_grippers):
        for k in range(n_nodes):
            # Site-to-site connects hold the two sites together wherever they are when switched on,
            # unlike body connects, whose second anchor is frozen at the reference configuration.
            spec.add_equality(
                name=f"grasp_{i}_{k}",
                type=mujoco.mjtEq.mjEQ_CONNECT,
                objtype=mujoco.mjtObj.mjOBJ_SITE,
                name1=f"gripper_{i}",
                name2=f"node_{k}",
                active=False,
                solref=grasp_solref,
            )
    model = spec.compile()
    index = _index(model, config, layout)
    model.opt.viscosity = _air_viscosity(model, index, config)
    return model, index


def _air_viscosity(model: mujoco.MjModel, index: SceneIndex, config: WorldConfig) -> float:
    """The fluid viscosity that damps every cloth node by ``air_damping`` (1/s).

    MuJoCo's inertia-based fluid model drags a body by 3 pi mu d v, d the mean side of the body's
    equivalent inertia box (flex nodes may not carry joint damping). Only cloth nodes move under physics,
    so the medium acts on nothing else.
    """
    if config.cloth.air_damping == 0:
        return 0.0
    body = index.node_body[0]
    mass, inertia = model.body_mass[body], model.body_inertia[body]
    box = np.sqrt(np.maximum(6.0 * (inertia.sum() - 2.0 * inertia) / mass, 0.0))
    return float(config.cloth.air_damping * mass / (3.0 * np.pi * box.mean()))


def _index(model: mujoco.MjModel, config: WorldConfig, layout: SceneLayout) -> SceneIndex:
    n_nodes = config.cloth.node_count
    node_body = np.array([model.body(f"{CLOTH_NAME}_{k}").id for k in range(n_nodes)])
    first_joint = model.body_jntadr[node_body]
    ref = model.body_pos[node_body]
    centre = np.array(layout.cloth_centre)
    half = config.cloth.side / 2
    if layout.cloth_pose is ClothPose.FLAT:
        uv = (ref[:, :2] - centre[:2] + half) / config.cloth.side
    else:
        uv = (ref[:, 1:] - centre[1:] + half) / config.cloth.side
    if not np.allclose(uv.clip(0, 1), uv, atol=1e-6):
        raise RuntimeError("cloth nodes are not where the scene layout placed them")
    mocap = model.body_mocapid
    workspace_mocap = None
    if layout.workspace_plane is not None:
        workspace_mocap = int(mocap[model.body(WORKSPACE_NAME).id])
    return SceneIndex(
        node_body=node_body,
        node_qpos=model.jnt_qposadr[first_joint],
        node_dof=model.jnt_dofadr[first_joint],
        node_uv=uv.clip(0, 1),
        gripper_mocap=np.array([mocap[model.body(f"gripper_{i}").id] for i in range(layout.n_grippers)]),
        goal_mocap=np.array([mocap[model.body(f"goal_{j}").id] for j in range(layout.n_goals)]),
        workspace_mocap=workspace_mocap,
        grasp_eq=np.array(
            [[model.equality(f"grasp_{i}_{k}").id for k in range(n_nodes)] for i in range(layout.n_grippers)]
        ),
        flex_id=mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_FLEX, CLOTH_NAME),
        skin_geom=model.geom(SKIN_NAME).id,
    )
