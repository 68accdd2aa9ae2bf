"""Per-episode domain randomisation of the cloth's physical parameters (off by default)."""

from __future__ import annotations

import mujoco
import numpy as np

from dynacloth.sim.config import WorldConfig
from dynacloth.sim.scene import TABLE_NAME, SceneIndex


class PhysicsRandomiser:
    """Rescales model parameters around their nominal values at each reset.

    Invariant: nominal values are captured once, at construction, so repeated resets never compound.
    """

    def __init__(self, model: mujoco.MjModel, index: SceneIndex, config: WorldConfig) -> None:
        self._model = model
        self._ranges = config.randomisation
        self._flex = index.flex_id
        self._node_body = index.node_body
        self._table_geom = model.geom(TABLE_NAME).id
        self._nominal_mass = model.body_mass[index.node_body].copy()
        self._nominal_flex_friction = model.flex_friction[self._flex].copy()
        self._nominal_table_friction = model.geom_friction[self._table_geom].copy()
        self._nominal_damping = model.flex_damping[self._flex].copy()
        self._nominal_bending = model.flex_bending.copy()

    def apply(self, rng: np.random.Generator) -> None:
        """Draw new scales (no draw at all when randomisation is off, so seeding stays unchanged)."""
        if not self._ranges.enabled:
            return
        r = self._ranges
        mass, friction, damping, bending = (
            rng.uniform(*r.mass_scale),
            rng.uniform(*r.friction_scale),
            rng.uniform(*r.damping_scale),
            rng.uniform(*r.bending_scale),
        )
        m = self._model
        m.body_mass[self._node_body] = self._nominal_mass * mass
        m.flex_friction[self._flex] = self._nominal_flex_friction * friction
        m.geom_friction[self._table_geom] = self._nominal_table_friction * friction
        m.flex_damping[self._flex] = self._nominal_damping * damping
        m.flex_bending[:] = self._nominal_bending * bending
        # Masses enter the inertia constants the solver caches; recompute them.
        mujoco.mj_setConst(m, mujoco.MjData(m))
