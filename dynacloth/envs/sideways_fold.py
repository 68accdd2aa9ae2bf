"""Sideways Folding (dynamic): fold the near half of a flat cloth onto its far half.

Corners are named by grid coordinates (u, v): u along +x, v along +y; the fold line is v = 0.5. The
gripper starts just above near corner (0, 0). Goals lie near the far corners (0, 1) and (1, 1); success
needs both near corners, (0, 0) -> goal 0 and (1, 0) -> goal 1, within delta.

Workspace (``SidewaysFoldConfig.workspace``):
- ``half-cloth`` (default, the paper's): the gripper may cross the fold line but cannot enter the half of
  the cloth at u > 0.5 (x <= centre line - margin). It can carry its own corner onto goal 0, but corner
  (1, 0) is out of reach: a slow carry drags it across the table and leaves it short; only a swing that
  flings the near half over through the fabric brings it to goal 1.
- ``fold-line``: the gripper cannot cross the fold line at all, so both corners must be flung over. On
  v0's cloth no open-loop swing we searched reaches both goals reliably (see the README).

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
    workspace: str = "half-cloth"
    """``half-cloth``: the gripper may cross the fold line but cannot reach the half of the cloth beyond
    x = centre - ``half_cloth_margin`` (the paper's restriction: the far-side corner must be swung over
    through the fabric); ``fold-line``: the gripper cannot cross the fold line at all."""
    half_cloth_margin: float = 0.0
    """For ``half-cloth``: how far short of the cloth's centre line x = centre the gripper must stay (m)."""

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.workspace not in ("half-cloth", "fold-line"):
            raise ValueError(f"workspace: must be 'half-cloth' or 'fold-line', got {self.workspace!r}")


class SidewaysFoldEnv(FlatClothEnv):
    horizon = 300
    distance_threshold = 0.05
    goal_points_uv = ((0.0, 0.0), (1.0, 0.0))
    far_corners_uv = ((0.0, 1.0), (1.0, 1.0))
    anchor_points_uv = far_corners_uv

    def __init__(self, task_config: SidewaysFoldConfig | None = None, **kwargs) -> None:
        super().__init__(task_config or SidewaysFoldConfig(), **kwargs)

    def _grasp_corner(self) -> tuple[float, float]:
        return (0.0, 0.0)

    def _workspace_plane(self) -> tuple[str, float] | None:
        return ("y", 0.5) if self.task_config.workspace == "fold-line" else ("x", 0.5)

    def _limit(self, cloth_offset: np.ndarray) -> tuple[int, float]:
        """Axis and coordinate of the workspace's upper limit."""
        if self.task_config.workspace == "fold-line":
            return 1, float(cloth_offset[1])
        return 0, float(cloth_offset[0]) - self.task_config.half_cloth_margin

    def _workspace_box(self, cloth_offset: np.ndarray) -> Workspace:
        box = super()._workspace_box(cloth_offset)
        axis, limit = self._limit(cloth_offset)
        high = box.high.copy()
        high[axis] = limit
        return Workspace(low=box.low, high=high)

    def _workspace_marker(self, cloth_offset: np.ndarray) -> np.ndarray | None:
        axis, limit = self._limit(cloth_offset)
        marker = np.array([0.0, 0.0, 0.25])
        marker[axis] = limit
        return marker

    def _sample_goal(self, rng: np.random.Generator) -> np.ndarray:
        index = self.world.index
        far = self.world.node_positions(np.array([index.node_at(u, v) for u, v in self.far_corners_uv]))
        noise = self.task_config.goal_noise
        far[:, :2] += rng.uniform(-noise, noise, size=(len(far), 2))
        far[:, 2] += self._layer_height()
        return far
