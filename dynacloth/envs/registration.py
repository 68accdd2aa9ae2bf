"""The task table: every registered environment, its Gymnasium id, command-line name and horizon.

Each task is registered once per environment version that changed it. A version freezes what an episode
does (physics, start and goal distribution, success, action scale), so a figure measured on ``-v0`` stays
reproducible after ``-v1`` changes the physics. v0 and v1 changed every task; v2 changed only the folding
tasks' success, so Placing's latest is still ``PlaceOnTable-v1``. Command-line names (``sideways-fold``)
mean a task's latest version; a full Gymnasium id (``dynacloth/SidewaysFold-v0``) picks an older one.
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
    versions: tuple[str, ...]
    """The environment versions that changed this task (a subset of VERSIONS, oldest first)."""


_FOLDING_VERSIONS = ("v0", "v1", "v2")
_TASKS = (
    _Task(
        "diagonal-fold",
        "DiagonalFold",
        "dynacloth.envs.diagonal_fold:DiagonalFoldEnv",
        200,
        False,
        _FOLDING_VERSIONS,
    ),
    _Task(
        "sideways-fold",
        "SidewaysFold",
        "dynacloth.envs.sideways_fold:SidewaysFoldEnv",
        300,
        True,
        _FOLDING_VERSIONS,
    ),
    # v2 changed the folding tasks' success; Placing has no anchor points, so its episodes are v1's.
    _Task(
        "place-on-table",
        "PlaceOnTable",
        "dynacloth.envs.place_on_table:PlaceOnTableEnv",
        500,
        True,
        ("v0", "v1"),
    ),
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
    if version in task.versions
)
"""Every registered environment, oldest version first."""

TASK_NAMES: tuple[str, ...] = tuple(task.name for task in _TASKS)
"""The command-line names, in the paper's order."""

LATEST_TASKS: tuple[TaskEntry, ...] = tuple(
    next(t for t in reversed(TASKS) if t.name == task.name) for task in _TASKS
)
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
    """Look a task up by command-line name or short alias, or by Gymnasium id (its own version;
    ``version``, if given, must agree).

    A name means the task's latest version, or with ``version`` the task as it was in that version of the
    suite: its newest version up to ``version`` (``place-on-table`` at ``v2`` is ``PlaceOnTable-v1``, which
    v2 did not change)."""
    key = _ALIASES.get(name, name)
    if version is not None and version not in VERSIONS:
        raise ValueError(f"version: unknown environment version {version!r}; known: {', '.join(VERSIONS)}")
    for task in TASKS:
        if key == task.env_id and version in (None, task.version):
            return task
    newest = VERSIONS.index(version or LATEST_VERSION)
    for task in reversed(TASKS):
        if key == task.name and VERSIONS.index(task.version) <= newest:
            return task
    known = ", ".join(TASK_NAMES)
    raise ValueError(
        f"unknown task {name!r}; known tasks: {known}, or a Gymnasium id such as {TASKS[0].env_id}"
    )


def resolve_task_id(name: str, version: str | None = None) -> str:
    """Gymnasium id of a task given by name (at ``version``, see task_entry); any other id containing '/'
    is passed through."""
    if "/" in name and not name.startswith("dynacloth/"):
        return name
    return task_entry(name, version).env_id
