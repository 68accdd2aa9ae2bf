"""Diagonal Folding (static): bring one corner of a flat cloth onto the diagonal near the opposite corner.

The gripper starts just above corner A = (u, v) = (0, 0); the goal is a point on the diagonal A -> C at a
random distance in ``goal_distance_from_corner`` from corner C = (1, 1), resting on the cloth. The grasped
corner follows the gripper, so only the gripper's final position matters: the task is static.
T = 200 steps, delta = 0.05 m, no workspace limit beyond the table, action (vx, vy, vz, grip).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from dynacloth.envs.flat_cloth import FlatClothEnv, FlatClothTaskConfig


@dataclass(frozen=True)
class DiagonalFoldConfig(FlatClothTaskConfig):
    """Start and goal distribution of Diagonal Folding."""

    goal_distance_from_corner: tuple[float, float] = field(default=(0.0, 0.06))
    """Range (m) of the goal's distance from the opposite corner, measured along the diagonal."""


class DiagonalFoldEnv(FlatClothEnv):
    horizon = 200
    distance_threshold = 0.05
    goal_points_uv = ((0.0, 0.0),)
    anchor_points_uv = ((1.0, 1.0),)

    def __init__(self, task_config: DiagonalFoldConfig | None = None, **kwargs) -> None:
        super().__init__(task_config or DiagonalFoldConfig(), **kwargs)

    def _grasp_corner(self) -> tuple[float, float]:
        return (0.0, 0.0)

    def _sample_goal(self, rng: np.random.Generator) -> np.ndarray:
        index = self.world.index
        corner_a, corner_c = self.world.node_positions(np.array([index.node_at(0, 0), index.node_at(1, 1)]))
        toward_a = (corner_a - corner_c) / np.linalg.norm(corner_a - corner_c)
        goal = corner_c + toward_a * rng.uniform(*self.task_config.goal_distance_from_corner)
        goal[2] = corner_c[2] + self._layer_height()
        return goal[None, :]
