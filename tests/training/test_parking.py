"""A parked run, restored on another machine, resumes as if it had never moved; parking again adds only
the new episodes."""

import csv
import shutil

import numpy as np
import pytest
import torch

from dynacloth.training.checkpoint import load_torch_file
from dynacloth.training.parking import park_run, parked_epoch, read_episodes, restore_run, write_episodes
from dynacloth.training.select import candidates
from dynacloth.training.train import train
from tests.toy_goal_env import record_demos, register_toy_env, tiny_config
from tests.training.test_train import comparable

ENV_ID = register_toy_env()


@pytest.fixture(scope="module")
def demos():
    return record_demos(n_episodes=4, seed=0)


def config(epochs):
    return tiny_config(method="ddpg-demo-her", n_epochs=epochs, n_cycles=3)


def test_a_parked_run_restored_elsewhere_resumes_exactly(tmp_path, demos):
    full = train(ENV_ID, config(4), tmp_path / "full", demos=demos, progress_bar=False)
    train(ENV_ID, config(1), tmp_path / "a", demos=demos, progress_bar=False)
    first = park_run(tmp_path / "a", tmp_path / "parked")
    train(ENV_ID, config(2), tmp_path / "a", resume=True, progress_bar=False)
    with open(tmp_path / "a" / "progress.csv", "a") as handle:
        handle.write("2,0.5,0.")  # parked while the next epoch's row was being written
    second = park_run(tmp_path / "a", tmp_path / "parked")

    episode_files = sorted(path.name for path in (tmp_path / "parked" / "checkpoint").glob("episodes_*"))
    assert (first.episodes, second.episodes) == (6, 12)  # 3 cycles x 2 envs an epoch
    assert episode_files == ["episodes_000000-000006.npz", "episodes_000006-000012.npz"]
    assert [path.name for path in second.new_files if path.name.startswith("episodes_")] == [episode_files[1]]
    assert parked_epoch(tmp_path / "parked") == 2

    # Another machine: the run folder is gone, only the parked copy came with the repository.
    shutil.rmtree(tmp_path / "a")
    assert restore_run(tmp_path / "parked", tmp_path / "b")
    original = load_torch_file(tmp_path / "full" / "checkpoint.pt")
    resumed = train(ENV_ID, config(4), tmp_path / "b", resume=True, progress_bar=False)

    assert comparable(resumed.progress) == comparable(full.progress)
    final = load_torch_file(tmp_path / "b" / "checkpoint.pt")
    for key, value in original["buffer"]["arrays"].items():
        assert torch.equal(value, final["buffer"]["arrays"][key]), key
    for key, value in original["agent"]["actor"].items():
        assert torch.equal(value, final["agent"]["actor"][key]), key
    assert original["numpy_rngs"] == final["numpy_rngs"]
    assert [c.epoch for c in candidates(tmp_path / "b")] == [c.epoch for c in candidates(tmp_path / "full")]


def test_restore_leaves_a_run_that_is_as_far_or_further_and_refuses_another_run(tmp_path, demos):
    train(ENV_ID, config(1), tmp_path / "a", demos=demos, progress_bar=False)
    park_run(tmp_path / "a", tmp_path / "parked")
    before = (tmp_path / "a" / "checkpoint.pt").read_bytes()
    assert not restore_run(tmp_path / "parked", tmp_path / "a")
    assert (tmp_path / "a" / "checkpoint.pt").read_bytes() == before

    other = tiny_config(method="ddpg-demo-her", n_epochs=1, n_cycles=3, seed=1)
    train(ENV_ID, other, tmp_path / "other", demos=demos, progress_bar=False)
    with pytest.raises(FileExistsError, match="another run"):
        restore_run(tmp_path / "parked", tmp_path / "other")
    # Parking another run into the same place replaces the copy rather than mixing the two.
    park_run(tmp_path / "other", tmp_path / "parked")
    assert restore_run(tmp_path / "parked", tmp_path / "fresh")
    assert (tmp_path / "fresh" / "params.json").read_text() == (
        tmp_path / "other" / "params.json"
    ).read_text()


def write_rows(path, rows):
    with open(path, "w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)


def test_parking_keeps_every_epoch_policy_that_selection_may_still_choose(tmp_path, demos):
    run = tmp_path / "run"
    train(ENV_ID, config(6), run, demos=demos, progress_bar=False)
    rates = [0.5, 0.9, 0.1, 0.9, 0.7, 0.2]  # test successes with ties, set by hand
    with open(run / "progress.csv") as handle:
        rows = list(csv.DictReader(handle))
    for row, rate in zip(rows, rates, strict=True):
        row["test/success_rate"] = str(rate)
    write_rows(run / "progress.csv", rows)
    final = {c.epoch for c in candidates(run, 3)}

    for epochs in range(1, 6):  # the run as it stood after each epoch
        early = tmp_path / f"after-{epochs}"
        shutil.copytree(run, early)
        write_rows(early / "progress.csv", rows[:epochs])
        for path in (early / "policies").glob("epoch_*.pt"):
            if int(path.stem.removeprefix("epoch_")) >= epochs:
                path.unlink()
        park_run(early, tmp_path / "parked" / str(epochs), candidate_count=3)
        parked = {
            int(p.stem.removeprefix("epoch_"))
            for p in (tmp_path / "parked" / str(epochs) / "policies").iterdir()
        }
        assert len(parked) == min(epochs, 3)
        assert {epoch for epoch in final if epoch < epochs} <= parked, epochs


def test_a_parked_copy_missing_episodes_is_an_error(tmp_path, demos):
    train(ENV_ID, config(1), tmp_path / "a", demos=demos, progress_bar=False)
    park_run(tmp_path / "a", tmp_path / "parked")
    train(ENV_ID, config(2), tmp_path / "a", resume=True, progress_bar=False)
    park_run(tmp_path / "a", tmp_path / "parked")
    (tmp_path / "parked" / "checkpoint" / "episodes_000000-000006.npz").unlink()  # lost on the way

    with pytest.raises(ValueError, match="episodes 0-6 are missing"):
        restore_run(tmp_path / "parked", tmp_path / "b")
    assert not (tmp_path / "b" / "checkpoint.pt").exists()


def test_packed_episodes_come_back_bit_for_bit(tmp_path):
    rng = np.random.default_rng(0)
    arrays = {
        "obs": rng.normal(size=(3, 5, 7)).astype(np.float32),
        "is_success": (rng.random((3, 4)) < 0.5).astype(np.float32),
    }
    arrays["obs"][0, 0, :3] = [np.nan, -0.0, np.inf]
    write_episodes(tmp_path / "episodes.npz", arrays)
    back = read_episodes(tmp_path / "episodes.npz")
    for key, array in arrays.items():
        assert back[key].tobytes() == array.tobytes() and back[key].shape == array.shape, key
