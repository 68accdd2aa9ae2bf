"""A sweep expanded into runs: one RunSpec per grid point and seed, each an ordinary train() run directory.

Run folders are named from their grid point, one level per axis, so that a rerun of the same sweep file
finds the same folders: ``<out>/<sweep>/<task>/<method>[/p<k>][/<field>-<value>...]/s<seed>``.
"""

from __future__ import annotations

import dataclasses
import itertools
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from dynacloth.agents.config import DDPGConfig
from dynacloth.experiments.sweep.config import SweepConfig
from dynacloth.training.commands import DEFAULT_DEMO_EPISODES, resolve_env_id


@dataclass(frozen=True)
class RunSpec:
    """Everything a worker needs to train one run; picklable, so it can be sent to another process."""

    name: str
    """The run's folder relative to the sweep folder, e.g. ``diagonal-fold/ddpg-her/p8/s0``."""
    run_dir: Path
    """Absolute run directory (on a cluster: a path every node sees)."""
    task: str
    """The task as the sweep file names it."""
    env_id: str
    env_kwargs: dict[str, Any]
    config: DDPGConfig
    demos: Path | None = None
    """Demonstration file for a demo method; None: record demo_episodes of them when the run starts."""
    demo_episodes: int = DEFAULT_DEMO_EPISODES
    """Demonstrations a demo method's run records when it has no file (``demos``)."""
    max_seconds: float | None = None
    """Wall-time budget over all invocations together; None: no limit."""
    register: tuple[str, ...] = ()
    """Modules (``module`` or ``module:function``) to import in the worker before the run."""
    point: dict[str, Any] = field(default_factory=dict)
    """The grid point: task, method, observed_points, seed and the [grid.set] values."""

    @property
    def num_cpus(self) -> int:
        """CPUs the run asks of a scheduler: one per env stepped side by side (n_rollout_envs in each of
        the n_collectors processes), and one more for the learner when collector processes play those
        envs beside it (overlap_collection)."""
        c = self.config
        overlapped = c.overlap_collection and c.n_cycles > 1
        return c.n_rollout_envs * c.n_collectors + (1 if overlapped else 0)

    @property
    def num_gpus(self) -> int:
        """GPUs the run asks of a scheduler: one when it is configured to train on cuda."""
        return 1 if self.config.device == "cuda" else 0


def expand_sweep(
    sweep: SweepConfig,
    out_dir: str | Path,
    epochs: int | None = None,
    max_hours_per_run: float | None = None,
) -> list[RunSpec]:
    """Every run of the sweep under ``out_dir/sweep.name``, in task, method, points, grid, seed order.

    ``epochs`` and ``max_hours_per_run`` (when given) replace the file's values. Every run's DDPGConfig is
    built here, so a bad value fails before any run starts.
    """
    sweep_dir = Path(out_dir).resolve() / sweep.name
    n_epochs = sweep.epochs if epochs is None else epochs
    hours = sweep.max_hours_per_run if max_hours_per_run is None else max_hours_per_run
    if hours is not None and not hours > 0:
        raise ValueError(f"max_hours_per_run: must be a positive number, got {hours!r}")
    max_seconds = None if hours is None else 3600.0 * hours
    grid_names = list(sweep.grid)
    specs: list[RunSpec] = []
    axes = itertools.product(
        sweep.tasks,
        sweep.methods,
        sweep.observed_points,
        itertools.product(*sweep.grid.values()),
        sweep.seeds,
    )
    for task, method, points, grid_values, seed in axes:
        grid_point = dict(zip(grid_names, grid_values, strict=True))
        values = {
            **sweep.fixed_fields(task),
            **grid_point,
            "method": method,
            "seed": seed,
            "n_epochs": n_epochs,
        }
        try:
            config = DDPGConfig(**values)
        except (TypeError, ValueError) as error:
            raise ValueError(f"run {task} {method} seed {seed} {grid_point}: {error}") from error
        env_kwargs = dict(sweep.env_kwargs)
        if points is not None:
            env_kwargs["observed_points"] = points
        name = run_name(task, method, points, grid_point, seed)
        specs.append(
            RunSpec(
                name=name,
                run_dir=sweep_dir / name,
                task=task,
                env_id=resolve_env_id(task, sweep.version),
                env_kwargs=env_kwargs,
                config=config,
                demos=sweep.demos.get(task) if config.use_demos else None,
                demo_episodes=sweep.demo_episodes,
                max_seconds=max_seconds,
                register=sweep.register,
                point={"task": task, "method": method, "observed_points": points, **grid_point, "seed": seed},
            )
        )
    names = [spec.name for spec in specs]
    duplicates = sorted({name for name in names if names.count(name) > 1})
    if duplicates:
        raise ValueError(f"grid values that differ give the same run folders {duplicates}")
    return specs


def select_runs(specs: list[RunSpec], only: list[str]) -> list[RunSpec]:
    """The runs whose grid point matches every ``FIELD=VALUE[,VALUE...]`` of ``only`` (e.g.
    ``method=ddpg-her``, ``seed=0,1``): values compare as the run folder names write them, so
    ``observed_points=8`` and ``lr=0.001`` match. An unknown field, a malformed filter or one that no run
    matches is refused."""
    fields = sorted({field for spec in specs for field in spec.point})
    selected = specs
    for text in only:
        name, sep, values = text.partition("=")
        name = name.strip()
        wanted = {value.strip() for value in values.split(",") if value.strip()}
        if not sep or not name or not wanted:
            raise ValueError(f"--only {text!r}: expected FIELD=VALUE[,VALUE...], e.g. method=ddpg-demo-her")
        if name not in fields:
            raise ValueError(f"--only {text!r}: the sweep's runs have no field {name!r}; fields: {fields}")
        selected = [spec for spec in selected if _format_value(spec.point[name]) in wanted]
        if not selected:
            raise ValueError(f"--only {text!r}: no run of the sweep matches (with the filters before it)")
    return selected


def run_name(task: str, method: str, points: int | None, grid_point: dict[str, Any], seed: int) -> str:
    """The run's folder below the sweep folder; one level per axis."""
    parts = [_slug(task), method]
    if points is not None:
        parts.append(f"p{points}")
    parts += [f"{name}-{_slug(_format_value(value))}" for name, value in grid_point.items()]
    parts.append(f"s{seed}")
    return "/".join(parts)


def _format_value(value: Any) -> str:
    if value is None:
        return "none"
    if isinstance(value, bool):
        return "true" if value else "false"
    return repr(value) if isinstance(value, float) else str(value)


def _slug(text: str) -> str:
    """One safe path segment: '/' (as in a Gymnasium id) and spaces become '-'."""
    return text.replace("/", "-").replace(" ", "-")


def use_kept_runs(specs: list[RunSpec], kept_sweep_dir: str | Path) -> list[RunSpec]:
    """Each spec, pointed at its copy under ``kept_sweep_dir`` (the same sweep's folder in the committed
    ``results/`` tree, same layout) where that copy holds all its epochs and its own run folder does not.

    A finished run whose run folder was lost with a machine is then read back from its kept files instead
    of trained again; a run still unfinished in both places trains (or resumes) in its own folder. A kept
    copy holds no checkpoint, so only finished runs can be taken from it.
    """
    from dynacloth.experiments.sweep.run import is_finished
    from dynacloth.experiments.sweep.status import read_status

    kept_root = Path(kept_sweep_dir).resolve()
    chosen = []
    for spec in specs:
        kept = dataclasses.replace(spec, run_dir=kept_root / spec.name)
        here_finished = is_finished(spec, read_status(spec.run_dir))
        chosen.append(kept if not here_finished and is_finished(kept, read_status(kept.run_dir)) else spec)
    return chosen
