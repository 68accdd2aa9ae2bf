"""Shared parts of the two folding tasks: a flat cloth on the table and one gripper with a grip action."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dynacloth.envs.base import ClothGoalEnv, EpisodeStart
from dynacloth.sim.render import CameraView
from dynacloth.sim.scene import ClothPose, SceneLayout
from dynacloth.sim.world import Workspace


@dataclass(frozen=True)
class FlatClothTaskConfig:
    """Start distribution shared by the folding tasks."""

    cloth_position_range: float = 0.05
    """The cloth centre is drawn uniformly within +-this of the table centre, in x and y (m)."""
    gripper_height: float = 0.02
    """Initial height of the gripper above the corner it starts at (m)."""
    gripper_position_noise: float = 0.005
    """Uniform noise (m) on the gripper's initial x and y."""
    workspace_height: float = 0.4
    """Highest the gripper may go above the table top (m)."""

    def __post_init__(self) -> None:
        if not 0 <= self.cloth_position_range <= 0.1:
            raise ValueError("cloth_position_range: must be in [0, 0.1] m so the cloth stays on the table")
        if self.gripper_position_noise < 0 or self.gripper_height <= 0 or self.workspace_height <= 0:
            raise ValueError("gripper_height, gripper_position_noise, workspace_height: must be positive")


class FlatClothEnv(ClothGoalEnv):
    """A folding task: one gripper, action (vx, vy, vz, grip); grip > 0 closes, <= 0 opens."""

    camera = CameraView(lookat=(0.0, 0.0, 0.0), distance=0.85, azimuth=65.0, elevation=-45.0)

    def __init__(self, task_config: FlatClothTaskConfig, **kwargs) -> None:
        self.task_config = task_config
        super().__init__(**kwargs)

    def _scene_layout(self) -> SceneLayout:
        return SceneLayout(
            cloth_pose=ClothPose.FLAT,
            cloth_centre=(0.0, 0.0, self.world_config.cloth.node_radius),
            n_grippers=1,
            n_goals=len(self.goal_points_uv),
            workspace_plane=self._workspace_plane(),
        )

    def _workspace_plane(self) -> tuple[str, float] | None:
        return None

    def _grasp_corner(self) -> tuple[float, float]:
        raise NotImplementedError

    def _layer_height(self) -> float:
        """Height of a cloth layer lying on another one."""
        return 2 * self.world_config.cloth.node_radius

    def _episode_start(self, rng: np.random.Generator) -> EpisodeStart:
        cfg = self.task_config
        offset = np.zeros(3)
        offset[:2] = rng.uniform(-cfg.cloth_position_range, cfg.cloth_position_range, size=2)
        corner = self.world.index.node_at(*self._grasp_corner())
        gripper = self.world.model.body_pos[self.world.index.node_body[corner]] + offset
        gripper[:2] += rng.uniform(-cfg.gripper_position_noise, cfg.gripper_position_noise, size=2)
        gripper[2] += cfg.gripper_height
        workspace = self._workspace_box(offset)
        return EpisodeStart(
            cloth_offset=offset,
            gripper_positions=gripper[None, :],
            grip=np.zeros(1, dtype=bool),
            workspace=workspace,
            workspace_marker=self._workspace_marker(offset),
        )

    def _workspace_box(self, cloth_offset: np.ndarray) -> Workspace:
        half = self.world_config.table.half_size
        radius = self.world_config.cloth.node_radius
        return Workspace(
            low=np.array([-half, -half, radius]),
            high=np.array([half, half, self.task_config.workspace_height]),
        )

    def _workspace_marker(self, cloth_offset: np.ndarray) -> np.ndarray | None:
        return None
