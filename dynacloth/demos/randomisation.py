"""Table 1's randomisation of a scripted motion: its speed profile, its path, or both.

Every mode keeps the motion's waypoints (where each segment starts and ends, hence the motion's start
and end points) and changes only how the gripper travels between them:

- ``speed``: every moving segment's speed is multiplied by its own factor drawn from
  ``speed_range``. A MoveTo cruises at ``factor * speed``; a Glide takes ``steps / factor`` steps; a
  Sweep's velocity is scaled and its step count divided by the factor (rounded, then the velocity
  corrected so that the distance is unchanged). Holds keep their length; a final StayAt is left as it
  is. Speeds are capped at the gripper's ``max_speed``.
- ``trajectory``: every MoveTo and Glide passes through a detour waypoint, the midpoint of its start and
  end moved by a uniform random offset of up to ``detour`` metres per axis (never below the lower end);
  every Sweep bends sideways, perpendicular to its direction, by up to ``detour`` metres at its middle
  and comes back by its end.
- ``speed+trajectory``: both, with independent draws.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from dynacloth.demos.motions import Glide, Hold, MoveTo, ScriptedMotion, Segment, StayAt, Sweep

MODES: tuple[str, ...] = ("none", "speed", "trajectory", "speed+trajectory")
CONTROL_DT = 0.02
"""Seconds per control step, used only to turn a sweep's sideways bend (m) into a velocity."""


@dataclass(frozen=True)
class MotionRandomisation:
    """How strongly each mode perturbs a motion."""

    mode: str = "none"
    """One of ``none``, ``speed``, ``trajectory``, ``speed+trajectory``."""
    speed_range: tuple[float, float] = (0.5, 1.5)
    """Per-segment speed factors are drawn uniformly from this range."""
    detour: float = 0.04
    """Largest offset of a detour waypoint per axis, and largest sideways bend of a sweep (m)."""

    def __post_init__(self) -> None:
        if self.mode not in MODES:
            raise ValueError(f"mode: must be one of {list(MODES)}, got {self.mode!r}")
        low, high = self.speed_range
        if not 0.0 < low <= high:
            raise ValueError(f"speed_range: must be 0 < low <= high, got {self.speed_range}")
        if not self.detour >= 0.0:
            raise ValueError(f"detour: must be >= 0 m, got {self.detour}")

    @property
    def speed(self) -> bool:
        return "speed" in self.mode

    @property
    def trajectory(self) -> bool:
        return "trajectory" in self.mode


def randomise(
    motion: ScriptedMotion,
    randomisation: MotionRandomisation,
    rng: np.random.Generator,
    max_speed: float = 2.0,
) -> ScriptedMotion:
    """A copy of ``motion`` perturbed as ``randomisation`` says; ``none`` returns an unchanged copy.

    The same generator state gives the same perturbation.
    """
    segments = [_perturb(segment, randomisation, rng, max_speed) for segment in motion.segments]
    return ScriptedMotion(segments, max_steps_per_move=motion.max_steps_per_move)


def _perturb(
    segment: Segment, randomisation: MotionRandomisation, rng: np.random.Generator, max_speed: float
) -> Segment:
    if isinstance(segment, Hold | StayAt):
        return segment
    factor = rng.uniform(*randomisation.speed_range) if randomisation.speed else 1.0
    offset = rng.uniform(-randomisation.detour, randomisation.detour, size=3)
    if isinstance(segment, Glide):
        # Faster is fewer steps over the same line; a speed beyond the gripper's is clipped by the
        # action space, and the tracking feedback catches up.
        changes = {"steps": max(1, round(segment.steps / factor))}
        if randomisation.trajectory:
            changes["via_offset"] = tuple(float(x) for x in offset)
        return dataclasses.replace(segment, **changes)
    if isinstance(segment, MoveTo):
        changes: dict = {"speed": min(segment.speed * factor, max_speed)}
        if randomisation.trajectory:
            changes["via_offset"] = tuple(float(x) for x in offset)
        return dataclasses.replace(segment, **changes)
    return _perturb_sweep(segment, randomisation, factor, offset, max_speed)


def _perturb_sweep(
    sweep: Sweep, randomisation: MotionRandomisation, factor: float, offset: np.ndarray, max_speed: float
) -> Sweep:
    velocity = np.asarray(sweep.velocity, dtype=float)
    peak = float(np.max(np.abs(velocity)))
    if peak > 0.0:
        factor = min(factor, max_speed / peak)
    expected = sweep.expected_steps or sweep.steps
    new_expected = max(1, round(expected / factor))
    # The step count is an integer: correct the velocity so that expected * velocity is unchanged.
    velocity = velocity * expected / new_expected
    new_steps = sweep.steps if sweep.until is not None else new_expected
    wobble = np.zeros(3)
    if randomisation.trajectory and new_expected >= 2 and peak > 0.0:
        direction = velocity / np.linalg.norm(velocity)
        sideways = offset - np.dot(offset, direction) * direction
        # Displacement after the first half: wobble * half * dt = the sideways bend.
        wobble = sideways / ((new_expected // 2) * CONTROL_DT)
        room = max_speed - np.abs(velocity)
        wobble = np.clip(wobble, -room, room)
    return dataclasses.replace(
        sweep,
        velocity=tuple(float(x) for x in velocity),
        steps=new_steps,
        expected_steps=new_expected if sweep.until is not None else None,
        wobble=tuple(float(x) for x in wobble),
    )
