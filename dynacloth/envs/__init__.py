"""The paper's three cloth tasks as Gymnasium goal environments."""

from dynacloth.envs.registration import (
    LATEST_TASKS,
    TASK_NAMES,
    TASKS,
    TaskEntry,
    register_all,
    resolve_task_id,
    task_entry,
)

__all__ = [
    "LATEST_TASKS",
    "TASK_NAMES",
    "TASKS",
    "TaskEntry",
    "register_all",
    "resolve_task_id",
    "task_entry",
]
