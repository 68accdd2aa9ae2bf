"""One simulated cloth world: velocity-driven gripper spheres, a binary point grasp, stability checks.

The world knows nothing of tasks: it is told where to put the cloth and grippers, how fast to move the
grippers, whether they grip, and which box they must stay in.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from dynacloth.sim.config import WorldConfig
from dynacloth.sim.randomisation import PhysicsRandomiser
from dynacloth.sim.scene import SceneLayout, build_scene

NO_NODE = -1


@dataclass(frozen=True)
class Workspace:
    """Axis-aligned box that gripper centres are clipped to (world coordinates, m)."""

    low: np.ndarray
    high: np.ndarray

    def clip(self, points: np.ndarray) -> np.ndarray:
        return np.clip(points, self.low, self.high)

    def contains(self, points: np.ndarray, tol: float = 1e-9) -> bool:
        return bool(np.all(points >= self.low - tol) and np.all(points <= self.high + tol))


class ClothWorld:
    """A MuJoCo cloth world with ``layout.n_grippers`` mocap spheres that can each hold one node."""

    def __init__(self, config: WorldConfig, layout: SceneLayout) -> None:
        self.config = config
        self.layout = layout
        self.model, self.index = build_scene(config, layout)
        self.data = mujoco.MjData(self.model)
        self._randomiser = PhysicsRandomiser(self.model, self.index, config)
        self._gripper_velocity = np.zeros((layout.n_grippers, 3))
        self._substep_velocity = np.zeros((layout.n_grippers, 3))
        """Each gripper's velocity over the last physics substep: the state of its lagged response."""
        self._grasped = np.full(layout.n_grippers, NO_NODE)
        self._unstable_reason: str | None = None

    # ----------------------------------------------------------------- state
    def reset(
        self,
        cloth_offset: np.ndarray,
        gripper_positions: np.ndarray,
        rng: np.random.Generator,
    ) -> None:
        """Put the undeformed cloth at its reference pose shifted by ``cloth_offset``, at rest."""
        self._randomiser.apply(rng)
        mujoco.mj_resetData(self.model, self.data)
        offset = np.asarray(cloth_offset, dtype=float)
        for axis in range(3):
            self.data.qpos[self.index.node_qpos + axis] = offset[axis]
        self.data.mocap_pos[self.index.gripper_mocap] = gripper_positions
        self.data.eq_active[self.index.grasp_eq.ravel()] = 0
        self._grasped[:] = NO_NODE
        self._gripper_velocity[:] = 0.0
        self._substep_velocity[:] = 0.0
        self._unstable_reason = None
        mujoco.mj_forward(self.model, self.data)

    def node_positions(self, nodes: np.ndarray | None = None) -> np.ndarray:
        bodies = self.index.node_body if nodes is None else self.index.node_body[nodes]
        return self.data.xpos[bodies].copy()

    def node_velocities(self, nodes: np.ndarray | None = None) -> np.ndarray:
        dofs = self.index.node_dof if nodes is None else self.index.node_dof[nodes]
        return self.data.qvel[dofs[:, None] + np.arange(3)].copy()

    def gripper_positions(self) -> np.ndarray:
        return self.data.mocap_pos[self.index.gripper_mocap].copy()

    def gripper_velocities(self) -> np.ndarray:
        """Velocity each gripper actually moved at during the last control step (after clipping)."""
        return self._gripper_velocity.copy()

    @property
    def grasped_nodes(self) -> np.ndarray:
        """Node held by each gripper, or ``NO_NODE``."""
        return self._grasped.copy()

    def set_goal_markers(self, positions: np.ndarray) -> None:
        self.data.mocap_pos[self.index.goal_mocap] = positions

    def set_workspace_marker(self, position: np.ndarray) -> None:
        if self.index.workspace_mocap is not None:
            self.data.mocap_pos[self.index.workspace_mocap] = position

    def forward(self) -> None:
        """Recompute derived quantities (body positions for rendering) after moving markers by hand."""
        mujoco.mj_forward(self.model, self.data)

    # ----------------------------------------------------------------- control
    def set_grip(self, grip: np.ndarray) -> None:
        """Close (True) or open (False) each gripper. Closing attaches the nearest node within reach."""
        positions = self.gripper_positions()
        nodes = self.node_positions()
        for i, close in enumerate(np.asarray(grip, dtype=bool)):
            if close and self._grasped[i] == NO_NODE:
                distance = np.linalg.norm(nodes - positions[i], axis=1)
                nearest = int(np.argmin(distance))
                if distance[nearest] <= self.config.gripper.grasp_radius:
                    self._attach(i, nearest)
            elif not close and self._grasped[i] != NO_NODE:
                self.data.eq_active[self.index.grasp_eq[i, self._grasped[i]]] = 0
                self._grasped[i] = NO_NODE

    def _attach(self, gripper: int, node: int) -> None:
        self.data.eq_active[self.index.grasp_eq[gripper, node]] = 1
        self._grasped[gripper] = node

    def step(self, velocity: np.ndarray, workspace: Workspace) -> None:
        """Advance one control step with each gripper moving at ``velocity`` (m/s), clipped to ``workspace``.

        The target velocity is integrated on every physics substep, so the grasp constraint sees a smooth
        path; a gripper that reaches the workspace boundary stops there. With a gripper response_time,
        the velocity moves towards the command on every substep by the exact first-order blend, from
        the velocity the gripper actually had (so a gripper stopped by the boundary starts again at rest).
        """
        physics = self.config.physics
        start = self.gripper_positions()
        mocap = self.index.gripper_mocap
        response_time = self.config.gripper.response_time
        blend = 1.0 if response_time == 0 else -math.expm1(-physics.timestep / response_time)
        for _ in range(physics.substeps):
            before = self.data.mocap_pos[mocap].copy()
            if response_time == 0:  # the ideal gripper, bit for bit as released
                moved = velocity
            else:
                moved = self._substep_velocity + blend * (velocity - self._substep_velocity)
            self.data.mocap_pos[mocap] = workspace.clip(before + moved * physics.timestep)
            self._substep_velocity = (self.data.mocap_pos[mocap] - before) / physics.timestep
            mujoco.mj_step(self.model, self.data)
        self._gripper_velocity = (self.gripper_positions() - start) / physics.control_dt
        self._unstable_reason = self._check_stability()

    # ----------------------------------------------------------------- faults
    @property
    def unstable_reason(self) -> str | None:
        """Why the last step was judged divergent, or None if it was fine."""
        return self._unstable_reason

    def _check_stability(self) -> str | None:
        physics = self.config.physics
        data = self.data
        if data.warning[mujoco.mjtWarning.mjWARN_BADQACC].number > 0:
            return "MuJoCo reported a bad acceleration and reset the state"
        if not (np.all(np.isfinite(data.qpos)) and np.all(np.isfinite(data.qvel))):
            return "non-finite state"
        speed = np.linalg.norm(self.node_velocities(), axis=1).max()
        if speed > physics.max_node_speed:
            return f"node speed {speed:.1f} m/s exceeds {physics.max_node_speed} m/s"
        strain = self.edge_strain().max()
        if strain > physics.max_edge_strain:
            return f"edge stretched by {100 * strain:.0f} %"
        return None

    def edge_strain(self) -> np.ndarray:
        """Relative stretch of every cloth mesh edge (0 at rest length)."""
        flex = self.index.flex_id
        start, count = self.model.flex_edgeadr[flex], self.model.flex_edgenum[flex]
        edges = slice(start, start + count)
        return self.data.flexedge_length[edges] / self.model.flexedge_length0[edges] - 1.0
