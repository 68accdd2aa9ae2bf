"""Which cloth nodes an agent observes, and the layout of the flat observation vector."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dynacloth.sim.scene import SceneIndex

CORNERS = ((0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0))
EDGE_MIDPOINTS = ((0.5, 0.0), (1.0, 0.5), (0.5, 1.0), (0.0, 0.5))
EDGE_THIRDS = (
    (1 / 3, 0.0),
    (2 / 3, 0.0),
    (1.0, 1 / 3),
    (1.0, 2 / 3),
    (2 / 3, 1.0),
    (1 / 3, 1.0),
    (0.0, 2 / 3),
    (0.0, 1 / 3),
)

OBSERVED_POINT_SETS: dict[int, tuple[tuple[float, float], ...]] = {
    4: CORNERS,
    8: CORNERS + EDGE_MIDPOINTS,
    12: CORNERS + EDGE_THIRDS,
}
"""Grid coordinates (u, v) of the observed points, as fractions of the cloth side.

The paper's three observation spaces: the 4 corners; corners and the 4 edge midpoints; corners and 8 edge
points at the thirds. On a grid whose resolution does not hit a point exactly, the nearest node is used.
"""


def observed_nodes(index: SceneIndex, observed_points: int) -> np.ndarray:
    """Node indices observed for an ``observed_points`` setting (4, 8 or 12)."""
    if observed_points not in OBSERVED_POINT_SETS:
        raise ValueError(
            f"observed_points: must be one of {sorted(OBSERVED_POINT_SETS)}, got {observed_points!r}"
        )
    nodes = np.array([index.node_at(u, v) for u, v in OBSERVED_POINT_SETS[observed_points]])
    if len(set(nodes.tolist())) != len(nodes):
        raise ValueError(
            f"observed_points: the cloth mesh is too coarse for {observed_points} distinct points"
        )
    return nodes


@dataclass(frozen=True)
class ObservationLayout:
    """Slices of the flat ``observation`` vector, in order."""

    n_points: int
    n_grippers: int

    @property
    def fields(self) -> dict[str, slice]:
        k, m = self.n_points, self.n_grippers
        sizes = {
            "node_positions": 3 * k,
            "node_velocities": 3 * k,
            "gripper_positions": 3 * m,
            "gripper_velocities": 3 * m,
            "grasp_state": m,
        }
        out, start = {}, 0
        for name, size in sizes.items():
            out[name] = slice(start, start + size)
            start += size
        return out

    @property
    def size(self) -> int:
        return 6 * self.n_points + 7 * self.n_grippers
