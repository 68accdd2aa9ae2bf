"""The frozen physics of each environment version.

A version's preset never changes once released: ``dynacloth/<Task>-v0`` is built from ``physics_preset
("v0")`` forever, so the figures measured on it stay reproducible. The dataclass defaults of
:class:`~dynacloth.sim.config.WorldConfig` are the latest version's preset (a test checks it).
"""

from __future__ import annotations

import dataclasses

from dynacloth.sim.config import (
    ClothConfig,
    DomainRandomisation,
    GripperConfig,
    PhysicsConfig,
    TableConfig,
    WorldConfig,
)

VERSIONS: tuple[str, ...] = ("v0", "v1", "v2")
"""Every environment version, oldest first."""
LATEST_VERSION = VERSIONS[-1]

_PRESETS: dict[str, WorldConfig] = {
    # The first release: a heavy (1.1 kg/m^2), limp cloth whose edges stretch 30-50 % in a swing.
    "v0": WorldConfig(
        cloth=ClothConfig(
            side=0.3,
            nodes_per_side=9,
            mass=0.1,
            node_radius=0.004,
            edge_timeconst=0.01,
            edge_impedance=0.95,
            bending_young=2e4,
            bending_thickness=1e-3,
            poisson=0.2,
            damping=1e-4,
            friction=1.0,
            air_damping=0.0,
            self_collision=True,
        ),
        table=TableConfig(half_size=0.3, thickness=0.04, height=0.6, friction=1.0),
        gripper=GripperConfig(radius=0.012, max_speed=2.0, grasp_radius=0.03, grasp_timeconst=0.008),
        physics=PhysicsConfig(
            timestep=0.004,
            substeps=5,
            solver_iterations=50,
            solver_tolerance=1e-8,
            gravity=9.81,
            max_node_speed=20.0,
            max_edge_strain=4.0,
        ),
    ),
    # The cotton-napkin cloth of the README's "The cloth world": 13.5 g (0.15 kg/m^2), 2 ms steps, air drag.
    "v1": WorldConfig(
        cloth=ClothConfig(
            side=0.3,
            nodes_per_side=9,
            mass=0.0135,
            node_radius=0.004,
            edge_timeconst=0.004,
            edge_impedance=0.995,
            bending_young=3e5,
            bending_thickness=1e-3,
            poisson=0.2,
            damping=1e-4,
            friction=1.0,
            air_damping=2.0,
            self_collision=True,
        ),
        table=TableConfig(half_size=0.3, thickness=0.04, height=0.6, friction=1.0),
        gripper=GripperConfig(
            radius=0.012, max_speed=2.0, grasp_radius=0.03, grasp_timeconst=0.008, response_time=0.0
        ),
        physics=PhysicsConfig(
            timestep=0.002,
            substeps=10,
            solver_iterations=100,
            solver_tolerance=1e-6,
            gravity=9.81,
            max_node_speed=20.0,
            max_edge_strain=1.0,
        ),
        randomisation=DomainRandomisation(),
    ),
    # v1's physics; what v2 changes is the folding tasks' success (see ``goal_includes_anchors``).
    "v2": WorldConfig(),
}

_ANCHORED_GOALS_SINCE = "v2"


def goal_includes_anchors(version: str) -> bool:
    """Whether a folding task's desired goal also holds its anchor points' start positions (from v2 on).

    Before v2, success only checked the moved corners, and a policy could reach their goals by sliding
    the whole cloth across the table instead of folding it. From v2 the points a fold leaves in place must
    also end within the goal threshold of where they started (a reading of the paper's "both pairs of
    adjacent vertices" of Sideways Folding; corner C of Diagonal Folding). Tasks without anchor points are
    unchanged."""
    physics_preset(version)  # refuses an unknown version
    return VERSIONS.index(version) >= VERSIONS.index(_ANCHORED_GOALS_SINCE)


def physics_preset(version: str) -> WorldConfig:
    """The world configuration environment version ``version`` (e.g. ``"v1"``) is built with."""
    if version not in _PRESETS:
        raise ValueError(f"version: unknown environment version {version!r}; known: {', '.join(VERSIONS)}")
    return _PRESETS[version]


def world_config_from_spec(spec: str) -> tuple[str, WorldConfig]:
    """(version, world config) of ``v1`` or ``v1:gripper.response_time=0.05,cloth.mass=0.02``: a version's
    preset with some fields changed, for benchmarks and searches over candidate physics."""
    version, _, changes = spec.partition(":")
    config = physics_preset(version)
    for change in filter(None, changes.split(",")):
        path, sep, value = change.partition("=")
        section_name, _, field_name = path.strip().partition(".")
        section = getattr(config, section_name, None)
        if not sep or not dataclasses.is_dataclass(section) or not hasattr(section, field_name):
            raise ValueError(f"world spec {spec!r}: {change!r} is not section.field=value of a WorldConfig")
        current = getattr(section, field_name)
        if isinstance(current, bool):
            parsed: object = value.strip().lower() in ("1", "true")
        else:
            parsed = type(current)(value)
        config = dataclasses.replace(
            config, **{section_name: dataclasses.replace(section, **{field_name: parsed})}
        )
    return version, config
