"""The task table: every registered environment, its Gymnasium id, command-line name and horizon.

Each task is registered once per environment version. A version freezes what an episode does (physics,
start and goal distribution, action scale), so a figure measured on ``-v0`` stays reproducible after
``-v1`` changes the physics. Command-line names (``sideways-fold``) mean the latest version; a full
Gymnasium id (``dynacloth/SidewaysFold-v0``) picks an older one.
"""

from __future__ import annotations

from dataclasses import dataclass

import gymnasium as gym

from dynacloth.sim.versions import LATEST_VERSION, VERSIONS


@dataclass(frozen=True)
class TaskEntry:
    """One registered (task, version)."""

    name: str
    """Command-line name, e.g. ``sideways-fold``."""
    env_id: str
    """Gymnasium id, e.g. ``dynacloth/SidewaysFold-v1``."""
    entry_point: str
    """``module:Class`` of the environment."""
    horizon: int
    """Episode length T (control steps)."""
    dynamic: bool
    """Whether the task can only be solved by a dynamic (swing) motion."""
    version: str
    """Environment version, e.g. ``v1``: which frozen physics preset the environment is built with."""


@dataclass(frozen=True)
class _Task:
    name: str
    class_name: str
    entry_point: str
    horizon: int
    dynamic: bool


_TASKS = (
    _Task("diagonal-fold", "DiagonalFold", "dynacloth.envs.diagonal_fold:DiagonalFoldEnv", 200, False),
    _Task("sideways-fold", "SidewaysFold", "dynacloth.envs.sideways_fold:SidewaysFoldEnv", 300, True),
    _Task("place-on-table", "PlaceOnTable", "dynacloth.envs.place_on_table:PlaceOnTableEnv", 500, True),
)

TASKS: tuple[TaskEntry, ...] = tuple(
    TaskEntry(
        task.name,
        f"dynacloth/{task.class_name}-{version}",
        task.entry_point,
        task.horizon,
        task.dynamic,
        version,
    )
    for version in VERSIONS
    for task in _TASKS
)
"""Every registered environment, oldest version first."""

TASK_NAMES: tuple[str, ...] = tuple(task.name for task in _TASKS)
"""The command-line names, in the paper's order."""

LATEST_TASKS: tuple[TaskEntry, ...] = tuple(t for t in TASKS if t.version == LATEST_VERSION)
"""The latest version of every task, in the paper's order."""

_ALIASES = {"diagonal": "diagonal-fold", "sideways": "sideways-fold", "placing": "place-on-table"}


def register_all() -> None:
    """Register every task with Gymnasium (idempotent), with ClothVectorEnv as its vector entry point."""
    from dynacloth.envs.vector import vector_entry_point

    for task in TASKS:
        if task.env_id not in gym.registry:
            gym.register(
                id=task.env_id,
                entry_point=task.entry_point,
                vector_entry_point=vector_entry_point(task.env_id),
                max_episode_steps=task.horizon,
                kwargs={"version": task.version},
            )


def task_entry(name: str, version: str | None = None) -> TaskEntry:
    """Look a task up by command-line name or short alias (the latest version, or ``version``) or by
    Gymnasium id (its own version; ``version``, if given, must agree)."""
    key = _ALIASES.get(name, name)
    for task in TASKS:
        if key == task.env_id and version in (None, task.version):
            return task
        if key == task.name and task.version == (version or LATEST_VERSION):
            return task
    known = ", ".join(TASK_NAMES)
    raise ValueError(
        f"unknown task {name!r}; known tasks: {known}, or a Gymnasium id such as {TASKS[0].env_id}"
    )


def resolve_task_id(name: str) -> str:
    """Gymnasium id of a task given by name; any other id containing '/' is passed through."""
    if "/" in name and not name.startswith("dynacloth/"):
        return name
    return task_entry(name).env_id
