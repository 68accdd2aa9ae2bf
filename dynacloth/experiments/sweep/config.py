"""Sweep files: a TOML grid of tasks x methods x seeds x observed points x DDPGConfig fields.

A sweep file is read into a typed, validated SweepConfig; every key it may hold is one of SweepConfig's
fields (``set``, ``task_set.<task>`` and ``grid.set`` are tables of DDPGConfig fields). Unknown keys,
unknown DDPGConfig fields and values of the wrong type raise ValueError naming the file and the key.
"""

from __future__ import annotations

import itertools
import os
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from dynacloth.agents.config import METHODS, DDPGConfig, parse_overrides
from dynacloth.sim.versions import VERSIONS
from dynacloth.training.commands import DEFAULT_DEMO_EPISODES, check_demo_episodes

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10: the same parser, installed as the tomli dependency
    import tomli as tomllib  # type: ignore[no-redef]

SWEEP_KEYS: tuple[str, ...] = (
    "name",
    "tasks",
    "version",
    "methods",
    "seeds",
    "observed_points",
    "epochs",
    "max_hours_per_run",
    "register",
    "env_kwargs",
    "demos",
    "demo_episodes",
    "set",
    "task_set",
    "grid",
)
GRID_KEYS: tuple[str, ...] = ("set",)
AXIS_FIELDS: dict[str, str] = {"method": "methods", "seed": "seeds", "n_epochs": "epochs"}
"""DDPGConfig fields that have their own sweep key and may not appear in [set], [task_set.*] or [grid.set]."""
SAFE_NAME = re.compile(r"^[A-Za-z0-9._-]+$")


@dataclass(frozen=True)
class SweepConfig:
    """One sweep: every combination of tasks, methods, observed points, grid values and seeds is a run."""

    name: str
    """Folder of the sweep under the output directory (letters, digits, '.', '_', '-')."""
    tasks: tuple[str, ...]
    """Task names (``diagonal-fold``) or Gymnasium ids containing '/'."""
    methods: tuple[str, ...]
    """DDPGConfig methods, e.g. ``ddpg-her``."""
    seeds: tuple[int, ...]
    """Run seeds; each grid point is trained once per seed."""
    version: str | None = None
    """Environment version the task names mean: each task as it was in that version (its newest version
    up to it; ``place-on-table`` at ``v2`` is ``PlaceOnTable-v1``). None: each task's latest. A study's
    file names its version, so that a later version does not change what its runs train."""
    observed_points: tuple[int | None, ...] = (None,)
    """Values of the env's ``observed_points``; None: the env's default, and no ``p<k>`` folder level."""
    epochs: int = DDPGConfig.n_epochs
    """n_epochs of every run."""
    max_hours_per_run: float | None = None
    """Wall-time budget of each run over all sweep invocations together; None: no limit."""
    register: tuple[str, ...] = ()
    """``module`` or ``module:function`` entries imported (and called) in every worker before a run, to
    register environments that ``import dynacloth`` does not."""
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    """Fixed keyword arguments of every gym.make (observed_points comes from its own key)."""
    demos: dict[str, Path] = field(default_factory=dict)
    """Demonstration file per task for the demo methods; tasks not named record the default demos."""
    demo_episodes: int = DEFAULT_DEMO_EPISODES
    """Demonstrations recorded for the demo methods' runs of tasks without a file in ``demos`` (the
    paper's 20 by default; more is a named option)."""
    fixed: dict[str, Any] = field(default_factory=dict)
    """The [set] table: DDPGConfig fields shared by every run."""
    task_fixed: dict[str, dict[str, Any]] = field(default_factory=dict)
    """The [task_set.<task>] tables: DDPGConfig fields of one task's runs, over [set]'s (no folder level,
    as for [set])."""
    grid: dict[str, tuple[Any, ...]] = field(default_factory=dict)
    """The [grid.set] table: DDPGConfig fields swept over, in file order (each one a folder level)."""

    def __post_init__(self) -> None:
        if not SAFE_NAME.match(self.name):
            raise ValueError(f"name: must be letters, digits, '.', '_' or '-', got {self.name!r}")
        if self.version is not None and self.version not in VERSIONS:
            raise ValueError(f"version: must be one of {list(VERSIONS)}, got {self.version!r}")
        for key in ("tasks", "methods", "seeds", "observed_points"):
            values = getattr(self, key)
            if not values:
                raise ValueError(f"{key}: must be a non-empty list")
            if len(set(values)) != len(values):
                raise ValueError(f"{key}: values must be distinct, got {list(values)}")
        bad = [method for method in self.methods if method not in METHODS]
        if bad:
            raise ValueError(f"methods: {bad} are not among {list(METHODS)}")
        if any(isinstance(s, bool) or not isinstance(s, int) or s < 0 for s in self.seeds):
            raise ValueError(f"seeds: must be non-negative integers, got {list(self.seeds)}")
        if any(
            p is not None and (isinstance(p, bool) or not isinstance(p, int) or p < 1)
            for p in self.observed_points
        ):
            raise ValueError(f"observed_points: must be positive integers, got {list(self.observed_points)}")
        if isinstance(self.epochs, bool) or not isinstance(self.epochs, int) or self.epochs < 0:
            raise ValueError(f"epochs: must be a non-negative integer, got {self.epochs!r}")
        hours = self.max_hours_per_run
        if hours is not None and (
            isinstance(hours, bool) or not isinstance(hours, int | float) or hours <= 0
        ):
            raise ValueError(f"max_hours_per_run: must be a positive number, got {hours!r}")
        if "observed_points" in self.env_kwargs:
            raise ValueError("env_kwargs: observed_points has its own key; set observed_points = [...]")
        check_demo_episodes(self.demo_episodes)
        if self.demo_episodes != DEFAULT_DEMO_EPISODES:
            if not any(DDPGConfig(method=method).use_demos for method in self.methods):
                raise ValueError(f"demo_episodes = {self.demo_episodes}: no method uses demonstrations")
            if set(self.demos) == set(self.tasks):
                raise ValueError(
                    f"demo_episodes = {self.demo_episodes}: every task has a demos file, "
                    "so nothing is recorded"
                )
        unknown_tasks = sorted(set(self.demos) - set(self.tasks))
        if unknown_tasks:
            raise ValueError(f"demos: {unknown_tasks} are not among tasks {list(self.tasks)}")
        unknown_tasks = sorted(set(self.task_fixed) - set(self.tasks))
        if unknown_tasks:
            raise ValueError(f"task_set: {unknown_tasks} are not among tasks {list(self.tasks)}")
        task_fields = [name for fields in self.task_fixed.values() for name in fields]
        for name in (*self.fixed, *task_fields, *self.grid):
            if name in AXIS_FIELDS:
                raise ValueError(
                    f"{name} has its own sweep key: use {AXIS_FIELDS[name]} = ... instead of [set]"
                )
        for table, names in (("[set]", self.fixed), ("[task_set.*]", task_fields)):
            both = sorted(set(names) & set(self.grid))
            if both:
                raise ValueError(f"{both} appear in both {table} and [grid.set]")
        for name, values in self.grid.items():
            if not values or len(set(map(repr, values))) != len(values):
                raise ValueError(f"grid.set.{name}: must be a non-empty list of distinct values")
        self._check_configs()

    def fixed_fields(self, task: str) -> dict[str, Any]:
        """The DDPGConfig fields every run of ``task`` shares: [set], then its [task_set.<task>]."""
        return {**self.fixed, **self.task_fixed.get(task, {})}

    def _check_configs(self) -> None:
        """Build the DDPGConfig of every task's settings, method and grid point once, so a bad value fails
        on loading."""
        settings = {None: self.fixed} | {task: self.fixed_fields(task) for task in self.task_fixed}
        for task, fixed in settings.items():
            for method in self.methods:
                for values in itertools.product(*self.grid.values()):
                    point = dict(zip(self.grid, values, strict=True))
                    fields = {
                        **fixed,
                        **point,
                        "method": method,
                        "seed": self.seeds[0],
                        "n_epochs": self.epochs,
                    }
                    try:
                        DDPGConfig(**fields)
                    except ValueError as error:
                        where = (f"task {task}, " if task else "") + f"method {method}"
                        where += f", grid point {point}" if point else ""
                        raise ValueError(f"{where}: {error}") from error


def load_sweep(path: str | os.PathLike[str]) -> SweepConfig:
    """Read and validate a sweep file; ValueError naming the file and the offending key otherwise."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"sweep file {path} not found")
    try:
        with open(path, "rb") as handle:
            table = tomllib.load(handle)
    except tomllib.TOMLDecodeError as error:
        raise ValueError(f"{path}: not valid TOML: {error}") from error
    try:
        return sweep_from_table(table, default_name=path.stem, base_dir=path.parent)
    except ValueError as error:
        raise ValueError(f"{path}: {error}") from error


def sweep_from_table(table: dict[str, Any], default_name: str, base_dir: Path) -> SweepConfig:
    """A SweepConfig from a parsed TOML table; relative demo paths are taken from base_dir."""
    _refuse_unknown(table, SWEEP_KEYS, "")
    grid_table = _table(table, "grid")
    _refuse_unknown(grid_table, GRID_KEYS, "grid.")
    grid = dict(
        _field_values(f"grid.set.{name}", name, values)
        for name, values in _table(grid_table, "set", "grid.").items()
    )
    return SweepConfig(
        name=_typed(table, "name", str, default_name),
        tasks=tuple(_list(table, "tasks", str)),
        version=_typed(table, "version", str, None),
        methods=tuple(_list(table, "methods", str)),
        seeds=tuple(_list(table, "seeds", int)),
        observed_points=tuple(_list(table, "observed_points", int, default=[None])),
        epochs=_typed(table, "epochs", int, DDPGConfig.n_epochs),
        max_hours_per_run=_typed(table, "max_hours_per_run", int | float, None),
        register=tuple(_list(table, "register", str, default=[])),
        env_kwargs=dict(_table(table, "env_kwargs")),
        demos={
            task: base_dir / _require_str(f"demos.{task}", p) for task, p in _table(table, "demos").items()
        },
        demo_episodes=_typed(table, "demo_episodes", int, DEFAULT_DEMO_EPISODES),
        fixed=_field_table(_table(table, "set"), "set"),
        task_fixed={
            task: _field_table(_table(_table(table, "task_set"), task, "task_set."), f"task_set.{task}")
            for task in _table(table, "task_set")
        },
        grid=grid,
    )


def _refuse_unknown(table: dict[str, Any], known: tuple[str, ...], prefix: str) -> None:
    unknown = sorted(set(table) - set(known))
    if unknown:
        names = [prefix + key for key in unknown]
        raise ValueError(f"unknown keys {names}; a sweep file may hold {[prefix + k for k in known]}")


def _table(table: dict[str, Any], key: str, prefix: str = "") -> dict[str, Any]:
    value = table.get(key, {})
    if not isinstance(value, dict):
        raise ValueError(f"{prefix}{key}: must be a table ([{prefix}{key}]), got {value!r}")
    return value


def _typed(table: dict[str, Any], key: str, kind: Any, default: Any) -> Any:
    value = table.get(key, default)
    if value is not default and (isinstance(value, bool) or not isinstance(value, kind)):
        raise ValueError(f"{key}: must be {getattr(kind, '__name__', kind)}, got {value!r}")
    return value


def _list(table: dict[str, Any], key: str, kind: type, default: list[Any] | None = None) -> list[Any]:
    if key not in table:
        if default is None:
            raise ValueError(f"{key}: missing (a list of {kind.__name__})")
        return default
    values = table[key]
    if not isinstance(values, list) or any(isinstance(v, bool) or not isinstance(v, kind) for v in values):
        raise ValueError(f"{key}: must be a list of {kind.__name__}, got {values!r}")
    return values


def _require_str(key: str, value: Any) -> str:
    if not isinstance(value, str):
        raise ValueError(f"{key}: must be a path string, got {value!r}")
    return value


def _field_value(key: str, name: str, value: Any) -> tuple[str, Any]:
    """(field, value) of a DDPGConfig field from TOML, converted and checked as ``--set name=value``
    would be (so ``"none"`` gives None for an optional field)."""
    if isinstance(value, list | dict):
        raise ValueError(
            f"{key}: must be a single value (lists of values go under [grid.set]), got {value!r}"
        )
    text = ("true" if value else "false") if isinstance(value, bool) else str(value)
    try:
        ((field_name, converted),) = parse_overrides([f"{name}={text}"]).items()
    except ValueError as error:
        raise ValueError(f"{key}: {error}") from error
    return field_name, converted


def _field_table(table: dict[str, Any], key: str) -> dict[str, Any]:
    return dict(_field_value(f"{key}.{name}", name, value) for name, value in table.items())


def _field_values(key: str, name: str, values: Any) -> tuple[str, tuple[Any, ...]]:
    if not isinstance(values, list):
        raise ValueError(f"{key}: must be a list of values, got {values!r}")
    converted = [_field_value(key, name, value) for value in values]
    return (converted[0][0] if converted else name), tuple(value for _, value in converted)
