"""The task table: every registered environment, its Gymnasium id, command-line name and horizon."""

from __future__ import annotations

from dataclasses import dataclass

import gymnasium as gym


@dataclass(frozen=True)
class TaskEntry:
    """One registered task."""

    name: str
    """Command-line name, e.g. ``sideways-fold``."""
    env_id: str
    """Gymnasium id, e.g. ``dynacloth/SidewaysFold-v0``."""
    entry_point: str
    """``module:Class`` of the environment."""
    horizon: int
    """Episode length T (control steps)."""
    dynamic: bool
    """Whether the task can only be solved by a dynamic (swing) motion."""


TASKS: tuple[TaskEntry, ...] = (
    TaskEntry(
        "diagonal-fold",
        "dynacloth/DiagonalFold-v0",
        "dynacloth.envs.diagonal_fold:DiagonalFoldEnv",
        200,
        False,
    ),
    TaskEntry(
        "sideways-fold",
        "dynacloth/SidewaysFold-v0",
        "dynacloth.envs.sideways_fold:SidewaysFoldEnv",
        300,
        True,
    ),
    TaskEntry(
        "place-on-table",
        "dynacloth/PlaceOnTable-v0",
        "dynacloth.envs.place_on_table:PlaceOnTableEnv",
        500,
        True,
    ),
)

_ALIASES = {"diagonal": "diagonal-fold", "sideways": "sideways-fold", "placing": "place-on-table"}


def register_all() -> None:
    """Register every task with Gymnasium (idempotent), with ClothVectorEnv as its vector entry point."""
    from dynacloth.envs.vector import vector_entry_point

    for task in TASKS:
        if task.env_id not in gym.registry:
            gym.register(
                id=task.env_id,
                entry_point=task.entry_point,
                vector_entry_point=vector_entry_point(task.name),
                max_episode_steps=task.horizon,
            )


def task_entry(name: str) -> TaskEntry:
    """Look a task up by command-line name, short alias or Gymnasium id."""
    key = _ALIASES.get(name, name)
    for task in TASKS:
        if key in (task.name, task.env_id):
            return task
    known = ", ".join(t.name for t in TASKS)
    raise ValueError(f"unknown task {name!r}; known tasks: {known} (or their Gymnasium ids)")


def resolve_task_id(name: str) -> str:
    """Gymnasium id of a task given by name; any other id containing '/' is passed through."""
    if "/" in name and not name.startswith("dynacloth/"):
        return name
    return task_entry(name).env_id
