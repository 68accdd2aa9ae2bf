"""``dynacloth demos record`` and ``demos info`` on one or two Diagonal Folding episodes (~2 s each)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import dynacloth
from dynacloth.cli import main
from dynacloth.demos import dataset_commands
from dynacloth.replay.demos import load_demos, read_demo_metadata


def test_record_writes_demonstrations_and_metadata(tmp_path, capsys) -> None:
    path = tmp_path / "demos" / "diagonal.npz"
    argv = ["demos", "record", "--task", "diagonal-fold", "--episodes", "2", "--seed", "3"]
    assert main([*argv, "--out", str(path), "--no-progress"]) == 0
    out = capsys.readouterr().out
    assert "kept 2 successful episodes of" in out and "train with: dynacloth train" in out
    batch = load_demos(path)
    assert batch.obs.shape == (2, 201, 55) and batch.action.shape == (2, 200, 4)
    assert np.all(batch.is_success[:, -1] == 1)
    metadata = read_demo_metadata(path)
    assert metadata["env_id"] == "dynacloth/DiagonalFold-v2"
    assert metadata["env_kwargs"] == {"observed_points": 8}
    assert (metadata["seed"], metadata["randomisation"], metadata["action_noise"]) == (3, "none", 0.1)
    assert metadata["only_successful"] is True and metadata["n_episodes"] == 2
    assert metadata["tries"] >= 2 and metadata["successes"] >= 2
    assert metadata["versions"]["dynacloth"] == dynacloth.__version__
    # The recorded seeds really are the kept episodes' reset seeds: resetting with one reproduces its start.
    seeds = metadata["episode_seeds"]
    assert len(seeds) == 2 and seeds[0] >= 3
    env = gym.make(metadata["env_id"], **metadata["env_kwargs"])
    obs, _ = env.reset(seed=seeds[1])
    np.testing.assert_allclose(obs["observation"], batch.obs[1, 0], rtol=1e-6, atol=1e-6)
    env.close()
    assert not list(path.parent.glob("*.tmp"))

    assert main(["demos", "info", str(path)]) == 0
    info = capsys.readouterr().out
    assert "2 episodes x 200 steps; obs 55, goal 6, action 4" in info and "DiagonalFold-v2" in info


def test_record_all_episodes_with_other_settings(tmp_path, capsys) -> None:
    path = tmp_path / "all.npz"
    argv = ["demos", "record", "--task", "diagonal-fold", "--episodes", "1", "--all", "--noise", "0.3"]
    argv += ["--observed-points", "4", "--randomisation", "speed", "--out", str(path), "--no-progress"]
    assert main(argv) == 0
    assert "kept 1 episodes of 1 played" in capsys.readouterr().out
    batch = load_demos(path)
    assert batch.obs.shape == (1, 201, 31)
    metadata = read_demo_metadata(path)
    assert metadata["only_successful"] is False and metadata["tries"] == 1
    assert (metadata["randomisation"], metadata["action_noise"]) == ("speed", 0.3)
    assert metadata["env_kwargs"] == {"observed_points": 4} and metadata["episode_seeds"] == [0]


def test_info_refuses_a_truncated_file(tmp_path, capsys) -> None:
    path = tmp_path / "demos.npz"
    rng = np.random.default_rng(0)
    arrays = {
        "obs": rng.normal(size=(2, 4, 5)),
        "achieved_goal": rng.normal(size=(2, 4, 3)),
        "desired_goal": rng.normal(size=(2, 3, 3)),
        "action": rng.uniform(-1, 1, size=(2, 3, 2)),
        "is_success": np.zeros((2, 3)),
    }
    np.savez(path, **arrays)
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    assert main(["demos", "info", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "truncated or corrupt" in err and "Traceback" not in err
    assert main(["demos", "info", str(tmp_path / "missing.npz")]) == 2
    assert "does not exist" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (
            ["--task", "napkin"],
            "unknown task 'napkin'; known tasks: diagonal-fold, sideways-fold, place-on-table",
        ),
        (["--task", "placing"], "not an alias or a Gymnasium id; got 'placing'"),
        (["--task", "dynacloth/SidewaysFold-v0"], "not an alias or a Gymnasium id; got 'dynacloth/Sideways"),
        (["--task", "diagonal-fold", "--episodes", "0"], "episodes: must be an int >= 1, got 0"),
        (["--task", "diagonal-fold", "--noise", "-0.1"], "noise: must be a finite number >= 0"),
        (["--task", "diagonal-fold", "--noise", "nan"], "noise: must be a finite number >= 0"),
        (["--task", "diagonal-fold", "--seed", "-1"], "seed: must be an int >= 0"),
        (
            ["--task", "diagonal-fold", "--episodes", "3", "--max-tries", "2"],
            "max_tries: must be an int >= episodes",
        ),
    ],
)
def test_record_bad_arguments_give_one_line_and_exit_code_2(tmp_path, capsys, extra, message) -> None:
    path = tmp_path / "demos.npz"
    assert main(["demos", "record", *extra, "--out", str(path), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("dynacloth demos record: error: ") and err.count("\n") == 1
    assert message in err
    assert not path.exists()


def test_record_refuses_a_wrong_output_name(tmp_path, capsys) -> None:
    assert main(["demos", "record", "--task", "diagonal-fold", "--out", str(tmp_path / "demos.txt")]) == 2
    assert "--out: must be a .npz file" in capsys.readouterr().err
    argv = [
        "demos",
        "record",
        "--task",
        "diagonal-fold",
        "--format",
        "minari",
        "--out",
        str(tmp_path / "d.npz"),
    ]
    assert main(argv) == 2
    assert "datasets root directory" in capsys.readouterr().err


def test_argparse_errors_exit_with_code_2(capsys) -> None:
    with pytest.raises(SystemExit) as exit_info:
        main(["demos", "record", "--task", "diagonal-fold", "--randomisation", "wild", "--out", "x.npz"])
    assert exit_info.value.code == 2
    assert "invalid choice: 'wild'" in capsys.readouterr().err


def test_giving_up_is_exit_code_1_with_the_reason(tmp_path, capsys, monkeypatch) -> None:
    def give_up(config, progress):
        raise RuntimeError("only 0 of 1 successful episodes in 1 tries; lower the noise")

    monkeypatch.setattr(dataset_commands, "record_dataset", give_up)
    argv = ["demos", "record", "--task", "sideways-fold", "--episodes", "1", "--max-tries", "1"]
    assert main([*argv, "--out", str(tmp_path / "demos.npz")]) == 1
    err = capsys.readouterr().err
    assert err.startswith("dynacloth demos record: error: only 0 of 1") and err.count("\n") == 1
    assert not (tmp_path / "demos.npz").exists()
