"""Minari export: the conversion on a small synthetic batch, and the CLI on one recorded episode."""

from __future__ import annotations

import sys

import numpy as np
import pytest

import dynacloth
from dynacloth.cli import main
from dynacloth.demos.minari_export import default_dataset_id, export_minari
from dynacloth.replay.episode import EpisodeBatch

E, T = 2, 5


def synthetic_batch() -> EpisodeBatch:
    """Diagonal Folding sizes (obs 55, goal 3, action 4); the goal is reached from step 3 on."""
    rng = np.random.default_rng(1)
    desired = np.repeat(rng.normal(size=(E, 1, 3)), T, axis=1)
    achieved = desired[:, :1].repeat(T + 1, axis=1) + 0.5
    achieved[:, 3:] = desired[:, :1]
    return EpisodeBatch(
        obs=rng.normal(size=(E, T + 1, 55)),
        achieved_goal=achieved,
        desired_goal=desired,
        action=rng.uniform(-1, 1, size=(E, T, 4)),
        is_success=(np.arange(1, T + 1) >= 3).astype(float)[None].repeat(E, axis=0),
    )


def test_default_dataset_ids_are_valid_minari_ids() -> None:
    pytest.importorskip("minari")
    from minari.dataset.minari_dataset import parse_dataset_id

    assert default_dataset_id("sideways-fold") == "dynacloth/sideways-fold/scripted-v0"
    assert parse_dataset_id(default_dataset_id("place-on-table", "speed+trajectory")) == (
        "dynacloth/place-on-table",
        "scripted-speed-trajectory",
        0,
    )


def test_export_loads_back_with_the_same_arrays(tmp_path, monkeypatch) -> None:
    minari = pytest.importorskip("minari")
    pytest.importorskip("h5py")
    batch = synthetic_batch()
    metadata = {
        "env_id": "dynacloth/DiagonalFold-v0",
        "env_kwargs": {"observed_points": 8},
        "episode_seeds": [7, 9],
        "randomisation": "none",
        "versions": {"dynacloth": dynacloth.__version__},
    }
    written = export_minari(batch, metadata, "dynacloth/diagonal-fold/test-v0", tmp_path)
    assert written == tmp_path.resolve() / "dynacloth/diagonal-fold/test-v0"
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path))
    dataset = minari.load_dataset("dynacloth/diagonal-fold/test-v0")
    assert dataset.total_episodes == E and dataset.total_steps == E * T
    for index, episode in enumerate(dataset.iterate_episodes()):
        np.testing.assert_allclose(episode.actions, batch.action[index], rtol=1e-6)
        assert episode.actions.dtype == np.float32
        np.testing.assert_allclose(episode.observations["observation"], batch.obs[index], rtol=1e-6)
        np.testing.assert_allclose(
            episode.observations["achieved_goal"], batch.achieved_goal[index], rtol=1e-6
        )
        desired = episode.observations["desired_goal"]
        assert desired.shape == (T + 1, 3)
        np.testing.assert_allclose(desired[:T], batch.desired_goal[index], rtol=1e-6)
        np.testing.assert_array_equal(desired[T], desired[T - 1])
        # reward of step t = compute_reward(achieved_goal[t + 1], desired_goal[t]): reached from step 2 on.
        np.testing.assert_array_equal(episode.rewards, [-1, -1, 0, 0, 0])
        assert not episode.terminations.any() and episode.truncations.tolist() == [False] * (T - 1) + [True]
        assert episode.infos["is_success"].tolist() == [False, False, False, True, True, True]
    seeds = [meta["seed"] for meta in dataset.storage.get_episode_metadata(range(E))]
    assert seeds == [7, 9]
    assert "episode_seeds" in dataset.storage.metadata["dynacloth"]
    env = dataset.recover_environment()
    assert env.spec.id == "dynacloth/DiagonalFold-v0" and env.spec.kwargs["observed_points"] == 8
    env.close()


def test_export_refuses_an_existing_dataset_and_a_bad_id(tmp_path) -> None:
    pytest.importorskip("minari")
    pytest.importorskip("h5py")
    metadata = {"env_id": "dynacloth/DiagonalFold-v0", "env_kwargs": {}}
    export_minari(synthetic_batch(), metadata, "dynacloth/x/test-v0", tmp_path)
    with pytest.raises(ValueError, match="already exists"):
        export_minari(synthetic_batch(), metadata, "dynacloth/x/test-v0", tmp_path)
    with pytest.raises(ValueError, match="dataset id 'not an id!'"):
        export_minari(synthetic_batch(), metadata, "not an id!", tmp_path)


def test_record_command_exports_minari(tmp_path, capsys, monkeypatch) -> None:
    minari = pytest.importorskip("minari")
    pytest.importorskip("h5py")
    argv = ["demos", "record", "--task", "diagonal-fold", "--episodes", "1", "--format", "minari"]
    argv += ["--out", str(tmp_path), "--no-progress"]
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert "wrote Minari dataset dynacloth/diagonal-fold/scripted-v0" in out
    assert f"MINARI_DATASETS_PATH={tmp_path.resolve()}" in out
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path))
    episode = next(minari.load_dataset("dynacloth/diagonal-fold/scripted-v0").iterate_episodes())
    assert episode.actions.shape == (200, 4) and episode.observations["observation"].shape == (201, 55)
    assert episode.rewards[-1] == 0.0 and episode.infos["is_success"][-1]
    # The same id again is refused before anything is recorded.
    assert main(argv) == 2
    assert "already exists" in capsys.readouterr().err


def test_missing_minari_gives_the_install_hint(tmp_path, capsys, monkeypatch) -> None:
    monkeypatch.setitem(sys.modules, "minari", None)
    argv = [
        "demos",
        "record",
        "--task",
        "diagonal-fold",
        "--format",
        "minari",
        "--out",
        str(tmp_path / "root"),
    ]
    assert main(argv) == 2
    assert "install dynacloth[minari]" in capsys.readouterr().err
