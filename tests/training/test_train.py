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

    rows = read_progress(tmp_path / "progress.csv")
    assert rows == result.progress
    assert [row["epoch"] for row in rows] == [0, 1]
    assert set(rows[0]) == set(PROGRESS_COLUMNS)
    assert rows[1]["total/env_steps"] == 2 * 10 * 2 * 20
    assert rows[1]["total/episodes"] == 2 * 10 * 2
    for row in rows:
        assert 0.0 <= row["losses/q_filter_pass_rate"] <= 1.0
        assert row["losses/bc"] >= 0.0 and math.isfinite(row["losses/critic"])
        assert 0.0 <= row["test/success_rate"] <= 1.0 and row["time/epoch_s"] > 0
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
    return [{k: v for k, v in row.items() if k != "time/epoch_s"} for row in rows]


def test_resume_reproduces_an_uninterrupted_run(tmp_path, demos):
    full = train(
        ENV_ID,
        tiny_config(method="ddpg-demo-her", n_epochs=3),
        tmp_path / "full",
        demos=demos,
        progress_bar=False,
    )
    train(
        ENV_ID,
        tiny_config(method="ddpg-demo-her", n_epochs=1),
        tmp_path / "split",
        demos=demos,
        progress_bar=False,
    )
    # A killed run may have logged an epoch its checkpoint does not hold: resume must drop that row.
    with open(tmp_path / "split" / "progress.csv", "a") as handle:
        handle.write("1," + ",".join(["0.5"] * (len(PROGRESS_COLUMNS) - 1)) + "\n")
    resumed = train(
        ENV_ID,
        tiny_config(method="ddpg-demo-her", n_epochs=3),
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
