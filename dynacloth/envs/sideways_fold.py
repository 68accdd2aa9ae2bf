"""Sideways Folding (dynamic): fold the near half of a flat cloth onto its far half.

The gripper starts just above corner (u, v) = (0, 0) of the near half (v < 0.5). Goals lie near the far
corners (0, 1) and (1, 1); success needs both near corners (0, 0) -> goal 0 and (1, 0) -> goal 1 within
delta. The gripper is confined to the near half (y <= the fold line v = 0.5): it cannot carry a corner
across, so it must swing the cloth and release it to fling the near half over.
T = 300 steps, delta = 0.05 m, action (vx, vy, vz, grip).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dynacloth.envs.flat_cloth import FlatClothEnv, FlatClothTaskConfig
from dynacloth.sim.world import Workspace


@dataclass(frozen=True)
class SidewaysFoldConfig(FlatClothTaskConfig):
    """Start and goal distribution of Sideways Folding."""

    goal_noise: float = 0.02
    """Each goal is its far corner's rest position plus uniform noise of +-this in x and y (m)."""
    fold_line_margin: float = 0.0
    """The gripper must stay this far on the near side of the fold line (m)."""


class SidewaysFoldEnv(FlatClothEnv):
    horizon = 300
    distance_threshold = 0.05
    goal_points_uv = ((0.0, 0.0), (1.0, 0.0))
    far_corners_uv = ((0.0, 1.0), (1.0, 1.0))

    def __init__(self, task_config: SidewaysFoldConfig | None = None, **kwargs) -> None:
        super().__init__(task_config or SidewaysFoldConfig(), **kwargs)

    def _grasp_corner(self) -> tuple[float, float]:
        return (0.0, 0.0)

    def _workspace_plane(self) -> tuple[str, float] | None:
        return ("y", 0.5)

    def _fold_line_y(self, cloth_offset: np.ndarray) -> float:
        return float(cloth_offset[1]) - self.task_config.fold_line_margin

    def _workspace_box(self, cloth_offset: np.ndarray) -> Workspace:
        box = super()._workspace_box(cloth_offset)
        high = box.high.copy()
        high[1] = self._fold_line_y(cloth_offset)
        return Workspace(low=box.low, high=high)

    def _workspace_marker(self, cloth_offset: np.ndarray) -> np.ndarray | None:
        return np.array([0.0, self._fold_line_y(cloth_offset), 0.25])

    def _sample_goal(self, rng: np.random.Generator) -> np.ndarray:
        index = self.world.index
        far = self.world.node_positions(np.array([index.node_at(u, v) for u, v in self.far_corners_uv]))
        noise = self.task_config.goal_noise
        far[:, :2] += rng.uniform(-noise, noise, size=(len(far), 2))
        far[:, 2] += self._layer_height()
        return far
