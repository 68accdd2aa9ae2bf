"""Sweeps on the toy env with the local engine: skip and resume, failure isolation, budgets, the summary."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

import dynacloth.experiments.sweep.engine as sweep_engine
import dynacloth.training.train as train_module
from dynacloth.cli import main
from dynacloth.experiments.sweep.config import load_sweep
from dynacloth.experiments.sweep.engine import run_sweep
from dynacloth.experiments.sweep.plan import expand_sweep
from dynacloth.experiments.sweep.run import recorded_demos, run_one
from dynacloth.experiments.sweep.status import read_status
from dynacloth.replay.demos import load_demos, save_demos
from dynacloth.training.logger import read_progress
from dynacloth.training.run_info import current_config
from tests.experiments.sweep_files import write_sweep
from tests.toy_goal_env import ENV_ID, record_demos

REAL_TRAIN = train_module.train


def sweep_cli(path: Path, out: Path, *extra: str) -> int:
    return main(["sweep", str(path), "--engine", "local", "--out", str(out), "--no-progress", *extra])


def progress_text(run_dir: Path) -> list[str]:
    return (run_dir / "progress.csv").read_text().splitlines()


class TrainSpy:
    """Wraps train(): records each call's (run folder name, n_epochs); can stop a chosen run early."""

    def __init__(self, interrupt: str | None = None, clock: list[float] | None = None) -> None:
        self.calls: list[tuple[str, int]] = []
        self.interrupt = interrupt
        self.clock = clock

    def __call__(self, env_id, config, out_dir, **kwargs):
        self.calls.append((Path(out_dir).name, config.n_epochs))
        if self.interrupt is not None and Path(out_dir).name == self.interrupt:
            # As if the sweep were killed right after this run's first epoch was checkpointed.
            REAL_TRAIN(env_id, dataclasses.replace(config, n_epochs=1), out_dir, **kwargs)
            raise KeyboardInterrupt
        progress = Path(out_dir) / "progress.csv"
        before = len(read_progress(progress)) if progress.exists() else 0
        result = REAL_TRAIN(env_id, config, out_dir, **kwargs)
        if self.clock is not None:
            self.clock[0] += 10.0 * (len(result.progress) - before)  # every epoch "takes" 10 s
        return result


def test_an_interrupted_sweep_resumes_without_rerunning_or_duplicating(tmp_path, monkeypatch):
    path = write_sweep(tmp_path, seeds=[0, 1, 2])
    out = tmp_path / "out"
    run_dirs = [out / "toy" / "dynacloth-test-PointReach-v0" / "ddpg-her" / f"s{seed}" for seed in range(3)]

    first = TrainSpy(interrupt="s1")
    monkeypatch.setattr(train_module, "train", first)
    assert sweep_cli(path, out) == 130
    assert first.calls == [("s0", 2), ("s1", 2)]  # s2 never started
    assert read_status(run_dirs[0]).status == "finished"
    assert read_status(run_dirs[1]).status == "running" and len(progress_text(run_dirs[1])) == 1 + 1
    s0_rows, s1_first_row = progress_text(run_dirs[0]), progress_text(run_dirs[1])[1]
    s0_checkpoint = (run_dirs[0] / "checkpoint.pt").stat().st_mtime_ns

    second = TrainSpy()
    monkeypatch.setattr(train_module, "train", second)
    assert sweep_cli(path, out) == 0
    assert second.calls == [("s1", 2), ("s2", 2)]  # the finished run is not trained again
    assert progress_text(run_dirs[0]) == s0_rows
    assert (run_dirs[0] / "checkpoint.pt").stat().st_mtime_ns == s0_checkpoint
    for run_dir in run_dirs:
        assert [row["epoch"] for row in read_progress(run_dir / "progress.csv")] == [0, 1]
        assert read_status(run_dir).status == "finished"
    # The resumed run continued from its checkpoint: its first epoch's row was not recomputed.
    assert progress_text(run_dirs[1])[1] == s1_first_row

    third = TrainSpy()
    monkeypatch.setattr(train_module, "train", third)
    assert sweep_cli(path, out) == 0 and third.calls == []
    summary = json.loads((out / "toy" / "sweep_summary.json").read_text())
    assert [run["skipped"] for run in summary["runs"]] == [True, True, True]


def test_more_epochs_on_the_command_line_continue_finished_runs(tmp_path):
    path = write_sweep(tmp_path, epochs=1)
    assert sweep_cli(path, tmp_path) == 0
    assert sweep_cli(path, tmp_path, "--epochs", "2") == 0
    [spec] = expand_sweep(load_sweep(path), tmp_path)
    assert [row["epoch"] for row in read_progress(spec.run_dir / "progress.csv")] == [0, 1]
    params = json.loads((spec.run_dir / "params.json").read_text())
    # params.json keeps the configuration the run started with and records each resume.
    assert params["config"]["n_epochs"] == 1 and current_config(params)["n_epochs"] == 2
    assert current_config(params)["n_cycles"] == 4


def test_a_failing_run_is_reported_and_the_others_complete(tmp_path, capsys):
    path = write_sweep(tmp_path, tasks=[ENV_ID, "dynacloth-test/Missing-v0"], seeds=[0, 1], epochs=1)
    assert sweep_cli(path, tmp_path) == 1
    printed = capsys.readouterr().out
    summary = json.loads((tmp_path / "toy" / "sweep_summary.json").read_text())
    statuses = {run["name"]: run for run in summary["runs"]}
    assert summary["counts"] == {"finished": 2, "failed": 2}
    for seed in (0, 1):
        assert statuses[f"dynacloth-test-PointReach-v0/ddpg-her/s{seed}"]["status"] == "finished"
        failed = statuses[f"dynacloth-test-Missing-v0/ddpg-her/s{seed}"]
        assert failed["status"] == "failed" and "Missing" in failed["error"]
        assert read_status(Path(failed["run_dir"])).error == failed["error"]
        assert "Traceback" in read_status(Path(failed["run_dir"])).traceback
        assert f"{failed['run_dir']}): {failed['error']}" in printed
    assert "| dynacloth-test-PointReach-v0/ddpg-her/s0 | finished | 1/1 |" in printed


def test_a_run_that_raises_does_not_stop_the_others(tmp_path, monkeypatch):
    def train_or_fail(env_id, config, out_dir, **kwargs):
        if config.seed == 0:
            raise RuntimeError("the cloth tore")
        return REAL_TRAIN(env_id, config, out_dir, **kwargs)

    monkeypatch.setattr(train_module, "train", train_or_fail)
    specs = expand_sweep(load_sweep(write_sweep(tmp_path, seeds=[0, 1], epochs=1)), tmp_path)
    failed, finished = run_sweep(specs, "local", progress_bar=False)
    assert (failed.status, failed.error) == ("failed", "RuntimeError: the cloth tore")
    assert finished.status == "finished" and finished.epochs == 1


def test_a_spent_budget_stops_a_run_and_a_bigger_one_continues_it(tmp_path, monkeypatch):
    clock = [0.0]
    spy = TrainSpy(clock=clock)
    monkeypatch.setattr(train_module, "train", spy)
    path = write_sweep(tmp_path, epochs=3)

    def run(hours: float):
        [spec] = expand_sweep(load_sweep(path), tmp_path, max_hours_per_run=hours)
        return spec, run_one(spec, clock=lambda: clock[0])

    spec, status = run(15.0 / 3600)  # epochs end at 10 s and 20 s; none starts after 15 s
    assert (status.status, status.epochs, status.total_wall_seconds) == ("stopped by budget", 2, 20.0)
    assert spy.calls == [("s0", 1), ("s0", 2)]  # one-epoch chunks, each a resume
    assert read_status(spec.run_dir).status == "stopped by budget"

    spec, status = run(15.0 / 3600)  # the same budget: nothing left, nothing trained
    assert (status.status, status.epochs) == ("stopped by budget", 2) and len(spy.calls) == 2

    spec, status = run(40.0 / 3600)
    assert (status.status, status.epochs, status.total_wall_seconds) == ("finished", 3, 30.0)
    assert spy.calls[2:] == [("s0", 3)]
    assert [row["epoch"] for row in read_progress(spec.run_dir / "progress.csv")] == [0, 1, 2]


def test_budget_from_the_command_line(tmp_path, capsys):
    path = write_sweep(tmp_path, epochs=1)
    assert sweep_cli(path, tmp_path, "--max-hours-per-run", "1e-9") == 0
    assert "| stopped by budget | 0/1 |" in capsys.readouterr().out
    assert sweep_cli(path, tmp_path, "--max-hours-per-run", "1") == 0
    assert "| finished | 1/1 |" in capsys.readouterr().out


def test_one_epoch_chunks_train_exactly_what_one_call_does(tmp_path):
    path = write_sweep(tmp_path, epochs=2)
    [whole] = expand_sweep(load_sweep(path), tmp_path / "whole")
    [chunked] = expand_sweep(load_sweep(path), tmp_path / "chunked", max_hours_per_run=1.0)
    run_one(whole)
    run_one(chunked)

    def rows(spec):
        return [
            {k: v for k, v in row.items() if not k.startswith("time/")}
            for row in read_progress(spec.run_dir / "progress.csv")
        ]

    assert rows(chunked) == rows(whole) and len(rows(whole)) == 2


def test_demo_runs_use_the_configured_demonstration_file(tmp_path):
    save_demos(tmp_path / "demos.npz", record_demos(n_episodes=3, seed=0))
    path = write_sweep(tmp_path, methods=["ddpg-demo-her"], epochs=1, tables={"demos": {ENV_ID: "demos.npz"}})
    [status] = run_sweep(expand_sweep(load_sweep(path), tmp_path), "local", progress_bar=False)
    assert status.status == "finished"
    params = json.loads((Path(status.run_dir) / "params.json").read_text())
    assert params["demos"] == str((tmp_path / "demos.npz").resolve())


def test_demo_runs_without_a_file_record_the_default_demos(tmp_path, monkeypatch):
    calls = []

    def fake_default_demos(env_id, env_kwargs, seed, n_episodes):
        calls.append((env_id, env_kwargs, seed, n_episodes))
        return record_demos(n_episodes=n_episodes, seed=seed)

    monkeypatch.setattr("dynacloth.training.commands.default_demos", fake_default_demos)
    path = write_sweep(tmp_path, methods=["ddpg-demo"], seeds=[4], epochs=1)
    [status] = run_sweep(expand_sweep(load_sweep(path), tmp_path), "local", progress_bar=False)
    assert status.status == "finished" and calls == [(ENV_ID, {}, 4, 20)]
    # More demonstrations, a named option: the sweep's demo_episodes is what the run records.
    (tmp_path / "more").mkdir()
    path = write_sweep(tmp_path / "more", methods=["ddpg-demo"], seeds=[4], epochs=1, demo_episodes=5)
    [status] = run_sweep(expand_sweep(load_sweep(path), tmp_path / "more"), "local", progress_bar=False)
    assert status.status == "finished" and calls[1:] == [(ENV_ID, {}, 4, 5)]
    # Resumed for a longer schedule, it keeps its 5; asked for another number, it refuses.
    for n_demos, state in ((6, "failed"), (5, "finished")):
        path = write_sweep(
            tmp_path / "more", methods=["ddpg-demo"], seeds=[4], epochs=2, demo_episodes=n_demos
        )
        [status] = run_sweep(expand_sweep(load_sweep(path), tmp_path / "more"), "local", progress_bar=False)
        assert status.status == state
        if state == "failed":
            assert "it recorded 5 demonstrations, not 6" in status.error
    assert calls[2:] == [] and len(read_progress(Path(status.run_dir) / "progress.csv")) == 2


def test_demonstrations_recorded_before_a_stop_are_read_back_not_recorded_again(tmp_path, monkeypatch):
    calls = []

    def fake_default_demos(env_id, env_kwargs, seed, n_episodes):
        calls.append(n_episodes)
        return record_demos(n_episodes=n_episodes, seed=len(calls))  # each recording differs

    monkeypatch.setattr("dynacloth.training.commands.default_demos", fake_default_demos)
    path = write_sweep(tmp_path, methods=["ddpg-demo"], epochs=1, demo_episodes=4)
    [spec] = expand_sweep(load_sweep(path), tmp_path)
    spec.run_dir.mkdir(parents=True)
    first = recorded_demos(spec)  # what a run killed before its first checkpoint leaves behind
    assert calls == [4]
    [status] = run_sweep([spec], "local", progress_bar=False)
    assert status.status == "finished" and calls == [4]
    trained_on = load_demos(spec.run_dir / "demos.npz")
    np.testing.assert_array_equal(trained_on.action, first.action)
    # A file recorded for another count (or another seed, env or kwargs) is not taken: it records afresh.
    other = dataclasses.replace(spec, run_dir=tmp_path / "other", demo_episodes=3)
    other.run_dir.mkdir()
    save_demos(other.run_dir / "demos.npz", first, metadata={"recorded_for": {"n_episodes": 4}})
    assert recorded_demos(other).n_episodes == 3 and calls == [4, 3]


def test_dry_run_lists_the_runs_and_trains_nothing(tmp_path, capsys):
    path = write_sweep(tmp_path, seeds=[0, 1])
    assert sweep_cli(path, tmp_path, "--dry-run") == 0
    printed = capsys.readouterr().out
    assert (
        "| dynacloth-test-PointReach-v0/ddpg-her/s1 | dynacloth-test/PointReach-v0 | {} | 1 | 0 | new |"
        in printed
    )
    assert not (tmp_path / "toy").exists()


def test_runs_finished_in_the_kept_folder_are_read_back_not_trained_again(tmp_path, monkeypatch, capsys):
    path = write_sweep(tmp_path, seeds=[0, 1])
    assert sweep_cli(path, tmp_path / "lost") == 0
    lost = tmp_path / "lost" / "toy" / "dynacloth-test-PointReach-v0" / "ddpg-her"
    kept = tmp_path / "results" / "toy" / "dynacloth-test-PointReach-v0" / "ddpg-her"
    (kept / "s0").mkdir(parents=True)
    for name in ("params.json", "progress.csv", "best_policy.pt"):  # what scripts/keep_runs.py copies
        (kept / "s0" / name).write_bytes((lost / "s0" / name).read_bytes())

    out = tmp_path / "out"
    assert sweep_cli(path, out, "--kept", str(tmp_path / "results"), "--dry-run") == 0
    printed = capsys.readouterr().out
    assert "/ddpg-her/s0 | dynacloth-test/PointReach-v0 | {} | 1 | 0 | finished, kept |" in printed
    assert "/ddpg-her/s1 | dynacloth-test/PointReach-v0 | {} | 1 | 0 | new |" in printed

    spy = TrainSpy()
    monkeypatch.setattr(train_module, "train", spy)
    assert sweep_cli(path, out, "--kept", str(tmp_path / "results")) == 0
    assert spy.calls == [("s1", 2)]  # s0's kept copy has all its epochs
    summary = json.loads((out / "toy" / "sweep_summary.json").read_text())
    assert [
        (run["skipped"], Path(run["run_dir"]).parent.parent.parent.parent.name) for run in summary["runs"]
    ] == [
        (True, "results"),
        (False, "out"),
    ]
    assert not (out / "toy" / "dynacloth-test-PointReach-v0" / "ddpg-her" / "s0").exists()

    # Asked for more epochs than the kept copy holds, the run is trained in --out (a copy cannot resume).
    more = TrainSpy()
    monkeypatch.setattr(train_module, "train", more)
    assert sweep_cli(path, out, "--kept", str(tmp_path / "results"), "--epochs", "3") == 0
    assert more.calls == [("s0", 3), ("s1", 3)]


def test_a_kept_run_of_another_env_version_is_not_taken_for_this_one(tmp_path, capsys):
    # A study's folder can hold runs of an older version of its tasks (the same task names): a run is
    # only ever read back for the env id it trained on.
    path = write_sweep(tmp_path)
    assert sweep_cli(path, tmp_path / "lost") == 0
    lost = tmp_path / "lost" / "toy" / "dynacloth-test-PointReach-v0" / "ddpg-her" / "s0"
    kept = tmp_path / "results" / "toy" / "dynacloth-test-PointReach-v0" / "ddpg-her" / "s0"
    kept.mkdir(parents=True)
    for name in ("progress.csv", "best_policy.pt"):
        (kept / name).write_bytes((lost / name).read_bytes())
    params = json.loads((lost / "params.json").read_text())
    (kept / "params.json").write_text(json.dumps({**params, "env_id": "dynacloth-test/PointReach-v9"}))
    assert sweep_cli(path, tmp_path / "out", "--kept", str(tmp_path / "results"), "--dry-run") == 0
    assert "/ddpg-her/s0 | dynacloth-test/PointReach-v0 | {} | 1 | 0 | new |" in capsys.readouterr().out


def test_kept_must_be_another_folder_than_out(tmp_path, capsys):
    path = write_sweep(tmp_path)
    assert sweep_cli(path, tmp_path, "--kept", str(tmp_path)) == 2
    assert "--kept: must be another folder than --out" in capsys.readouterr().err


def test_a_bad_register_entry_fails_the_run_with_a_clear_error(tmp_path):
    path = write_sweep(tmp_path, epochs=1, register=["tests.no_such_module"])
    [status] = run_sweep(expand_sweep(load_sweep(path), tmp_path), "local", progress_bar=False)
    assert status.status == "failed" and "cannot import 'tests.no_such_module'" in status.error


def test_address_needs_the_ray_engine(tmp_path, capsys):
    path = write_sweep(tmp_path)
    assert sweep_cli(path, tmp_path, "--address", "127.0.0.1:6379") == 2
    assert "--address needs --engine ray" in capsys.readouterr().err


def test_the_default_engine_is_ray_when_installed_else_local_with_a_note(monkeypatch):
    monkeypatch.setattr(sweep_engine, "ray_available", lambda: False)
    engine, note = sweep_engine.choose_engine(None)
    assert engine == "local" and "Ray is not installed" in note
    with pytest.raises(ValueError, match="pip install 'dynacloth\\[ray\\]'"):
        sweep_engine.choose_engine("ray")
    monkeypatch.setattr(sweep_engine, "ray_available", lambda: True)
    assert sweep_engine.choose_engine(None) == ("ray", None)
    assert sweep_engine.choose_engine("local") == ("local", None)


def test_only_selects_runs_by_grid_point_and_refuses_what_matches_nothing(tmp_path, capsys):
    path = write_sweep(tmp_path, methods=["ddpg", "ddpg-her"], seeds=[0, 1, 2])
    assert sweep_cli(path, tmp_path, "--dry-run", "--only", "method=ddpg-her", "--only", "seed=0,2") == 0
    printed = capsys.readouterr().out
    listed = [line.split(" | ")[0].lstrip("| ") for line in printed.splitlines() if "PointReach" in line]
    assert listed == ["dynacloth-test-PointReach-v0/ddpg-her/s0", "dynacloth-test-PointReach-v0/ddpg-her/s2"]
    assert "2 runs under" in printed
    assert sweep_cli(path, tmp_path, "--dry-run", "--only", "seed=7") == 2
    assert "no run of the sweep matches" in capsys.readouterr().err
    assert sweep_cli(path, tmp_path, "--dry-run", "--only", "colour=red") == 2
    assert "no field 'colour'" in capsys.readouterr().err
    assert sweep_cli(path, tmp_path, "--dry-run", "--only", "seed") == 2
    assert "expected FIELD=VALUE" in capsys.readouterr().err
