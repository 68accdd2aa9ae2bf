"""Placing on a table (dynamic): lay a cloth that hangs beside the table onto the table top.

The cloth hangs in a vertical plane parallel to the table's near edge (x = -table half size), its two top
corners (u, v) = (0, 1) and (1, 1) held by two grippers that always move together. Goals are two points on
the table top on a line parallel to the edge; success needs the hanging corners (0, 0) -> goal 0 and
(1, 0) -> goal 1 within delta. The grippers cannot move over the table (x <= the edge), so the only way is
to swing the cloth up and over the edge and let it land. T = 500 steps, delta = 0.10 m, action (vx, vy, vz).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dynacloth.envs.base import ClothGoalEnv, EpisodeStart
from dynacloth.sim.render import CameraView
from dynacloth.sim.scene import ClothPose, SceneLayout
from dynacloth.sim.world import Workspace


@dataclass(frozen=True)
class PlaceOnTableConfig:
    """Start and goal distribution of Placing on a table."""

    hang_gap: float = 0.03
    """Distance of the hanging cloth's plane from the table edge (m)."""
    hang_height: float = 0.1
    """Height of the held top edge above the table top (m)."""
    cloth_position_range: float = 0.05
    """The cloth is shifted uniformly within +-this along the edge (m)."""
    goal_distance_from_edge: tuple[float, float] = (0.15, 0.22)
    """Range (m) of the goals' distance from the table edge, onto the table."""
    goal_shift: float = 0.03
    """Both goals are shifted together along the edge by uniform noise within +-this (m)."""
    workspace_reach: float = 0.4
    """How far from the edge (away from the table), above and below the table top the grippers may go (m)."""

    def __post_init__(self) -> None:
        low, high = self.goal_distance_from_edge
        if not 0 < low <= high:
            raise ValueError("goal_distance_from_edge: must be a range (low, high) with 0 < low <= high")
        for name in ("hang_gap", "hang_height", "workspace_reach"):
            if getattr(self, name) <= 0:
                raise ValueError(f"{name}: must be > 0")
        if self.cloth_position_range < 0 or self.goal_shift < 0:
            raise ValueError("cloth_position_range, goal_shift: must be >= 0")


class PlaceOnTableEnv(ClothGoalEnv):
    horizon = 500
    distance_threshold = 0.10
    goal_points_uv = ((0.0, 0.0), (1.0, 0.0))
    held_corners_uv = ((0.0, 1.0), (1.0, 1.0))
    camera = CameraView(lookat=(-0.15, 0.0, -0.05), distance=1.0, azimuth=20.0, elevation=-30.0)
    grip_action = False
    latest_version = "v1"  # v2 changed only the folding tasks (their anchor points)

    def __init__(self, task_config: PlaceOnTableConfig | None = None, **kwargs) -> None:
        self.task_config = task_config or PlaceOnTableConfig()
        super().__init__(**kwargs)

    def _edge_x(self) -> float:
        return -self.world_config.table.half_size

    def _scene_layout(self) -> SceneLayout:
        cfg, side = self.task_config, self.world_config.cloth.side
        return SceneLayout(
            cloth_pose=ClothPose.HANGING,
            cloth_centre=(self._edge_x() - cfg.hang_gap, 0.0, cfg.hang_height - side / 2),
            n_grippers=2,
            n_goals=2,
            workspace_plane=("x", 0.4),
        )

    def _episode_start(self, rng: np.random.Generator) -> EpisodeStart:
        cfg = self.task_config
        offset = np.array([0.0, rng.uniform(-cfg.cloth_position_range, cfg.cloth_position_range), 0.0])
        index = self.world.index
        held = np.array([index.node_at(u, v) for u, v in self.held_corners_uv])
        grippers = self.world.model.body_pos[index.node_body[held]] + offset
        edge, reach = self._edge_x(), cfg.workspace_reach
        return EpisodeStart(
            cloth_offset=offset,
            gripper_positions=grippers,
            grip=np.ones(2, dtype=bool),
            workspace=Workspace(
                low=np.array([edge - reach, -0.5, -reach]),
                high=np.array([edge, 0.5, reach]),
            ),
            workspace_marker=np.array([edge, 0.0, 0.1]),
        )

    def _sample_goal(self, rng: np.random.Generator) -> np.ndarray:
        cfg = self.task_config
        hanging = self.world.node_positions(self._goal_nodes())
        goal = np.empty((2, 3))
        goal[:, 0] = self._edge_x() + rng.uniform(*cfg.goal_distance_from_edge)
        goal[:, 1] = hanging[:, 1] + rng.uniform(-cfg.goal_shift, cfg.goal_shift)
        goal[:, 2] = self.world_config.cloth.node_radius
        return goal
