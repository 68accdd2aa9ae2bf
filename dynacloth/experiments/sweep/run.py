"""One run of a sweep: train() with resume=True until the run has its epochs or its wall-time budget is spent.

run_one is what every engine calls, in-process or in a Ray worker. It never raises an Exception: a run that
fails comes back (and is recorded in its sweep_status.json) as status ``failed`` with its error, so one run
cannot stop the others. KeyboardInterrupt and SystemExit do propagate: an interrupted run keeps its last
checkpoint and is resumed by the next invocation.
"""

from __future__ import annotations

import dataclasses
import importlib
import json
import math
import time
import traceback
from collections.abc import Callable
from pathlib import Path

from dynacloth.experiments.sweep.plan import RunSpec
from dynacloth.experiments.sweep.status import (
    FAILED,
    FINISHED,
    RUNNING,
    STOPPED_BY_BUDGET,
    RunStatus,
    read_status,
    write_status,
)
from dynacloth.replay.episode import EpisodeBatch
from dynacloth.training.logger import PROGRESS_FILE, read_progress
from dynacloth.training.run_info import PARAMS_FILE, check_recorded_demos

SUCCESS_COLUMN = "test/success_rate"


def run_one(spec: RunSpec, clock: Callable[[], float] = time.perf_counter) -> RunStatus:
    """Train spec's run to completion, resume it, skip it when finished, or stop it when over budget.

    ``clock`` (seconds) measures the wall time charged to the run's budget.
    """
    start = clock()
    spent_before = 0.0
    try:
        previous = read_status(spec.run_dir)
        spent_before = previous.total_wall_seconds if previous is not None else 0.0
        if is_finished(spec, previous):
            return _status(spec, FINISHED, 0.0, spent_before, skipped=True)
        register_modules(spec.register)
        return _train_within_budget(spec, lambda: clock() - start, spent_before)
    except Exception as error:
        elapsed = clock() - start
        failed = _status(
            spec,
            FAILED,
            elapsed,
            spent_before + elapsed,
            error=f"{type(error).__name__}: {error}",
            traceback=traceback.format_exc(),
        )
        return write_status(spec.run_dir, failed)
    except BaseException:
        # Interrupted (Ctrl-C, a cancelled Ray task): charge the time spent to the budget, then stop.
        elapsed = clock() - start
        write_status(spec.run_dir, _status(spec, RUNNING, elapsed, spent_before + elapsed))
        raise


def is_finished(spec: RunSpec, status: RunStatus | None) -> bool:
    """A run is finished when its status file says so for at least n_epochs epochs, or, for a run
    directory without one (trained by ``dynacloth train``), when progress.csv has n_epochs rows."""
    n_epochs = spec.config.n_epochs
    if _trained_env_id(spec.run_dir) not in (None, spec.env_id):
        return False  # another task's or version's run: never taken for this one (resuming it refuses)
    if status is not None:
        return status.status == FINISHED and status.epochs >= n_epochs
    return len(progress_rows(spec.run_dir)) >= n_epochs and (spec.run_dir / PROGRESS_FILE).is_file()


def _trained_env_id(run_dir: Path) -> str | None:
    """The env id run_dir's params.json says it trained on; None without one."""
    path = run_dir / PARAMS_FILE
    if not path.is_file():
        return None
    return json.loads(path.read_text()).get("env_id")


def register_modules(entries: tuple[str, ...]) -> None:
    """Import each ``module`` and call each ``module:function``, e.g. to register a Gymnasium env."""
    import dynacloth  # noqa: F401  (registers the cloth tasks in a fresh worker process)

    for entry in entries:
        module_name, _, function_name = entry.partition(":")
        try:
            module = importlib.import_module(module_name)
        except ImportError as error:
            raise ValueError(f"register entry {entry!r}: cannot import {module_name!r} ({error})") from error
        if function_name:
            function = getattr(module, function_name, None)
            if not callable(function):
                raise ValueError(f"register entry {entry!r}: {module_name} has no function {function_name!r}")
            function()


def _train_within_budget(spec: RunSpec, elapsed: Callable[[], float], spent_before: float) -> RunStatus:
    """train() in one call without a budget; with one, in one-epoch calls (train() may be given a larger
    n_epochs on every resume) until the run is done or the budget is spent. No epoch starts after the
    budget is spent, so a run overruns its budget by at most one epoch."""
    from dynacloth.training.checkpoint import CHECKPOINT_FILE
    from dynacloth.training.train import train

    n_epochs = spec.config.n_epochs
    done = len(progress_rows(spec.run_dir))
    write_status(spec.run_dir, _status(spec, RUNNING, elapsed(), spent_before + elapsed(), epochs=done))
    demos = None
    if spec.config.use_demos and spec.demos is None:
        check_recorded_demos(spec.run_dir, spec.demo_episodes)
    if spec.config.use_demos and not (spec.run_dir / CHECKPOINT_FILE).exists():
        demos = spec.demos or recorded_demos(spec)
    while True:
        if spec.max_seconds is not None and spent_before + elapsed() >= spec.max_seconds and done < n_epochs:
            stopped = _status(spec, STOPPED_BY_BUDGET, elapsed(), spent_before + elapsed(), epochs=done)
            return write_status(spec.run_dir, stopped)
        target = n_epochs if spec.max_seconds is None else min(n_epochs, done + 1)
        result = train(
            spec.env_id,
            dataclasses.replace(spec.config, n_epochs=target),
            spec.run_dir,
            env_kwargs=spec.env_kwargs,
            demos=demos,
            resume=True,
            progress_bar=False,
        )
        # After any train() call progress.csv holds exactly the checkpointed epochs, so each call adds one.
        if len(result.progress) <= done and len(result.progress) < n_epochs:
            raise RuntimeError(f"train() stopped at {len(result.progress)} of {target} epochs")
        done, demos = len(result.progress), None
        state = FINISHED if done >= n_epochs else RUNNING
        status = write_status(
            spec.run_dir, _status(spec, state, elapsed(), spent_before + elapsed(), epochs=done)
        )
        if state == FINISHED:
            return status


def recorded_demos(spec: RunSpec) -> EpisodeBatch | Path:
    """The demonstrations a demo run without a file records: the same default as `dynacloth train`,
    recorded per run seed. They are saved in the run folder before training starts, with what they were
    recorded for, so that a run stopped before its first checkpoint (recording 100 demonstrations of a
    dynamic task takes over an hour) reads them back instead of recording them again."""
    from dynacloth.replay.demos import load_demos, read_demo_metadata, save_demos
    from dynacloth.training.commands import default_demos
    from dynacloth.training.train import DEMOS_FILE

    path = spec.run_dir / DEMOS_FILE
    recorded_for = {
        "env_id": spec.env_id,
        "env_kwargs": spec.env_kwargs,
        "seed": spec.config.seed,
        "n_episodes": spec.demo_episodes,
    }
    if path.is_file():
        try:
            if read_demo_metadata(path).get("recorded_for") == recorded_for:
                return load_demos(path)
        except ValueError:
            pass  # a file cut short or from elsewhere: record afresh
    demos = default_demos(spec.env_id, spec.env_kwargs, spec.config.seed, spec.demo_episodes)
    if isinstance(demos, EpisodeBatch):
        save_demos(path, demos, metadata={"recorded_for": recorded_for})
    return demos


def _status(
    spec: RunSpec,
    state: str,
    wall: float,
    total_wall: float,
    epochs: int | None = None,
    skipped: bool = False,
    error: str | None = None,
    traceback: str | None = None,
) -> RunStatus:
    """A RunStatus with epochs and success figures read from the run's progress.csv."""
    rows = progress_rows(spec.run_dir)
    success = [row[SUCCESS_COLUMN] for row in rows if not math.isnan(row.get(SUCCESS_COLUMN, math.nan))]
    return RunStatus(
        name=spec.name,
        run_dir=str(spec.run_dir),
        status=state,
        epochs=len(rows) if epochs is None else epochs,
        n_epochs=spec.config.n_epochs,
        final_success=success[-1] if success else None,
        best_success=max(success) if success else None,
        wall_seconds=wall,
        total_wall_seconds=total_wall,
        error=error,
        traceback=traceback,
        skipped=skipped,
    )


def progress_rows(run_dir: Path) -> list[dict[str, float]]:
    """The run's progress.csv rows, none when it has no progress.csv yet."""
    path = run_dir / PROGRESS_FILE
    return read_progress(path) if path.is_file() else []
