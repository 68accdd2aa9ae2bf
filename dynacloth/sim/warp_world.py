"""N cloth worlds stepped together by MuJoCo Warp, on a GPU or on Warp's CPU device.

The batched counterpart of :class:`~dynacloth.sim.world.ClothWorld`: the same compiled MuJoCo model, the
same velocity-driven gripper spheres (the command integrated on every substep, clipped to each world's
workspace box, with the same first-order response), the same binary point grasp and the same divergence
checks, applied to every world at once. State lives on the device; the accessors return torch views or
tensors on it. MuJoCo Warp computes in float32 where MuJoCo computes in float64.

Worlds are put into a start state by copying it from a CPU :class:`ClothWorld` that was reset there
(:meth:`load_states`), so start states are exactly the CPU backend's; the CPU cost of a reset stays.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import mujoco
import mujoco_warp as mjw
import numpy as np
import torch
import warp as wp

from dynacloth.sim.config import WorldConfig
from dynacloth.sim.scene import SceneIndex
from dynacloth.sim.world import NO_NODE, ClothWorld, Workspace


@dataclass(frozen=True)
class WarpCapacity:
    """Per-world buffer sizes of MuJoCo Warp (it allocates them once, up front)."""

    contacts: int = 1200
    """Contacts one world may hold (the CPU backend's cloth folded on itself has about 300)."""
    constraints: int = 4000
    """Constraint rows one world may hold: edges, grasps, and three rows per contact."""

    def __post_init__(self) -> None:
        if self.contacts < 1 or self.constraints < 1:
            raise ValueError(f"WarpCapacity: contacts and constraints must be >= 1, got {self}")


@dataclass(frozen=True)
class WorldStart:
    """The state of a CPU world just reset, to be loaded into one Warp world."""

    qpos: np.ndarray
    qvel: np.ndarray
    mocap_pos: np.ndarray
    eq_active: np.ndarray
    xpos: np.ndarray
    flexedge_length: np.ndarray
    grasped: np.ndarray
    workspace: Workspace

    @classmethod
    def of(cls, world: ClothWorld, workspace: Workspace) -> WorldStart:
        data = world.data
        return cls(
            qpos=data.qpos.copy(),
            qvel=data.qvel.copy(),
            mocap_pos=data.mocap_pos.copy(),
            eq_active=data.eq_active.astype(bool),
            xpos=data.xpos.copy(),
            flexedge_length=data.flexedge_length.copy(),
            grasped=world.grasped_nodes,
            workspace=workspace,
        )


@wp.kernel
def _move_grippers(
    command: wp.array2d(dtype=wp.vec3),
    low: wp.array(dtype=wp.vec3),
    high: wp.array(dtype=wp.vec3),
    gripper_mocap: wp.array(dtype=int),
    ideal: int,
    blend: float,
    dt: float,
    mocap_pos: wp.array2d(dtype=wp.vec3),
    substep_velocity: wp.array2d(dtype=wp.vec3),
):
    # One thread per (world, gripper): the same substep update as ClothWorld.step.
    world, gripper = wp.tid()
    mocap = gripper_mocap[gripper]
    before = mocap_pos[world, mocap]
    moved = command[world, gripper]
    if ideal == 0:
        previous = substep_velocity[world, gripper]
        moved = previous + blend * (moved - previous)
    target = before + moved * dt
    lo = low[world]
    hi = high[world]
    clipped = wp.vec3(
        wp.clamp(target[0], lo[0], hi[0]),
        wp.clamp(target[1], lo[1], hi[1]),
        wp.clamp(target[2], lo[2], hi[2]),
    )
    mocap_pos[world, mocap] = clipped
    substep_velocity[world, gripper] = (clipped - before) / dt


class WarpClothWorlds:
    """``n_worlds`` copies of one cloth world on ``device`` ("cuda", "cuda:1" or "cpu")."""

    def __init__(
        self,
        model: mujoco.MjModel,
        index: SceneIndex,
        config: WorldConfig,
        n_grippers: int,
        n_worlds: int,
        device: str = "cuda",
        capacity: WarpCapacity | None = None,
    ) -> None:
        if n_worlds < 1:
            raise ValueError(f"n_worlds: must be >= 1, got {n_worlds}")
        if config.randomisation.enabled:
            raise NotImplementedError(
                "the warp backend does not randomise physics per world yet; use the cpu backend"
            )
        capacity = capacity or WarpCapacity()
        self.config = config
        self.index = index
        self.n_worlds = n_worlds
        self.n_grippers = n_grippers
        self.device = wp.get_device(device)
        with wp.ScopedDevice(self.device):
            self.model = mjw.put_model(model)
            # Overflows are reported per world through data.overflow (see unstable()), not printed.
            self.model.opt.warn_overflow = 0
            self.data = mjw.put_data(
                model,
                mujoco.MjData(model),
                nworld=n_worlds,
                nconmax=capacity.contacts,
                njmax=capacity.constraints,
            )
            self._command = wp.zeros((n_worlds, n_grippers), dtype=wp.vec3)
            self._substep_velocity = wp.zeros((n_worlds, n_grippers), dtype=wp.vec3)
            self._low = wp.zeros(n_worlds, dtype=wp.vec3)
            self._high = wp.zeros(n_worlds, dtype=wp.vec3)
            self._gripper_mocap = wp.array(index.gripper_mocap.astype(np.int32), dtype=int)
        self._graph: wp.Graph | None = None
        self._use_graph = self.device.is_cuda
        # On a GPU, Warp launches go on torch's current stream, so that the torch operations on the
        # shared arrays (grasps, resets, observations) and the physics are ordered without syncs.
        self._stream = None
        if self.device.is_cuda:
            self._stream = wp.stream_from_torch(torch.cuda.current_stream(torch.device(str(self.device))))
        tensor = self._tensor
        self.qpos, self.qvel = tensor(self.data.qpos), tensor(self.data.qvel)
        self.xpos, self.mocap_pos = tensor(self.data.xpos), tensor(self.data.mocap_pos)
        self.eq_active = tensor(self.data.eq_active)
        self.flexedge_length = tensor(self.data.flexedge_length)
        dev = self.qpos.device
        self._node_body = torch.as_tensor(index.node_body, device=dev)
        self._node_dof = torch.as_tensor(index.node_dof[:, None] + np.arange(3), device=dev)
        self._gripper_mocap_t = torch.as_tensor(index.gripper_mocap, device=dev)
        self._grasp_eq = torch.as_tensor(index.grasp_eq, device=dev)
        start, count = model.flex_edgeadr[index.flex_id], model.flex_edgenum[index.flex_id]
        self._edges = slice(int(start), int(start + count))
        self._edge_length0 = torch.as_tensor(model.flexedge_length0[self._edges], device=dev)
        self.grasped = torch.full((n_worlds, n_grippers), NO_NODE, dtype=torch.long, device=dev)
        self._gripper_velocity = torch.zeros((n_worlds, n_grippers, 3), dtype=torch.float64, device=dev)

    def _tensor(self, array: wp.array) -> torch.Tensor:
        return wp.to_torch(array)

    # ----------------------------------------------------------------- state
    def load_states(self, worlds: np.ndarray, starts: list[WorldStart]) -> None:
        """Put world ``worlds[k]`` into ``starts[k]``: positions, velocities, mocap bodies (grippers and
        markers), active grasps, the workspace box, and the kinematics the CPU world computed at its
        reset (so the first step's grasp and the divergence checks see that cloth). Other worlds go on."""
        if len(worlds) == 0:
            return
        rows = torch.as_tensor(np.asarray(worlds), device=self.qpos.device)

        def load(target: torch.Tensor, values: list[np.ndarray]) -> None:
            target[rows] = torch.as_tensor(np.stack(values), device=target.device).to(target.dtype)

        load(self.qpos, [s.qpos for s in starts])
        load(self.qvel, [s.qvel for s in starts])
        load(self.mocap_pos, [s.mocap_pos for s in starts])
        load(self.eq_active, [s.eq_active for s in starts])
        load(self.xpos, [s.xpos for s in starts])
        load(self.flexedge_length, [s.flexedge_length for s in starts])
        load(self.grasped, [s.grasped for s in starts])
        load(self._tensor(self._low), [s.workspace.low for s in starts])
        load(self._tensor(self._high), [s.workspace.high for s in starts])
        for name in ("qacc_warmstart", "qacc", "time"):
            self._tensor(getattr(self.data, name))[rows] = 0
        self._gripper_velocity[rows] = 0.0
        self._tensor(self._substep_velocity)[rows] = 0.0

    def node_positions(self, nodes: np.ndarray | None = None) -> torch.Tensor:
        """(n_worlds, nodes, 3) float64 positions, as ClothWorld.node_positions."""
        bodies = self._node_body if nodes is None else self._node_body[torch.as_tensor(nodes)]
        return self.xpos[:, bodies].double()

    def node_velocities(self, nodes: np.ndarray | None = None) -> torch.Tensor:
        dofs = self._node_dof if nodes is None else self._node_dof[torch.as_tensor(nodes)]
        return self.qvel[:, dofs].double()

    def gripper_positions(self) -> torch.Tensor:
        return self.mocap_pos[:, self._gripper_mocap_t].double()

    def gripper_velocities(self) -> torch.Tensor:
        return self._gripper_velocity.clone()

    # ----------------------------------------------------------------- control
    def set_grip(self, grip: torch.Tensor, worlds: torch.Tensor | None = None) -> None:
        """Close (True) or open each gripper of each world, shape (n_worlds, n_grippers), as
        ClothWorld.set_grip: closing attaches the nearest node within reach. ``worlds`` (bool, n_worlds)
        restricts the change to some worlds."""
        grip = grip.to(torch.bool)
        if worlds is not None:
            grip = torch.where(worlds[:, None], grip, self.grasped != NO_NODE)
        nodes = self.node_positions()
        grippers = self.gripper_positions()
        distance = torch.linalg.vector_norm(nodes[:, None, :, :] - grippers[:, :, None, :], dim=-1)
        nearest_distance, nearest = distance.min(dim=-1)
        held = self.grasped != NO_NODE
        attach = grip & ~held & (nearest_distance <= self.config.gripper.grasp_radius)
        release = ~grip & held
        world_ids, gripper_ids = torch.nonzero(release, as_tuple=True)
        self.eq_active[world_ids, self._grasp_eq[gripper_ids, self.grasped[world_ids, gripper_ids]]] = False
        self.grasped[release] = NO_NODE
        world_ids, gripper_ids = torch.nonzero(attach, as_tuple=True)
        self.eq_active[world_ids, self._grasp_eq[gripper_ids, nearest[world_ids, gripper_ids]]] = True
        self.grasped[attach] = nearest[attach]

    def step(self, velocity: torch.Tensor) -> None:
        """Advance every world one control step with its grippers moving at ``velocity`` (n_worlds,
        n_grippers, 3) m/s, clipped to each world's workspace box."""
        start = self.gripper_positions()
        self._tensor(self._command).copy_(velocity.to(torch.float32))
        if self._use_graph and self._graph is None:
            try:
                with wp.ScopedCapture(device=self.device, stream=self._stream) as capture:
                    self._substeps()
                self._graph = capture.graph
            except Exception as error:  # noqa: BLE001 - stepping without a graph is slower, not wrong
                warnings.warn(f"CUDA graph capture failed ({error}); stepping without a graph", stacklevel=2)
                self._use_graph = False
        if self._graph is not None:
            wp.capture_launch(self._graph, stream=self._stream)
        else:
            self._substeps()
        self._gripper_velocity = (self.gripper_positions() - start) / self.config.physics.control_dt

    def _substeps(self) -> None:
        physics = self.config.physics
        response_time = self.config.gripper.response_time
        blend = 1.0 if response_time == 0 else -math.expm1(-physics.timestep / response_time)
        with wp.ScopedDevice(self.device), wp.ScopedStream(self._stream, sync_enter=False):
            for _ in range(physics.substeps):
                wp.launch(
                    _move_grippers,
                    dim=(self.n_worlds, self.n_grippers),
                    inputs=[
                        self._command,
                        self._low,
                        self._high,
                        self._gripper_mocap,
                        int(response_time == 0),
                        blend,
                        physics.timestep,
                    ],
                    outputs=[self.data.mocap_pos, self._substep_velocity],
                )
                mjw.step(self.model, self.data)

    # ----------------------------------------------------------------- faults
    def edge_strain(self) -> torch.Tensor:
        """(n_worlds, edges) relative stretch of every cloth mesh edge."""
        return self.flexedge_length[:, self._edges].double() / self._edge_length0 - 1.0

    def unstable(self) -> tuple[torch.Tensor, list[str | None]]:
        """Which worlds the last step made divergent (bool, n_worlds), and why (None where fine), by
        ClothWorld's checks; a world whose contacts or constraints overflowed WarpCapacity is one too."""
        physics = self.config.physics
        finite = torch.isfinite(self.qpos).all(dim=1) & torch.isfinite(self.qvel).all(dim=1)
        speed = torch.linalg.vector_norm(self.node_velocities(), dim=-1).amax(dim=1)
        strain = self.edge_strain().amax(dim=1)
        overflow_bits = int(
            mjw.OverflowType.NEFC | mjw.OverflowType.NARROWPHASE | mjw.OverflowType.BROADPHASE
        )
        overflow = (self._tensor(self.data.overflow) & overflow_bits) != 0
        bad = ~finite | (speed > physics.max_node_speed) | (strain > physics.max_edge_strain) | overflow
        reasons: list[str | None] = [None] * self.n_worlds
        for world in torch.nonzero(bad).flatten().tolist():
            if not finite[world]:
                reasons[world] = "non-finite state"
            elif overflow[world]:
                reasons[world] = "contact or constraint buffers overflowed; raise WarpCapacity"
            elif speed[world] > physics.max_node_speed:
                reasons[world] = f"node speed {speed[world]:.1f} m/s exceeds {physics.max_node_speed} m/s"
            else:
                reasons[world] = f"edge stretched by {100 * strain[world]:.0f} %"
        if bool(overflow.any()):
            self._tensor(self.data.overflow)[overflow] = 0
        return bad, reasons
