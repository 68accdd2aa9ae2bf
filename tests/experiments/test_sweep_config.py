"""Sweep files are validated and expanded into one run per grid point and seed (nothing is trained)."""

from __future__ import annotations

from pathlib import Path

import pytest

from dynacloth.agents.config import DDPGConfig
from dynacloth.experiments.sweep.config import load_sweep
from dynacloth.experiments.sweep.plan import expand_sweep
from tests.experiments.sweep_files import write_sweep
from tests.toy_goal_env import ENV_ID

EXPERIMENTS = Path(__file__).resolve().parents[2] / "experiments"


def test_the_grid_is_every_combination_with_one_folder_level_per_axis(tmp_path):
    path = write_sweep(
        tmp_path,
        tasks=[ENV_ID, "diagonal-fold"],
        methods=["ddpg-her", "ddpg-demo-her"],
        seeds=[0, 1, 2],
        observed_points=[4, 8],
        tables={"grid.set": {"hidden_units": [16, 32], "actor_lr": [0.001, 1e-05]}},
    )
    specs = expand_sweep(load_sweep(path), tmp_path / "out")
    assert len(specs) == 2 * 2 * 2 * 2 * 2 * 3
    names = [spec.name for spec in specs]
    assert len(set(names)) == len(names)
    assert names[0] == "dynacloth-test-PointReach-v0/ddpg-her/p4/hidden_units-16/actor_lr-0.001/s0"
    assert names[-1] == "diagonal-fold/ddpg-demo-her/p8/hidden_units-32/actor_lr-1e-05/s2"
    last = specs[-1]
    assert last.run_dir == (tmp_path / "out" / "toy" / last.name).resolve()
    assert (last.env_id, last.env_kwargs) == ("dynacloth/DiagonalFold-v2", {"observed_points": 8})
    assert last.point == {
        "task": "diagonal-fold",
        "method": "ddpg-demo-her",
        "observed_points": 8,
        "hidden_units": 32,
        "actor_lr": 1e-05,
        "seed": 2,
    }


def test_set_and_grid_values_reach_each_runs_ddpg_config(tmp_path):
    path = write_sweep(
        tmp_path,
        seeds=[3],
        epochs=7,
        tables={
            "set": {"batch_size": 64, "lambda2": "none", "q_filter": False, "polyak": 1},
            "grid.set": {"hidden_layers": [1, 3]},
        },
    )
    configs = [spec.config for spec in expand_sweep(load_sweep(path), tmp_path)]
    assert [c.hidden_layers for c in configs] == [1, 3]
    for config in configs:
        assert (config.method, config.seed, config.n_epochs) == ("ddpg-her", 3, 7)
        assert (config.batch_size, config.lambda2, config.q_filter) == (64, None, False)
        assert config.polyak == 1.0 and isinstance(config.polyak, float)


def test_a_tasks_own_set_reaches_only_its_runs_over_the_shared_set(tmp_path):
    path = write_sweep(
        tmp_path,
        tasks=[ENV_ID, "diagonal-fold"],
        tables={
            "set": {"batch_size": 64, "n_collectors": 1},
            "task_set.diagonal-fold": {"n_collectors": 2, "polyak": 0.5},
        },
    )
    toy, diagonal = expand_sweep(load_sweep(path), tmp_path)
    assert (toy.config.n_collectors, toy.config.polyak, toy.config.batch_size) == (1, DDPGConfig.polyak, 64)
    assert (diagonal.config.n_collectors, diagonal.config.polyak, diagonal.config.batch_size) == (2, 0.5, 64)
    assert diagonal.name == "diagonal-fold/ddpg-her/s0"  # like [set], no folder level


def test_command_line_epochs_and_budget_replace_the_files(tmp_path):
    path = write_sweep(tmp_path, max_hours_per_run=2.0)
    [spec] = expand_sweep(load_sweep(path), tmp_path, epochs=9)
    assert (spec.config.n_epochs, spec.max_seconds) == (9, 7200.0)
    [spec] = expand_sweep(load_sweep(path), tmp_path, max_hours_per_run=0.5)
    assert (spec.config.n_epochs, spec.max_seconds) == (2, 1800.0)


def test_without_observed_points_the_env_gets_no_such_kwarg(tmp_path):
    [spec] = expand_sweep(load_sweep(write_sweep(tmp_path)), tmp_path)
    assert spec.env_kwargs == {} and "/p" not in spec.name


def test_scheduler_needs_come_from_the_config(tmp_path):
    path = write_sweep(tmp_path, tables={"set": {"n_rollout_envs": 3, "device": "cuda"}})
    [spec] = expand_sweep(load_sweep(path), tmp_path)
    assert (spec.num_cpus, spec.num_gpus) == (4, 1)  # 3 envs in the collector process, 1 learner
    path = write_sweep(tmp_path, tables={"set": {"n_rollout_envs": 3, "overlap_collection": False}})
    [spec] = expand_sweep(load_sweep(path), tmp_path)
    assert (spec.num_cpus, spec.num_gpus) == (3, 0)
    path = write_sweep(tmp_path, tables={"set": {"n_rollout_envs": 3, "n_collectors": 2}})
    [spec] = expand_sweep(load_sweep(path), tmp_path)
    assert spec.num_cpus == 7  # 3 envs in each of 2 collector processes, 1 learner


@pytest.mark.parametrize(
    ("keys", "tables", "message"),
    [
        ({"task": ["x"]}, {}, r"unknown keys \['task'\]"),
        ({}, {"grid.sett": {"seed": [1]}}, r"unknown keys \['grid.sett'\]"),
        ({}, {"set": {"hiden_units": 3}}, r"set.hiden_units: DDPGConfig has no field 'hiden_units'"),
        ({}, {"grid.set": {"batch_sise": [1, 2]}}, r"grid.set.batch_sise: DDPGConfig has no field"),
        ({}, {"set": {"hidden_units": "many"}}, r"set.hidden_units: DDPGConfig.hidden_units must be int"),
        ({}, {"set": {"gamma": 1.5}}, r"DDPGConfig.gamma must be in \(0, 1\)"),
        ({}, {"set": {"method": "ddpg"}}, r"method has its own sweep key: use methods"),
        ({}, {"grid.set": {"seed": [0, 1]}}, r"seed has its own sweep key: use seeds"),
        ({}, {"set": {"batch_size": [1, 2]}}, r"set.batch_size: must be a single value"),
        ({}, {"grid.set": {"batch_size": 64}}, r"grid.set.batch_size: must be a list"),
        ({}, {"grid.set": {"batch_size": [64, 64]}}, r"distinct values"),
        ({"methods": ["ppo"]}, {}, r"methods: \['ppo'\] are not among"),
        ({"seeds": [0, 0]}, {}, r"seeds: values must be distinct"),
        ({"seeds": []}, {}, r"seeds: must be a non-empty list"),
        ({"seeds": [-1]}, {}, r"seeds: must be non-negative integers"),
        ({"tasks": "diagonal-fold"}, {}, r"tasks: must be a list of str"),
        ({"epochs": 2.5}, {}, r"epochs: must be int"),
        ({"max_hours_per_run": 0}, {}, r"max_hours_per_run: must be a positive number"),
        ({"name": "a/b"}, {}, r"name: must be letters, digits"),
        ({"version": "v9"}, {}, r"version: must be one of \['v0', 'v1', 'v2'\], got 'v9'"),
        ({}, {"env_kwargs": {"observed_points": 4}}, r"observed_points has its own key"),
        ({}, {"demos": {"sideways-fold": "d.npz"}}, r"demos: \['sideways-fold'\] are not among tasks"),
        ({"demo_episodes": 0}, {}, r"demo_episodes: must be an integer >= 1, got 0"),
        ({"demo_episodes": 2.5}, {}, r"demo_episodes: must be int"),
        ({"demo_episodes": 100}, {}, r"demo_episodes = 100: no method uses demonstrations"),
        (
            {"demo_episodes": 100, "methods": ["ddpg-demo"]},
            {"demos": {ENV_ID: "d.npz"}},
            r"demo_episodes = 100: every task has a demos file",
        ),
        ({}, {"task_set.sideways-fold": {"polyak": 0.5}}, r"task_set: \['sideways-fold'\] are not among"),
        ({}, {f'task_set."{ENV_ID}"': {"seed": 1}}, r"seed has its own sweep key"),
        ({}, {f'task_set."{ENV_ID}"': {"gamma": 2.0}}, rf"task {ENV_ID}, method ddpg-her: DDPGConfig.gamma"),
        ({}, {f'task_set."{ENV_ID}"': {"batch_sise": 1}}, rf"task_set.{ENV_ID}.batch_sise"),
        (
            {},
            {f'task_set."{ENV_ID}"': {"polyak": 0.5}, "grid.set": {"polyak": [0.5, 0.9]}},
            r"\['polyak'\] appear in both \[task_set.\*\] and \[grid.set\]",
        ),
    ],
)
def test_bad_sweep_files_are_refused_naming_the_file_and_the_key(tmp_path, keys, tables, message):
    path = write_sweep(tmp_path, tables=tables, **keys)
    with pytest.raises(ValueError, match=message) as error:
        expand_sweep(load_sweep(path), tmp_path)
    assert str(path) in str(error.value)


def test_a_version_pins_what_the_task_names_mean(tmp_path):
    path = write_sweep(tmp_path, tasks=["sideways-fold", "place-on-table"], version="v1")
    assert [spec.env_id for spec in expand_sweep(load_sweep(path), tmp_path)] == [
        "dynacloth/SidewaysFold-v1",
        "dynacloth/PlaceOnTable-v1",
    ]
    path = write_sweep(tmp_path, tasks=["sideways-fold", "place-on-table"], version="v2")
    assert [spec.env_id for spec in expand_sweep(load_sweep(path), tmp_path)] == [
        "dynacloth/SidewaysFold-v2",
        "dynacloth/PlaceOnTable-v1",  # v2 did not change Placing
    ]


def test_unknown_task_names_are_refused_before_anything_runs(tmp_path):
    with pytest.raises(ValueError, match="unknown task 'diagonal-flod'"):
        expand_sweep(load_sweep(write_sweep(tmp_path, tasks=["diagonal-flod"])), tmp_path)


def test_invalid_toml_and_missing_files_are_reported(tmp_path):
    (tmp_path / "bad.toml").write_text("tasks = [\n")
    with pytest.raises(ValueError, match="not valid TOML"):
        load_sweep(tmp_path / "bad.toml")
    with pytest.raises(FileNotFoundError, match="nothere.toml"):
        load_sweep(tmp_path / "nothere.toml")


def test_demo_paths_are_relative_to_the_sweep_file(tmp_path):
    path = write_sweep(
        tmp_path, methods=["ddpg-her", "ddpg-demo-her"], tables={"demos": {ENV_ID: "d/demos.npz"}}
    )
    her, demo_her = expand_sweep(load_sweep(path), tmp_path)
    assert her.demos is None and demo_her.demos == tmp_path / "d" / "demos.npz"


@pytest.mark.parametrize(
    ("file", "runs", "methods", "points", "versions"),
    [
        ("ablation.toml", 36, {"ddpg", "ddpg-her", "ddpg-demo", "ddpg-demo-her"}, {8}, {"v1"}),
        ("observation.toml", 18, {"ddpg-demo-her"}, {4, 12}, {"v1"}),
        ("ablation-v2.toml", 24, {"ddpg", "ddpg-her", "ddpg-demo", "ddpg-demo-her"}, {8}, {"v2"}),
        ("observation-v2.toml", 12, {"ddpg-demo-her"}, {4, 12}, {"v2"}),
        ("exploration-v2.toml", 6, {"ddpg-demo-her"}, {8}, {"v2"}),
        ("grip-v2.toml", 3, {"ddpg-demo-her"}, {8}, {"v2"}),
        ("demos-v2.toml", 6, {"ddpg-demo-her"}, {8}, {"v2"}),
        ("smoke.toml", 2, {"ddpg-her", "ddpg-demo-her"}, {8}, {"v2"}),
    ],
)
def test_the_shipped_studies_expand_as_described(tmp_path, file, runs, methods, points, versions):
    sweep = load_sweep(EXPERIMENTS / file)
    specs = expand_sweep(sweep, tmp_path)
    assert len(specs) == runs
    assert {spec.env_id.rsplit("-", 1)[1] for spec in specs} == versions
    assert {spec.config.method for spec in specs} == methods
    assert {spec.env_kwargs["observed_points"] for spec in specs} == points
    assert {spec.config.n_epochs for spec in specs} == ({1} if file == "smoke.toml" else {50})
    collectors = {(spec.task, spec.config.n_collectors) for spec in specs}
    assert collectors == {(task, 2 if task == "place-on-table" else 1) for task in sweep.tasks}
    assert {spec.config.random_eps for spec in specs} == ({0.0} if file == "exploration-v2.toml" else {0.1})
    assert {spec.config.penalise_grip for spec in specs} == {file != "grip-v2.toml"}
    assert {spec.demo_episodes for spec in specs} == {100 if file == "demos-v2.toml" else 20}
