"""Open-loop reference motions for the three tasks, written as short scripts of gripper segments.

A motion reads the cloth's start state once (through the environment's named accessors) and then drives
the gripper through the public action interface only, exactly as an agent would. These are the
hand-written swings and slow pick-and-place motions that show which tasks are dynamic; the scripted,
noisy demonstrators build on the same segments.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from functools import partial

import numpy as np

from dynacloth.envs.base import ClothGoalEnv

Point = Callable[[ClothGoalEnv], np.ndarray]


@dataclass(frozen=True)
class MoveTo:
    """Move the (first) gripper to a point, then continue with the next segment.

    Proportional control per axis: velocity = clip(gain * (target - position), -speed, speed) in m/s, so
    the gripper cruises at ``speed`` and slows down over the last ``speed / gain`` metres.
    """

    target: Point
    speed: float
    grip: bool
    tolerance: float = 0.005
    gain: float = 30.0
    live: bool = False
    """Re-evaluate the target on every step (e.g. a node's current position) instead of once at reset."""
    via_offset: tuple[float, float, float] | None = None
    """A detour: first pass through the midpoint between where the segment starts and its target, moved
    by this offset (never lower than the lower of the two ends), then go on to the target."""


@dataclass(frozen=True)
class Sweep:
    """Move at a constant velocity (m/s) for ``steps`` control steps (the workspace may stop it earlier).

    With ``until``, the sweep also ends as soon as ``until(env, gripper_position)`` is true.
    """

    velocity: tuple[float, float, float]
    steps: int
    grip: bool
    until: Callable[[ClothGoalEnv, np.ndarray], bool] | None = None
    expected_steps: int | None = None
    """How long the sweep usually lasts when ``until`` ends it (default: ``steps``)."""
    wobble: tuple[float, float, float] = (0.0, 0.0, 0.0)
    """Velocity added during the first half of the expected steps and subtracted during the second: the
    path bends sideways and comes back, so a sweep of the expected length ends where it would have."""


@dataclass(frozen=True)
class Hold:
    """Stay still for ``steps`` control steps."""

    steps: int
    grip: bool


@dataclass(frozen=True)
class StayAt:
    """Keep steering the gripper onto a point (MoveTo's control law) until the episode ends."""

    target: Point
    speed: float
    grip: bool
    gain: float = 30.0


@dataclass(frozen=True)
class Glide:
    """Move along a straight line to a point in exactly ``steps`` control steps, tracking the line.

    The reference point slides uniformly from where the previous glide's reference ended (or from the
    gripper, after any other segment) to ``target``; the command is the reference's velocity plus
    ``gain`` times the gripper's lag behind it. Unlike MoveTo, the timing is fixed and action noise
    does not accumulate into a drift: it is corrected at ``gain`` (1/s) along the way.
    """

    target: Point
    steps: int
    grip: bool
    gain: float = 10.0
    via_offset: tuple[float, float, float] | None = None
    """A detour: the line bends through its midpoint moved by this offset and back to the target."""


Segment = MoveTo | Sweep | Hold | StayAt | Glide


@dataclass
class ScriptedMotion:
    """Plays a list of segments; after the last one the gripper holds still with its last grip."""

    segments: list[Segment]
    max_steps_per_move: int = 150
    _env: ClothGoalEnv | None = field(default=None, init=False, repr=False)
    _targets: list[np.ndarray | None] = field(default_factory=list, init=False, repr=False)
    _segment: int = field(default=0, init=False, repr=False)
    _steps_in_segment: int = field(default=0, init=False, repr=False)
    _via: np.ndarray | None = field(default=None, init=False, repr=False)
    _glide_from: np.ndarray | None = field(default=None, init=False, repr=False)
    """Where the last glide's reference ended, while glides follow each other."""
    _glide_start: np.ndarray | None = field(default=None, init=False, repr=False)

    def reset(self, env: ClothGoalEnv) -> None:
        """Bind to an environment that has just been reset; targets are fixed from its start state."""
        self._env = env
        self._targets = [
            s.target(env) if isinstance(s, MoveTo | StayAt | Glide) else None for s in self.segments
        ]
        self._segment = 0
        self._steps_in_segment = 0
        self._via = None
        self._glide_from = None

    def __call__(self) -> np.ndarray:
        """The next action."""
        if self._env is None:
            raise RuntimeError("call reset(env) after env.reset() first")
        env = self._env
        max_speed = env.world_config.gripper.max_speed
        gripper = env.world.gripper_positions()[0]
        while self._segment < len(self.segments):
            segment = self.segments[self._segment]
            velocity = self._velocity(segment, gripper)
            if velocity is not None:
                self._steps_in_segment += 1
                return _action(env, velocity / max_speed, segment.grip)
            if not isinstance(segment, Glide):
                self._glide_from = None
            self._segment += 1
            self._steps_in_segment = 0
            self._via = None
        last = self.segments[-1]
        return _action(env, np.zeros(3), last.grip)

    def _velocity(self, segment: Segment, gripper: np.ndarray) -> np.ndarray | None:
        """Velocity for this step, or None when the segment is over."""
        env = self._env
        dt = env.world_config.physics.control_dt
        if isinstance(segment, MoveTo):
            target = segment.target(env) if segment.live else self._targets[self._segment]
            if segment.via_offset is not None and self._via is None:
                via = 0.5 * (gripper + target) + np.asarray(segment.via_offset)
                via[2] = max(via[2], min(gripper[2], target[2]))
                self._via = via
            if self._via is not None and np.isfinite(self._via[0]):
                if (
                    np.linalg.norm(self._via - gripper) >= max(segment.tolerance, 0.01)
                    and self._steps_in_segment < self.max_steps_per_move
                ):
                    return _toward(self._via - gripper, segment, dt)
                self._via = np.full(3, np.nan)  # passed (NaN marks it): head for the target from here
                self._steps_in_segment = 0  # with a fresh step budget
            offset = target - gripper
            if (
                np.linalg.norm(offset) < segment.tolerance
                or self._steps_in_segment >= self.max_steps_per_move
            ):
                return None
            return _toward(offset, segment, dt)
        if isinstance(segment, Glide):
            return self._glide_velocity(segment, gripper, dt)
        if isinstance(segment, StayAt):
            return _toward(self._targets[self._segment] - gripper, segment, dt)
        if self._steps_in_segment >= segment.steps:
            return None
        if not isinstance(segment, Sweep):
            return np.zeros(3)
        if segment.until is not None and segment.until(env, gripper):
            return None
        half = (segment.expected_steps or segment.steps) // 2
        step = self._steps_in_segment
        sign = 1.0 if step < half else -1.0 if step < 2 * half else 0.0
        return np.asarray(segment.velocity, dtype=float) + sign * np.asarray(segment.wobble, dtype=float)

    def _glide_velocity(self, glide: Glide, gripper: np.ndarray, dt: float) -> np.ndarray | None:
        step, target = self._steps_in_segment, self._targets[self._segment]
        if step == 0:
            self._glide_start = gripper.copy() if self._glide_from is None else self._glide_from
        start = self._glide_start
        if step >= glide.steps:
            self._glide_from = target
            return None
        points = [start, target]
        if glide.via_offset is not None:
            via = 0.5 * (start + target) + np.asarray(glide.via_offset)
            via[2] = max(via[2], min(start[2], target[2]))
            points.insert(1, via)
        legs = len(points) - 1
        # The reference now (at the start of this step) on a path of equal-duration legs, and the
        # velocity of the leg it moves along during the step: on track, the gripper stays on it.
        s = step / glide.steps * legs
        leg = min(int(s), legs - 1)
        a, b = points[leg], points[leg + 1]
        reference = a + (s - leg) * (b - a)
        velocity = (b - a) * legs / (glide.steps * dt)
        return velocity + glide.gain * (reference - gripper)


def _toward(offset: np.ndarray, segment: MoveTo | StayAt, dt: float) -> np.ndarray:
    # Invariant: gain * dt <= 1, so the gripper never overshoots the target in one step.
    return np.clip(offset * min(segment.gain, 1.0 / dt), -segment.speed, segment.speed)


def _action(env: ClothGoalEnv, velocity: np.ndarray, grip: bool) -> np.ndarray:
    velocity = np.clip(velocity, -1.0, 1.0)
    if env.action_space.shape[0] == 3:
        return velocity.astype(np.float32)
    return np.append(velocity, 1.0 if grip else -1.0).astype(np.float32)


def node_start(u: float, v: float, lift: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> Point:
    """A point fixed relative to where the cloth node nearest (u, v) was at the start of the episode."""

    def point(env: ClothGoalEnv) -> np.ndarray:
        return env.start_node_positions[env.world.index.node_at(u, v)] + np.asarray(lift)

    return point


def node_now(u: float, v: float, offset: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> Point:
    """The current position of the cloth node nearest (u, v), plus an offset (use with ``live=True``)."""

    def point(env: ClothGoalEnv) -> np.ndarray:
        node = env.world.index.node_at(u, v)
        return env.world.node_positions(np.array([node]))[0] + np.asarray(offset)

    return point


def gripper_start(offset: tuple[float, float, float]) -> Point:
    """A point fixed relative to the (first) gripper's start position."""

    def point(env: ClothGoalEnv) -> np.ndarray:
        return env.world.gripper_positions()[0] + np.asarray(offset)

    return point


# ---------------------------------------------------------------------------------------------- tasks
def diagonal_carry(
    lift: float = 0.06,
    speed: float = 0.5,
    overshoot: float = 0.0,
    lower_speed: float = 0.25,
    settle_steps: int = 10,
    release: bool = False,
    grasp_at_start: bool = True,
) -> ScriptedMotion:
    """Diagonal folding: grasp corner A, lift it, carry it over the goal, lower it onto the goal.

    As in the paper, the corner stays grasped from the first step to the last: the gripper starts within
    grasp range of corner A and closes at once, and at the end keeps steering the corner back onto the
    goal, so only where the gripper stops matters. With 10 % action noise this succeeded in 30 of 30
    episodes, against 26 of 30 with a release.

    With ``grasp_at_start=False`` the gripper first descends onto the corner with the grip open and closes
    there. Agents trained on those demonstrations learnt an open grip for the first steps, and a policy
    that then failed to close wandered off without the corner (5 of 20 episodes of one trained policy).

    With ``release=True`` the corner is laid ``overshoot`` beyond the goal (along the fold direction),
    held for ``settle_steps`` and let go. After the release the fold's bending stiffness pushes the
    corner back by 1-3 cm; an overshoot of 1 cm made that worse, not better: the corner, now at the
    bottom layer's edge, sprang up and slid off it.
    """

    def beyond_goal(height: float) -> Point:
        def point(env: ClothGoalEnv) -> np.ndarray:
            goal, start = env.goal[0], env.start_node_positions[env.world.index.node_at(0.0, 0.0)]
            direction = np.append((goal - start)[:2], 0.0)
            direction /= max(float(np.linalg.norm(direction)), 1e-9)
            return goal + overshoot * direction + np.array([0.0, 0.0, height])

        return point

    descend = MoveTo(node_start(0.0, 0.0, (0.0, 0.0, 0.005)), speed=speed, grip=False, tolerance=0.004)
    carry: list[Segment] = [
        *([] if grasp_at_start else [descend]),
        Hold(1, grip=True),
        MoveTo(node_start(0.0, 0.0, (0.0, 0.0, lift)), speed=speed, grip=True),
        MoveTo(beyond_goal(lift), speed=speed, grip=True),
        MoveTo(beyond_goal(0.0), speed=min(lower_speed, speed), grip=True),
    ]
    if release:
        return ScriptedMotion([*carry, Hold(settle_steps, grip=True), Hold(1, grip=False)])
    return ScriptedMotion([*carry, StayAt(beyond_goal(0.0), speed=min(lower_speed, speed), grip=True)])


def place_swing(
    back: float = 0.19,
    rise: float = 0.035,
    forward_speed: float = 0.97,
    up_speed: float = 1.4,
    swing_steps: int = 4,
    final_height: float = 0.02,
    lay_speed: float = 1.6,
) -> ScriptedMotion:
    """Placing: back away from the table, swing forward and up, then lay the cloth at the edge."""

    def edge_point(env: ClothGoalEnv) -> np.ndarray:
        start = env.world.gripper_positions()[0]
        return np.array([env.workspace.high[0], start[1], final_height])

    return ScriptedMotion(
        [
            MoveTo(gripper_start((-back, 0.0, rise)), speed=0.9, grip=True),
            Sweep((forward_speed, 0.0, up_speed), steps=swing_steps, grip=True),
            MoveTo(edge_point, speed=lay_speed, grip=True),
        ]
    )


def sideways_swing(
    lift: float = 0.08,
    back: float = 0.139,
    speed: float = 1.794,
    drop: float = -0.083,
    release_before_fold: float = 0.006,
    settle_steps: int = 46,
    grasp_u: float = 0.5,
    sideways_speed: float = 0.0,
) -> ScriptedMotion:
    """Sideways: fling the near half over by the middle of its edge, then put corner (0, 0) in place.

    Grasp the near edge's midpoint (0.5, 0), pull it back and up, sweep it toward the fold line and let go
    just before it: the near half flies over and lands on the far half, carrying the unreachable corner
    (1, 0) to its goal. After it settles, re-grasp corner (0, 0) where it landed and lay it on goal 0.
    """

    def lifted(env: ClothGoalEnv) -> np.ndarray:
        start = node_start(grasp_u, 0.0)(env)
        return np.array([start[0], start[1] - back, lift])

    def at_release(env: ClothGoalEnv, gripper: np.ndarray) -> bool:
        fold_y = 0.5 * (node_start(0.0, 0.0)(env)[1] + node_start(0.0, 1.0)(env)[1])
        return bool(gripper[1] >= fold_y - release_before_fold - 1e-6 or gripper[2] < 0.01)

    return ScriptedMotion(
        [
            MoveTo(node_start(grasp_u, 0.0, (0.0, 0.0, 0.005)), speed=0.9, grip=False, tolerance=0.004),
            Hold(1, grip=True),
            MoveTo(lifted, speed=0.9, grip=True),
            # About 8 steps at the default speed: from `back` behind the edge to just short of the fold line.
            Sweep(
                (sideways_speed, speed, -drop * speed),
                steps=100,
                grip=True,
                until=at_release,
                expected_steps=max(1, round((back + 0.15 - release_before_fold) / (speed * 0.02))),
            ),
            Hold(settle_steps, grip=False),
            MoveTo(node_now(0.0, 0.0, (0.0, 0.0, 0.004)), speed=0.5, grip=False, live=True, tolerance=0.006),
            Hold(1, grip=True),
            MoveTo(goal_point(0, (0.0, 0.0, 0.01)), speed=0.15, grip=True),
            MoveTo(goal_point(0, (0.0, 0.0, 0.0)), speed=0.2, grip=True),
            Hold(1, grip=False),
        ]
    )


def sideways_corner_swing(
    back: float = 0.027,
    lift: float = 0.069,
    lift_steps: int = 9,
    peak: tuple[float, float, float] = (0.027, 0.253, 0.148),
    swing_steps: int = 21,
    lay_height: float = 0.072,
    lay_steps: int = 34,
    goal_shift_gain: float = -0.232,
    inward: float = 0.013,
    track_gain: float = 10.0,
) -> ScriptedMotion:
    """Sideways, as in the paper: hold near corner (0, 0) from the first step and swing it over.

    The gripper starts within grasp range of corner (0, 0) and closes at once. It pulls the corner back
    and up (``back`` behind, ``lift`` above, ``inward`` towards the cloth's middle), swings it up and over
    the fold line to ``peak`` (relative to the corner's start) in ``swing_steps`` steps, so that the near
    half flies over and carries the unreachable corner (1, 0) with it, then lays the corner on its goal,
    from ``lay_height`` above it in ``lay_steps`` steps, and keeps it there. Every move is a Glide: fixed
    timing, with feedback that corrects action noise on the way. ``goal_shift_gain`` moves where corner
    (0, 0) is laid by that fraction of how far goal 1 lies from the far corner (1, 1). The defaults came
    from a cross-entropy search on the v1 cloth (seeds 100-157, half of them with the recordings' action
    noise), which settled on a small negative gain; they solve 19 of seeds 0-19 without noise.
    ``track_gain`` (1/s) is how fast every glide and the final hold correct the gripper's lag behind
    the reference; at most 1 / control step (50 /s), which works off one step's noise on the next.
    """

    def lay_point(height: float) -> Point:
        def point(env: ClothGoalEnv) -> np.ndarray:
            far = env.start_node_positions[env.world.index.node_at(1.0, 1.0)]
            shift = env.goal[1] - far
            shift[2] = 0.0
            return env.goal[0] + goal_shift_gain * shift + np.array([0.0, 0.0, height])

        return point

    return ScriptedMotion(
        [
            Glide(node_start(0.0, 0.0, (inward, -back, lift)), lift_steps, grip=True, gain=track_gain),
            Glide(node_start(0.0, 0.0, peak), swing_steps, grip=True, gain=track_gain),
            Glide(lay_point(lay_height), lay_steps, grip=True, gain=track_gain),
            Glide(lay_point(0.0), 8, grip=True, gain=track_gain),
            StayAt(lay_point(0.0), speed=0.5, grip=True, gain=track_gain),
        ]
    )


def sideways_quasi_static(grasp_u: float = 0.0, lift: float = 0.05, speed: float = 0.1) -> ScriptedMotion:
    """Sideways without a swing: carry near-edge node (grasp_u, 0) slowly onto the start position of its
    mirror image (grasp_u, 1), lower it, let go."""
    return ScriptedMotion(
        [
            MoveTo(node_start(grasp_u, 0.0, (0.0, 0.0, 0.005)), speed=0.9, grip=False, tolerance=0.004),
            Hold(1, grip=True),
            MoveTo(node_start(grasp_u, 0.0, (0.0, 0.0, lift)), speed=speed, grip=True),
            MoveTo(node_start(grasp_u, 1.0, (0.0, 0.0, lift)), speed=speed, grip=True),
            MoveTo(node_start(grasp_u, 1.0, (0.0, 0.0, 0.01)), speed=speed, grip=True),
            Hold(1, grip=False),
        ]
    )


def place_quasi_static(height: float = 0.32, speed: float = 0.1) -> ScriptedMotion:
    """Placing without a swing: lift the hanging cloth above the table, move to the edge, lower it."""

    def above_edge(z: float) -> Point:
        def point(env: ClothGoalEnv) -> np.ndarray:
            return np.array([env.workspace.high[0], env.world.gripper_positions()[0, 1], z])

        return point

    return ScriptedMotion(
        [
            MoveTo(gripper_start((0.0, 0.0, height - 0.1)), speed=speed, grip=True),
            MoveTo(above_edge(height), speed=speed, grip=True),
            MoveTo(above_edge(0.02), speed=speed, grip=True),
        ]
    )


def goal_point(goal: int, offset: tuple[float, float, float]) -> Point:
    """A point fixed relative to goal point ``goal`` of the episode."""

    def point(env: ClothGoalEnv) -> np.ndarray:
        return env.goal[goal] + np.asarray(offset)

    return point


_V0_MOTIONS: dict[str, dict[str, Callable[[], ScriptedMotion]]] = {
    "diagonal-fold": {"swing": diagonal_carry, "quasi-static": lambda: diagonal_carry(speed=0.1)},
    "sideways-fold": {"swing": sideways_swing, "quasi-static": sideways_quasi_static},
    "place-on-table": {"swing": place_swing, "quasi-static": place_quasi_static},
}

_V1_PLACE_SWING = {
    "back": 0.257,
    "rise": 0.024,
    "forward_speed": 1.416,
    "up_speed": 0.839,
    "swing_steps": 5,
    "final_height": 0.04,
    "lay_speed": 1.712,
}
"""place_swing's parameters for the v1 cloth (a cross-entropy search, see the README)."""

_V1_SIDEWAYS_TIGHT_SWING = {
    "back": 0.021,
    "lift": 0.0686,
    "lift_steps": 18,
    "peak": (0.0209, 0.2311, 0.1598),
    "swing_steps": 25,
    "lay_height": 0.0615,
    "lay_steps": 35,
    "goal_shift_gain": 0.281,
    "inward": 0.028,
    "track_gain": 50.0,
}
"""sideways_corner_swing's parameters searched with every glide correcting one step's noise on the next
(track_gain 50 /s) on the v1 cloth: 0.64 of 100 noisy episodes, against 0.43 for v1's "swing"
(results/demonstrators-v1-search/sideways-gain50.json holds the search and its evaluation)."""

_V1_MOTIONS = {
    **_V0_MOTIONS,
    "sideways-fold": {
        "swing": sideways_corner_swing,
        "tight-swing": partial(sideways_corner_swing, **_V1_SIDEWAYS_TIGHT_SWING),
        "quasi-static": sideways_quasi_static,
    },
    "place-on-table": {"swing": partial(place_swing, **_V1_PLACE_SWING), "quasi-static": place_quasi_static},
}

REFERENCE_MOTIONS: dict[str, dict[str, dict[str, Callable[[], ScriptedMotion]]]] = {
    "v0": _V0_MOTIONS,
    "v1": _V1_MOTIONS,
    "v2": _V1_MOTIONS,  # v2 changes the folding tasks' success, not the cloth the motions were tuned on
}
"""Each environment version's reference motions, by task and policy name. The static task needs no
swing: its "swing" is the ordinary carry, and its quasi-static one the same carry at 0.1 m/s. "swing" is
the version's demonstrator; others (Sideways' "tight-swing" from v1) are alternatives to it that a
command names explicitly."""


def reference_motions(task: str) -> dict[str, Callable[[], ScriptedMotion]]:
    """The reference motions of a task given by command-line name (latest version) or Gymnasium id."""
    from dynacloth.envs.registration import task_entry

    entry = task_entry(task)
    return REFERENCE_MOTIONS[entry.version][entry.name]


def reference_motion(task: str, name: str) -> Callable[[], ScriptedMotion]:
    """One of ``reference_motions(task)``; a ValueError names the task's motions if it has no ``name``."""
    available = reference_motions(task)
    if name not in available:
        raise ValueError(f"{task} has no reference motion {name!r}; it has {', '.join(available)}")
    return available[name]
