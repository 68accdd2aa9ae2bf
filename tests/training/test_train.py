import importlib.util
import json
import math

import numpy as np
import pytest
import torch

from dynacloth.replay.demos import load_demos
from dynacloth.training.checkpoint import load_torch_file
from dynacloth.training.logger import PROGRESS_COLUMNS, read_progress
from dynacloth.training.train import train
from tests.toy_goal_env import record_demos, register_toy_env, tiny_config

ENV_ID = register_toy_env()


@pytest.fixture(scope="module")
def demos():
    return record_demos(n_episodes=5, seed=0)


def test_a_run_directory_holds_everything(tmp_path, demos):
    config = tiny_config(method="ddpg-demo-her", n_epochs=2)
    result = train(ENV_ID, config, tmp_path, env_kwargs={"step_size": 0.2}, demos=demos, progress_bar=False)

    params = json.loads((tmp_path / "params.json").read_text())
    assert params["config"] == config.to_dict()
    assert (params["env_id"], params["env_kwargs"]) == (ENV_ID, {"step_size": 0.2})
    assert set(params["versions"]) == {"python", "torch", "numpy", "mujoco", "gymnasium", "dynacloth"}
    assert params["versions"]["numpy"] == np.__version__
    # In-memory demonstrations are recorded as the run folder's copy and their count, not a repr.
    assert (params["demos"], params["demos_file"], params["demo_episodes"]) == (None, "demos.npz", 5)
    assert params["torch_num_threads"] == torch.get_num_threads() and params["resumes"] == []
    assert params["precision"] in ("bf16", "fp32")  # what auto resolved to on this machine

    rows = read_progress(tmp_path / "progress.csv")
    assert rows == result.progress
    assert [row["epoch"] for row in rows] == [0, 1]
    assert set(rows[0]) == set(PROGRESS_COLUMNS)
    assert rows[1]["total/env_steps"] == 2 * 10 * 2 * 20
    assert rows[1]["total/episodes"] == 2 * 10 * 2
    for row in rows:
        assert 0.0 <= row["losses/q_filter_pass_rate"] <= 1.0
        assert row["losses/bc"] >= 0.0 and math.isfinite(row["losses/critic"])
        assert 0.0 <= row["test/success_rate"] <= 1.0 and row["time/epoch_s"] > 0 and row["time/cpu_s"] > 0
    assert result.best_success_rate == max(row["test/success_rate"] for row in rows)

    checkpoint = load_torch_file(tmp_path / "checkpoint.pt")
    assert checkpoint["epoch"] == 2
    assert checkpoint["buffer"]["size"] == 40
    for name in ("best_policy.pt", "last_policy.pt"):
        assert load_torch_file(tmp_path / name)["policy"].keys() == {"actor", "obs_norm", "goal_norm"}
    assert not list(tmp_path.glob("*.tmp"))
    np.testing.assert_array_equal(load_demos(tmp_path / "demos.npz").action, demos.action)
    if importlib.util.find_spec("tensorboard") is not None:
        assert list((tmp_path / "tensorboard").glob("events.out.tfevents.*"))


def test_no_demo_method_logs_nan_bc_columns(tmp_path):
    rows = train(ENV_ID, tiny_config(method="ddpg", n_cycles=2), tmp_path, progress_bar=False).progress
    assert math.isnan(rows[0]["losses/bc"]) and math.isnan(rows[0]["losses/q_filter_pass_rate"])
    assert "nan" in (tmp_path / "progress.csv").read_text()


def comparable(rows):
    return [{k: v for k, v in row.items() if not k.startswith("time/")} for row in rows]


SCHEDULES = {
    "serial": {"overlap_collection": False},
    "overlapped": {"overlap_collection": True},
    "two collectors": {"overlap_collection": True, "n_collectors": 2},
}


@pytest.mark.parametrize("schedule", SCHEDULES.values(), ids=SCHEDULES.keys())
def test_resume_reproduces_an_uninterrupted_run(tmp_path, demos, schedule):
    full = train(
        ENV_ID,
        tiny_config(method="ddpg-demo-her", n_epochs=3, **schedule),
        tmp_path / "full",
        demos=demos,
        progress_bar=False,
    )
    train(
        ENV_ID,
        tiny_config(method="ddpg-demo-her", n_epochs=1, **schedule),
        tmp_path / "split",
        demos=demos,
        progress_bar=False,
    )
    # A killed run may have logged an epoch its checkpoint does not hold: resume must drop that row.
    with open(tmp_path / "split" / "progress.csv", "a") as handle:
        handle.write("1," + ",".join(["0.5"] * (len(PROGRESS_COLUMNS) - 1)) + "\n")
    resumed = train(
        ENV_ID,
        tiny_config(method="ddpg-demo-her", n_epochs=3, **schedule),
        tmp_path / "split",
        resume=True,
        progress_bar=False,
    )

    assert comparable(resumed.progress) == comparable(full.progress)
    a = load_torch_file(tmp_path / "full" / "checkpoint.pt")
    b = load_torch_file(tmp_path / "split" / "checkpoint.pt")
    for part in ("actor", "critic", "actor_target", "critic_target", "obs_norm", "goal_norm"):
        for key, value in a["agent"][part].items():
            assert torch.equal(value, b["agent"][part][key]), (part, key)
    for key, value in a["buffer"]["arrays"].items():
        assert torch.equal(value, b["buffer"]["arrays"][key]), key
    assert a["numpy_rngs"] == b["numpy_rngs"]


def same_weights(a, b, parts=("actor", "critic", "actor_target", "critic_target", "obs_norm", "goal_norm")):
    for part in parts:
        for key, value in a[part].items():
            assert torch.equal(value, b[part][key]), (part, key)


def test_tests_overlapping_the_next_epoch_score_as_tests_played_in_line(tmp_path, demos):
    runs = {}
    for overlap_test in (False, True):
        config = tiny_config(method="ddpg-demo-her", n_epochs=3, n_cycles=4, overlap_test=overlap_test)
        runs[overlap_test] = train(
            ENV_ID, config, tmp_path / str(overlap_test), demos=demos, progress_bar=False
        )
    in_line, overlapped = runs[False], runs[True]
    assert comparable(overlapped.progress) == comparable(in_line.progress)
    assert [row["epoch"] for row in overlapped.progress] == [0, 1, 2]
    assert all(row["time/test_s"] > 0 for row in overlapped.progress)
    assert overlapped.best_success_rate == in_line.best_success_rate
    for name in ("best_policy.pt", "last_policy.pt", "checkpoint.pt"):
        a, b = (load_torch_file(run.run_dir / name) for run in (in_line, overlapped))
        if name == "checkpoint.pt":
            same_weights(a["agent"], b["agent"])
            assert a["untested_row"] is b["untested_row"] is None  # the last test is recorded
        else:
            assert (a["epoch"], a["test_success_rate"]) == (b["epoch"], b["test_success_rate"])
            same_weights(a["policy"], b["policy"], parts=("actor", "obs_norm", "goal_norm"))


def test_a_run_killed_while_its_test_overlapped_the_next_epoch_resumes_exactly(tmp_path, demos, monkeypatch):
    from dynacloth.training.loop import Trainer

    def config(epochs):
        return tiny_config(method="ddpg-demo-her", n_epochs=epochs, n_cycles=4, overlap_test=True)

    full = train(ENV_ID, config(3), tmp_path / "full", demos=demos, progress_bar=False)

    def killed(self):
        raise KeyboardInterrupt  # as if the run were killed before epoch 0's test came back

    monkeypatch.setattr(Trainer, "finish_test", killed)
    with pytest.raises(KeyboardInterrupt):
        train(ENV_ID, config(3), tmp_path / "split", demos=demos, progress_bar=False)
    monkeypatch.undo()
    assert read_progress(tmp_path / "split" / "progress.csv") == []
    assert load_torch_file(tmp_path / "split" / "checkpoint.pt")["untested_row"]["epoch"] == 0

    resumed = train(ENV_ID, config(3), tmp_path / "split", resume=True, progress_bar=False)
    assert comparable(resumed.progress) == comparable(full.progress)
    same_weights(
        load_torch_file(tmp_path / "full" / "checkpoint.pt")["agent"],
        load_torch_file(tmp_path / "split" / "checkpoint.pt")["agent"],
    )
    best = [load_torch_file(path / "best_policy.pt") for path in (tmp_path / "full", tmp_path / "split")]
    assert best[0]["epoch"] == best[1]["epoch"]


def test_a_resume_keeps_params_json_and_records_itself(tmp_path, demos):
    train(ENV_ID, tiny_config(method="ddpg-demo", n_cycles=1), tmp_path, demos=demos, progress_bar=False)
    started = json.loads((tmp_path / "params.json").read_text())
    resumed_config = tiny_config(method="ddpg-demo", n_cycles=1, n_epochs=3, torch_threads=2)
    threads = torch.get_num_threads()
    try:
        train(ENV_ID, resumed_config, tmp_path, resume=True, progress_bar=False)
        # A resume with nothing left to do records nothing.
        train(ENV_ID, resumed_config, tmp_path, resume=True, progress_bar=False)
    finally:
        torch.set_num_threads(threads)
    params = json.loads((tmp_path / "params.json").read_text())
    assert {k: v for k, v in params.items() if k != "resumes"} == {
        k: v for k, v in started.items() if k != "resumes"
    }
    assert params["config"]["torch_threads"] == 1 and params["config"]["n_epochs"] == 1
    [entry] = params["resumes"]
    assert entry["from_epoch"] == 1 and (entry["n_epochs"], entry["torch_threads"]) == (3, 2)
    assert entry["torch_num_threads"] == 2 and set(entry) >= {"time", "device", "versions", "precision"}
    # A resume that changes more than RESUME_MAY_CHANGE is still refused, against the run's start.
    changed = tiny_config(method="ddpg-demo", n_cycles=1, n_epochs=4, batch_size=64)
    with pytest.raises(ValueError, match=r"\['batch_size'\]"):
        train(ENV_ID, changed, tmp_path, resume=True, progress_bar=False)
    assert len(read_progress(tmp_path / "progress.csv")) == 3


def test_demos_from_a_file_record_their_source(tmp_path, demos):
    from dynacloth.replay.demos import save_demos

    path = save_demos(tmp_path / "given.npz", demos)
    train(ENV_ID, tiny_config(method="ddpg-demo", n_cycles=1), tmp_path / "r", demos=path, progress_bar=False)
    params = json.loads((tmp_path / "r" / "params.json").read_text())
    assert params["demos"] == str(path.resolve())
    assert (params["demos_file"], params["demo_episodes"]) == ("demos.npz", 5)


def test_existing_runs_are_not_overwritten_and_mismatched_resumes_are_refused(tmp_path):
    train(ENV_ID, tiny_config(n_cycles=1), tmp_path, progress_bar=False)
    with pytest.raises(FileExistsError, match="resume"):
        train(ENV_ID, tiny_config(n_cycles=1), tmp_path, progress_bar=False)
    with pytest.raises(ValueError, match=r"\['actor_lr'\]"):
        train(ENV_ID, tiny_config(n_cycles=1, actor_lr=0.1), tmp_path, resume=True, progress_bar=False)
    with pytest.raises(ValueError, match="trained on"):
        train(
            ENV_ID,
            tiny_config(n_cycles=1),
            tmp_path,
            env_kwargs={"step_size": 0.1},
            resume=True,
            progress_bar=False,
        )
    # Resuming a run that already has its epochs does nothing more.
    assert (
        len(train(ENV_ID, tiny_config(n_cycles=1), tmp_path, resume=True, progress_bar=False).progress) == 1
    )


def test_demo_problems_are_reported(tmp_path, demos):
    with pytest.raises(ValueError, match="needs demonstrations"):
        train(ENV_ID, tiny_config(method="ddpg-demo"), tmp_path / "a", progress_bar=False)
    with pytest.raises(ValueError, match="uses no demonstrations"):
        train(ENV_ID, tiny_config(method="ddpg-her"), tmp_path / "b", demos=demos, progress_bar=False)
    short = demos._replace(**{k: v[:, :-1] for k, v in demos._asdict().items()})
    with pytest.raises(ValueError, match="T=19"):
        train(ENV_ID, tiny_config(method="ddpg-demo"), tmp_path / "c", demos=short, progress_bar=False)


def test_missing_tensorboard_warns_and_still_writes_progress(tmp_path, monkeypatch):
    import builtins

    real_import = builtins.__import__

    def no_tensorboard(name, *args, **kwargs):
        if name == "torch.utils.tensorboard":
            raise ImportError("No module named 'tensorboard'")
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_tensorboard)
    with pytest.warns(UserWarning, match="tensorboard package is not installed"):
        train(ENV_ID, tiny_config(n_cycles=1), tmp_path, progress_bar=False)
    assert len(read_progress(tmp_path / "progress.csv")) == 1
    assert not (tmp_path / "tensorboard").exists()


def test_diverged_training_episodes_are_not_stored():
    import gymnasium as gym

    from dynacloth.training.train import build_trainer
    from tests.training.test_rollout import DivergesAt

    envs = [gym.make(ENV_ID), DivergesAt(gym.make(ENV_ID), at=2)]
    trainer = build_trainer(tiny_config(n_cycles=2), envs, demos=None)
    with pytest.warns(UserWarning, match="diverged"):
        episodes = trainer.collect(0)
    assert episodes.n_episodes == 2 and trainer.buffer.n_episodes == 1
    with pytest.warns(UserWarning, match="diverged"):
        metrics = trainer.run_epoch(0)  # training goes on; the lost episodes count as failures
    assert metrics["train/success_rate"] <= 0.5


def test_the_progress_bar_moves_every_cycle_and_keeps_the_test_success():
    import io

    from dynacloth.training.progress import TrainingProgress

    out = io.StringIO()
    config = tiny_config(n_epochs=3, n_cycles=4, n_rollout_envs=2, n_batches=5)
    progress = TrainingProgress(config, start_epoch=1, best=0.25, file=out, mininterval=0)
    assert progress.bar.n == 4 and progress.bar.total == 12  # a resumed run starts at its epoch
    progress.cycle_done(epoch=1, cycle=0)
    assert progress.bar.n == 5
    last = out.getvalue().split("\r")[-1]
    assert "5/12" in last and "epoch=2/3" in last and "cycle=1/4" in last
    assert "episodes=10" in last and "updates=25" in last and "best=0.25" in last
    for cycle in range(1, 4):
        progress.cycle_done(epoch=1, cycle=cycle)
    assert "cycle=testing" in out.getvalue().split("\r")[-1]
    progress.epoch_done(epoch=1, success=0.5, best=0.5)
    last = out.getvalue().split("\r")[-1]
    assert "epoch=3/3" in last and "cycle=0/4" in last and "test_success=0.50" in last and "best=0.50" in last
    for cycle in range(4):
        progress.cycle_done(epoch=2, cycle=cycle)
    progress.epoch_done(epoch=2, success=0.0, best=0.5)
    last = out.getvalue().split("\r")[-1]
    assert "12/12" in last and "epoch=3/3" in last and "cycle=done" in last and "best=0.50" in last
    progress.close()


def test_train_shows_progress_per_cycle_unless_disabled(tmp_path, capsys):
    train(ENV_ID, tiny_config(n_cycles=3), tmp_path / "quiet", progress_bar=False)
    assert capsys.readouterr().err == ""
    train(ENV_ID, tiny_config(n_cycles=3), tmp_path / "shown", progress_bar=True)
    err = capsys.readouterr().err
    assert "3/3" in err and "cycle" in err and "epoch=1/1" in err and "test_success=" in err


def test_a_test_recorded_during_the_next_epoch_keeps_the_bar_where_training_is():
    import io

    from dynacloth.training.progress import TrainingProgress

    out = io.StringIO()
    progress = TrainingProgress(tiny_config(n_epochs=3, n_cycles=4), start_epoch=0, best=-math.inf, file=out)
    for cycle in range(4):
        progress.cycle_done(epoch=0, cycle=cycle)
    progress.cycle_done(epoch=1, cycle=0)
    progress.epoch_done(epoch=0, success=0.7, best=0.7)  # with overlap_test, during epoch 1
    last = out.getvalue().split("\r")[-1]
    assert "epoch=2/3" in last and "cycle=1/4" in last and "test_success=0.70" in last
    progress.close()
