"""The Ray engine on a local Ray instance: one task per run, results as they finish, failures isolated."""

from __future__ import annotations

import json

import pytest

from dynacloth.experiments.sweep.config import load_sweep
from dynacloth.experiments.sweep.engine import run_sweep
from dynacloth.experiments.sweep.plan import expand_sweep
from dynacloth.experiments.sweep.status import read_status
from dynacloth.training.logger import read_progress
from tests.experiments.sweep_files import write_sweep
from tests.toy_goal_env import ENV_ID

ray = pytest.importorskip("ray")


@pytest.fixture(scope="module")
def local_ray():
    # Workers start in this directory, so they import tests.toy_goal_env (the sweep's `register` entry).
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    yield
    ray.shutdown()


def test_a_tiny_sweep_runs_as_ray_tasks_and_a_failure_stays_in_its_run(tmp_path, local_ray):
    path = write_sweep(tmp_path, tasks=[ENV_ID, "dynacloth-test/Missing-v0"], seeds=[0, 1], epochs=1)
    specs = expand_sweep(load_sweep(path), tmp_path)
    statuses = run_sweep(specs, "ray", progress_bar=False)

    assert [status.name for status in statuses] == [
        spec.name for spec in specs
    ]  # spec order, not finish order
    finished, failed = statuses[:2], statuses[2:]
    for status in finished:
        assert status.status == "finished" and status.epochs == 1
        assert len(read_progress(tmp_path / "toy" / status.name / "progress.csv")) == 1
        params = json.loads((tmp_path / "toy" / status.name / "params.json").read_text())
        assert params["config"]["n_cycles"] == 4  # the sweep's [set] reached the worker's DDPGConfig
    for status in failed:
        assert status.status == "failed" and "NameNotFound" in status.error
        assert read_status(tmp_path / "toy" / status.name).error == status.error

    again = run_sweep(specs, "ray", progress_bar=False)  # finished runs are skipped, failed ones retried
    assert [s.skipped for s in again] == [True, True, False, False]


def test_a_run_needing_more_cpus_than_the_local_ray_has_is_refused(tmp_path, local_ray):
    path = write_sweep(tmp_path, tables={"set": {"n_rollout_envs": 3}})
    # 3 envs in the collector process and the learner beside them.
    with pytest.raises(ValueError, match="needs 4 CPUs .* but Ray has 2"):
        run_sweep(expand_sweep(load_sweep(path), tmp_path), "ray", progress_bar=False)
