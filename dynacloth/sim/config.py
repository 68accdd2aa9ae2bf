"""Typed configuration of the cloth world: every physical parameter lives here.

Units are SI (metres, kilograms, seconds). Defaults were chosen on MuJoCo 4.0.x so that a 0.3 m cloth of
9 x 9 nodes folds like cloth (bending stiffness, near-inextensible edges) and stays stable at a 20 ms
control step; see the README's "Physics defaults" section for the measurements behind them.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field


def _require(condition: bool, owner: str, name: str, message: str) -> None:
    if not condition:
        raise ValueError(f"{owner}.{name}: {message}")


def _require_positive(obj: object, *names: str) -> None:
    owner = type(obj).__name__
    for name in names:
        value = getattr(obj, name)
        _require(
            isinstance(value, (int, float)) and math.isfinite(value) and value > 0,
            owner,
            name,
            f"must be a finite number > 0, got {value!r}",
        )


@dataclass(frozen=True)
class ClothConfig:
    """The square cloth: a triangle mesh of nodes with uniform mass (MuJoCo flexcomp grid)."""

    side: float = 0.3
    """Side length of the square cloth (m)."""
    nodes_per_side: int = 9
    """Mesh resolution: the cloth has nodes_per_side**2 nodes."""
    mass: float = 0.0135
    """Total mass (kg), spread uniformly over the nodes: 150 g/m^2 on the 0.3 m square, a cotton napkin."""
    node_radius: float = 0.004
    """Collision radius of the nodes and thickness of the cloth surface (m)."""
    edge_timeconst: float = 0.004
    """Time constant of the soft edge-length constraints (s); smaller is less stretchy; at least two
    physics timesteps (MuJoCo stiffens nothing beyond that)."""
    edge_impedance: float = 0.995
    """Impedance of the edge-length constraints (MuJoCo solimp dmax, in (0, 1)); a steady load stretches
    an edge in proportion to (1 - impedance) * edge_timeconst**2, so values near 1 are stiffer."""
    bending_young: float = 3e5
    """Young's modulus of the bending model (Pa). With the thickness and Poisson ratio it sets the plate
    bending rigidity E t^3 / (12 (1 - nu^2)): 2.6e-5 N m at the defaults, a cotton napkin's."""
    bending_thickness: float = 1e-3
    """Shell thickness used by the bending model (m)."""
    poisson: float = 0.2
    """Poisson ratio of the bending model."""
    damping: float = 1e-4
    """Damping of the flex elasticity (s)."""
    friction: float = 1.0
    """Sliding friction coefficient of the cloth nodes."""
    air_damping: float = 2.0
    """Air drag as linear damping of every node's velocity (1/s): each node feels -air_damping * m * v.
    A 150 g/m^2 cloth falling flat meets about 7/s at its terminal speed, edge-on far less."""
    self_collision: bool = True
    """Collide the cloth with itself (a fold lies on top of the cloth instead of passing through)."""

    def __post_init__(self) -> None:
        _require_positive(self, "side", "mass", "node_radius", "edge_timeconst", "bending_thickness")
        _require_positive(self, "friction")
        _require(
            isinstance(self.nodes_per_side, int) and self.nodes_per_side >= 3,
            "ClothConfig",
            "nodes_per_side",
            f"must be an int >= 3, got {self.nodes_per_side!r}",
        )
        _require(self.bending_young >= 0, "ClothConfig", "bending_young", "must be >= 0")
        _require(self.damping >= 0, "ClothConfig", "damping", "must be >= 0")
        _require(self.air_damping >= 0, "ClothConfig", "air_damping", "must be >= 0")
        _require(0 < self.edge_impedance < 1, "ClothConfig", "edge_impedance", "must be in (0, 1)")
        _require(0 <= self.poisson < 0.5, "ClothConfig", "poisson", "must be in [0, 0.5)")
        _require(
            self.side / (self.nodes_per_side - 1) > 2 * self.node_radius,
            "ClothConfig",
            "node_radius",
            "must be smaller than half the node spacing",
        )

    @property
    def spacing(self) -> float:
        """Distance between neighbouring nodes (m)."""
        return self.side / (self.nodes_per_side - 1)

    @property
    def node_count(self) -> int:
        return self.nodes_per_side**2


@dataclass(frozen=True)
class TableConfig:
    """A rigid box table; the world's origin is at the centre of its top surface."""

    half_size: float = 0.3
    """Half the side of the square table top (m)."""
    thickness: float = 0.04
    """Table top thickness (m)."""
    height: float = 0.6
    """Height of the table top above the floor (m); must exceed the cloth side for hanging tasks."""
    friction: float = 1.0
    """Sliding friction coefficient of the table."""

    def __post_init__(self) -> None:
        _require_positive(self, "half_size", "thickness", "height", "friction")


@dataclass(frozen=True)
class GripperConfig:
    """A rigid sphere driven by target velocities, with a binary point grasp (a 'fake grasp')."""

    radius: float = 0.012
    """Radius of the rendered sphere (m); it does not collide with anything."""
    max_speed: float = 2.0
    """Speed (m/s) that an action component of +-1 commands along each axis; a swing needs 1-2 m/s."""
    grasp_radius: float = 0.03
    """A grip attaches the nearest cloth node only if it is this close to the sphere centre (m)."""
    grasp_timeconst: float = 0.008
    """Time constant of the soft grasp constraint (s); must be >= 2 physics timesteps."""
    response_time: float = 0.0
    """Time constant (s) of the gripper's first-order response to a velocity command, as an arm's
    velocity loop has; 0 (every released version so far): it moves at the commanded velocity at once."""

    def __post_init__(self) -> None:
        _require_positive(self, "radius", "max_speed", "grasp_radius", "grasp_timeconst")
        _require(
            isinstance(self.response_time, (int, float))
            and math.isfinite(self.response_time)
            and self.response_time >= 0,
            "GripperConfig",
            "response_time",
            f"must be a finite number >= 0 (s), got {self.response_time!r}",
        )


@dataclass(frozen=True)
class PhysicsConfig:
    """Time stepping and solver settings."""

    timestep: float = 0.002
    """Physics timestep (s)."""
    substeps: int = 10
    """Physics steps per control step; control period = timestep * substeps."""
    solver_iterations: int = 100
    """Maximum iterations of MuJoCo's CG constraint solver per physics step (the solver is two thirds of
    a step). With the stiff v1 edges, a cap of 30 let a hard swing of the hanging cloth blow up (edges
    stretched 8x for a step); 100 is rarely reached, as the tolerance stops the solver first."""
    solver_tolerance: float = 1e-6
    """The CG solver stops early once its relative improvement falls below this (MuJoCo's default is
    1e-8; at the 2 ms timestep 1e-6 keeps the stretch figures and saves a fifth of a step)."""
    gravity: float = 9.81
    """Gravitational acceleration (m/s^2), pointing down -z."""
    max_node_speed: float = 20.0
    """A node faster than this (m/s) marks the simulation as unstable."""
    max_edge_strain: float = 1.0
    """A mesh edge stretched beyond (1 + this) times its rest length marks the simulation as unstable.

    Edge constraints are soft. At the v1 defaults the demonstrators' swings stretch edges by a few per
    cent and a hard random swing by about 30 %; v0's softer edges stretch 30-50 % in its swings and up to
    ~150 % under bang-bang random actions, so v0 keeps 4.0."""

    def __post_init__(self) -> None:
        _require_positive(self, "timestep", "max_node_speed", "max_edge_strain", "solver_tolerance")
        _require(
            isinstance(self.substeps, int) and self.substeps >= 1,
            "PhysicsConfig",
            "substeps",
            f"must be an int >= 1, got {self.substeps!r}",
        )
        _require(
            isinstance(self.solver_iterations, int) and self.solver_iterations >= 1,
            "PhysicsConfig",
            "solver_iterations",
            f"must be an int >= 1, got {self.solver_iterations!r}",
        )
        _require(self.gravity >= 0, "PhysicsConfig", "gravity", "must be >= 0")

    @property
    def control_dt(self) -> float:
        """Duration of one control step (s)."""
        return self.timestep * self.substeps


@dataclass(frozen=True)
class DomainRandomisation:
    """Per-episode multiplicative ranges (low, high) applied to the nominal physics; (1, 1) is off."""

    mass_scale: tuple[float, float] = (1.0, 1.0)
    """Scale of the cloth mass."""
    friction_scale: tuple[float, float] = (1.0, 1.0)
    """Scale of the cloth and table friction."""
    damping_scale: tuple[float, float] = (1.0, 1.0)
    """Scale of the cloth node damping (added to the flex elasticity damping)."""
    bending_scale: tuple[float, float] = (1.0, 1.0)
    """Scale of the bending stiffness."""

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            low, high = getattr(self, f.name)
            _require(
                0 < low <= high and math.isfinite(high),
                "DomainRandomisation",
                f.name,
                f"must be a range (low, high) with 0 < low <= high, got {(low, high)!r}",
            )

    @property
    def enabled(self) -> bool:
        return any(getattr(self, f.name) != (1.0, 1.0) for f in dataclasses.fields(self))


@dataclass(frozen=True)
class WorldConfig:
    """Everything physical about one cloth world."""

    cloth: ClothConfig = field(default_factory=ClothConfig)
    """The cloth."""
    table: TableConfig = field(default_factory=TableConfig)
    """The table."""
    gripper: GripperConfig = field(default_factory=GripperConfig)
    """The manipulator sphere(s)."""
    physics: PhysicsConfig = field(default_factory=PhysicsConfig)
    """Stepping and solver."""
    randomisation: DomainRandomisation = field(default_factory=DomainRandomisation)
    """Optional per-episode domain randomisation (off by default)."""

    def replace(self, **sections: object) -> WorldConfig:
        """A copy with whole sections replaced, e.g. ``cfg.replace(cloth=ClothConfig(mass=0.2))``."""
        return dataclasses.replace(self, **sections)
