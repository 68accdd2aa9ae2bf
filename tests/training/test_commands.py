import argparse
import json
import sys
import types

import pytest

from dynacloth.training import commands
from dynacloth.training.logger import read_progress
from tests.toy_goal_env import record_demos, register_toy_env, tiny_config

ENV_ID = register_toy_env()


def parse(argv):
    parser = argparse.ArgumentParser(prog="dynacloth")
    subparsers = parser.add_subparsers(dest="command", required=True)
    commands.add_train_parser(subparsers)
    commands.add_evaluate_parser(subparsers)
    return parser.parse_args(argv)


def run(argv):
    args = parse(argv)
    return args.func(args)


@pytest.fixture
def small_runs(monkeypatch):
    """Shrink the CLI's paper-sized config, so that a command-line run takes a second."""
    paper_config = commands.config_from_args

    def tiny(args):
        config = paper_config(args)
        return tiny_config(**{**config.to_dict(), **SMALL, "torch_threads": 1})

    monkeypatch.setattr(commands, "config_from_args", tiny)


SMALL = {"hidden_layers": 2, "hidden_units": 64, "batch_size": 256, "demo_batch_size": 32, "n_cycles": 2}


def test_parsers_and_their_defaults():
    args = parse(["train", "--task", "diagonal-fold", "--out", "runs/x"])
    assert (args.method, args.seed, args.epochs, args.n_rollout_envs) == ("ddpg-demo-her", 0, 50, 1)
    assert args.demos is None and args.observed_points is None and not args.resume
    args = parse(["evaluate", "runs/x", "--episodes", "7", "--video", "v.mp4"])
    assert (args.episodes, str(args.video), args.policy, args.frame_every) == (7, "v.mp4", "best", 2)
    with pytest.raises(SystemExit):
        parse(["train", "--task", "x", "--out", "y", "--method", "ppo"])


def test_task_names_go_through_the_env_registry():
    from dynacloth.envs import task_entry

    assert commands.resolve_env_id("diagonal-fold") == task_entry("diagonal-fold").env_id
    assert commands.resolve_env_id("dynacloth/DiagonalFold-v0") == "dynacloth/DiagonalFold-v0"
    assert commands.resolve_env_id(ENV_ID) == ENV_ID  # another registered Gymnasium id, as it is


@pytest.mark.parametrize("task", ["napkin", "dynacloth/DiagnalFold-v1", "some-ns/Unregistered-v0"])
def test_unknown_tasks_get_the_registry_message(task, tmp_path, capsys):
    from dynacloth.envs import task_entry

    with pytest.raises(ValueError) as expected:
        task_entry(task)
    argv = ["train", "--task", task, "--method", "ddpg-her", "--out", str(tmp_path / "r"), "--no-progress"]
    assert run(argv) == 2
    assert capsys.readouterr().err == f"dynacloth train: error: {expected.value}\n"
    assert str(expected.value).startswith(f"unknown task {task!r}; known tasks: ")


def test_train_then_evaluate_from_the_command_line(tmp_path, small_runs, capsys):
    out = tmp_path / "run"

    def train_argv(epochs: int) -> list[str]:
        return [
            "train",
            "--task",
            ENV_ID,
            "--method",
            "ddpg-her",
            "--epochs",
            str(epochs),
            "--out",
            str(out),
            "--no-progress",
        ]

    assert run(train_argv(1)) == 0
    assert run([*train_argv(2), "--resume"]) == 0
    assert [row["epoch"] for row in read_progress(out / "progress.csv")] == [0, 1]
    assert run(["evaluate", str(out), "--episodes", "5"]) == 0
    printed = capsys.readouterr()
    assert "95% CI" in printed.out and "evaluating" in printed.err and "5/5" in printed.err
    assert run(["evaluate", str(out), "--episodes", "5", "--no-progress"]) == 0
    assert "evaluating" not in capsys.readouterr().err
    assert run(train_argv(2)) == 2
    assert "resume" in capsys.readouterr().err
    assert run(["evaluate", str(tmp_path / "nothing"), "--episodes", "5"]) == 2
    assert f"no such run folder: {tmp_path / 'nothing'}" in capsys.readouterr().err


def test_demo_methods_without_demos_explain_what_to_pass(tmp_path, small_runs, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "dynacloth.demos", types.ModuleType("dynacloth.demos"))
    argv = [
        "train",
        "--task",
        ENV_ID,
        "--method",
        "ddpg-demo-her",
        "--epochs",
        "1",
        "--out",
        str(tmp_path / "r"),
    ]
    assert run([*argv, "--no-progress"]) == 2
    assert "--demos" in capsys.readouterr().err


def test_demo_file_from_the_command_line(tmp_path, small_runs):
    from dynacloth.replay.demos import save_demos

    demos = save_demos(tmp_path / "demos.npz", record_demos(n_episodes=3, seed=0))
    argv = ["train", "--task", ENV_ID, "--method", "ddpg-demo", "--epochs", "1", "--out", str(tmp_path / "r")]
    assert run([*argv, "--demos", str(demos), "--no-progress"]) == 0
    assert (
        run(
            [
                "train",
                "--task",
                ENV_ID,
                "--method",
                "ddpg",
                "--out",
                str(tmp_path / "s"),
                "--demos",
                str(demos),
            ]
        )
        == 2
    )


def test_recorded_default_demos_are_used_when_the_demonstrators_provide_them(
    tmp_path, small_runs, monkeypatch, capsys
):
    calls = []

    def record_default_demos(env_id, env_kwargs, n_episodes, seed):
        calls.append((env_id, env_kwargs, n_episodes, seed))
        return record_demos(n_episodes=n_episodes, seed=seed)

    fake = types.ModuleType("dynacloth.demos")
    fake.record_default_demos = record_default_demos
    monkeypatch.setitem(sys.modules, "dynacloth.demos", fake)
    argv = ["train", "--task", ENV_ID, "--method", "ddpg-demo-her", "--epochs", "1", "--seed", "3"]
    assert run([*argv, "--out", str(tmp_path / "r"), "--no-progress"]) == 0
    assert calls == [(ENV_ID, {}, 20, 3)]
    assert run([*argv, "--out", str(tmp_path / "more"), "--no-progress", "--demo-episodes", "7"]) == 0
    assert calls[1:] == [(ENV_ID, {}, 7, 3)]
    params = json.loads((tmp_path / "more" / "params.json").read_text())
    assert params["demo_episodes"] == 7
    # A resume trains on the run's own demonstrations: asking it for another number is refused.
    resume = [*argv, "--out", str(tmp_path / "more"), "--no-progress", "--resume", "--epochs", "2"]
    assert run([*resume, "--demo-episodes", "8"]) == 2
    assert "it recorded 7 demonstrations, not 8" in capsys.readouterr().err
    assert len(read_progress(tmp_path / "more" / "progress.csv")) == 1


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--demo-episodes", "0"], "demo_episodes: must be an integer >= 1, got 0"),
        (["--demo-episodes", "5", "--method", "ddpg-her"], "method ddpg-her uses no demonstrations"),
        (["--demo-episodes", "5", "--demos", "d.npz"], "--demo-episodes records demonstrations"),
    ],
)
def test_a_demonstration_count_that_cannot_be_recorded_is_refused(tmp_path, capsys, extra, message):
    argv = ["train", "--task", ENV_ID, "--epochs", "1", "--out", str(tmp_path / "r"), *extra]
    assert run(argv) == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "r").exists()


def test_set_overrides_reach_the_config_and_bad_ones_are_refused(tmp_path, capsys):
    argv = ["train", "--task", "t", "--out", "r", "--seed", "3", "--set", "batch_size=256", "seed=4"]
    config = commands.config_from_args(parse([*argv, "--set", "polyak=0.9"]))
    assert (config.batch_size, config.seed, config.polyak) == (256, 4, 0.9)  # --set wins; --sets add up
    assert run(["train", "--task", ENV_ID, "--out", str(tmp_path / "r"), "--set", "gamma=2"]) == 2
    assert "DDPGConfig.gamma must be in (0, 1)" in capsys.readouterr().err
    assert not (tmp_path / "r" / "checkpoint.pt").exists()


def test_the_warp_backend_turns_overlapped_collection_off_unless_set():
    argv = ["train", "--task", "t", "--out", "r"]
    assert commands.config_from_args(parse(argv)).backend == "cpu"
    config = commands.config_from_args(parse([*argv, "--backend", "warp", "--n-rollout-envs", "64"]))
    assert (config.backend, config.overlap_collection, config.n_rollout_envs) == ("warp", False, 64)
    with pytest.raises(ValueError, match="overlap_collection must be False with backend='warp'"):
        commands.config_from_args(parse([*argv, "--backend", "warp", "--set", "overlap_collection=true"]))
    with pytest.raises(SystemExit):
        parse([*argv, "--backend", "jax"])
