"""Engines that execute a sweep's runs: one by one in this process, or one Ray task per run.

Both give every run to run_one, which turns a failing run into a ``failed`` status instead of raising, so
a failure never stops the other runs. Finished runs are skipped before anything is scheduled. Ray does
the scheduling: each run's task declares what it needs (CPUs: the envs it steps side by side; a GPU when
it trains on cuda), and results are collected as they finish.
"""

from __future__ import annotations

import importlib.util
import os
from collections.abc import Callable
from dataclasses import replace

from tqdm import tqdm

from dynacloth.experiments.sweep.plan import RunSpec
from dynacloth.experiments.sweep.run import is_finished, run_one
from dynacloth.experiments.sweep.status import FAILED, RunStatus, read_status, write_status

ENGINES: tuple[str, ...] = ("ray", "local")

RunFn = Callable[[RunSpec], RunStatus]


def ray_available() -> bool:
    return importlib.util.find_spec("ray") is not None


def choose_engine(requested: str | None) -> tuple[str, str | None]:
    """(engine, a note to print or None): ``ray`` when installed unless another engine was asked for."""
    if requested is not None:
        if requested not in ENGINES:
            raise ValueError(f"engine: must be one of {list(ENGINES)}, got {requested!r}")
        if requested == "ray" and not ray_available():
            raise ValueError("engine 'ray' needs Ray: pip install 'dynacloth[ray]' (or use --engine local)")
        return requested, None
    if ray_available():
        return "ray", None
    return "local", "Ray is not installed: running the runs one by one here (pip install 'dynacloth[ray]')"


def run_sweep(
    specs: list[RunSpec],
    engine: str,
    address: str | None = None,
    num_cpus: int | None = None,
    progress_bar: bool = True,
) -> list[RunStatus]:
    """Every spec's final RunStatus, in spec order."""
    results: dict[str, RunStatus] = {}
    todo = []
    for spec in specs:
        if _finished(spec):
            results[spec.name] = run_one(spec)  # reads the finished run back; trains nothing
        else:
            todo.append(spec)
    bar = tqdm(total=len(specs), initial=len(results), desc="runs", unit="run", disable=not progress_bar)
    failures = 0

    def collect(status: RunStatus) -> None:
        nonlocal failures
        results[status.name] = status
        failures += status.status == FAILED
        bar.set_postfix(failed=failures, last=f"{status.name}: {status.status}", refresh=False)
        bar.update()

    try:
        if engine == "local":
            for spec in todo:
                collect(run_one(spec))
        elif engine == "ray":
            _run_on_ray(todo, collect, address, num_cpus)
        else:
            raise ValueError(f"engine: must be one of {list(ENGINES)}, got {engine!r}")
    finally:
        bar.close()
    return [results[spec.name] for spec in specs]


def _finished(spec: RunSpec) -> bool:
    """Whether run_one would skip the run; False when its files cannot be read (run_one reports why)."""
    try:
        return is_finished(spec, read_status(spec.run_dir))
    except (OSError, ValueError, KeyError):
        return False


def _run_on_ray(
    specs: list[RunSpec], collect: Callable[[RunStatus], None], address: str | None, num_cpus: int | None
) -> None:
    """One Ray task per run on the cluster at ``address``, or on a local Ray of num_cpus CPUs (default: all
    of this machine's); a Ray instance this process already started is used as it is."""
    import ray

    started_here = not ray.is_initialized()
    if started_here:
        if address is not None:
            ray.init(address=address)
        else:
            ray.init(num_cpus=num_cpus or os.cpu_count() or 1, include_dashboard=False)
    pending: dict[ray.ObjectRef, RunSpec] = {}
    try:
        _check_fits(specs, ray.cluster_resources(), strict=address is None)
        task = ray.remote(run_one)
        for spec in specs:
            pending[task.options(num_cpus=spec.num_cpus, num_gpus=spec.num_gpus).remote(spec)] = spec
        while pending:
            ready, _ = ray.wait(list(pending), num_returns=1)
            for ref in ready:
                spec = pending.pop(ref)
                collect(_ray_result(ray, ref, spec))
    except KeyboardInterrupt:
        for ref in pending:
            ray.cancel(ref)
        raise
    finally:
        if started_here:
            ray.shutdown()


def _ray_result(ray, ref, spec: RunSpec) -> RunStatus:
    """The task's RunStatus; a task that died without one (worker killed, out of memory) becomes failed."""
    try:
        return ray.get(ref)
    except Exception as error:
        status = RunStatus(
            name=spec.name,
            run_dir=str(spec.run_dir),
            status=FAILED,
            epochs=0,
            n_epochs=spec.config.n_epochs,
            error=f"{type(error).__name__}: {error}",
        )
        previous = read_status(spec.run_dir)
        if previous is not None:
            status = replace(status, epochs=previous.epochs, total_wall_seconds=previous.total_wall_seconds)
        try:
            return write_status(spec.run_dir, status)
        except OSError:
            return status


def _check_fits(specs: list[RunSpec], resources: dict[str, float], strict: bool) -> None:
    """A run that asks for more than the whole cluster has would wait forever: refuse it on a local Ray
    (strict), warn on a cluster (an autoscaler may add nodes)."""
    for spec in specs:
        for kind, need in (("CPU", spec.num_cpus), ("GPU", spec.num_gpus)):
            have = resources.get(kind, 0.0)
            if need > have:
                message = (
                    f"run {spec.name} needs {need} {kind}s (n_rollout_envs x n_collectors, + 1 with "
                    f"overlap_collection; device) but Ray has {have:g}"
                )
                if strict:
                    raise ValueError(
                        message + ": lower n_rollout_envs or n_collectors, set overlap_collection=false, "
                        "give Ray more with --num-cpus, or use --engine local"
                    )
                print(f"warning: {message}; it waits until the cluster has them")
