"""Every epoch's policy is kept, and `dynacloth select` chooses among them on validation episodes."""

import csv
import json
import shutil
from types import SimpleNamespace

import pytest

from dynacloth.cli import main
from dynacloth.training import select
from dynacloth.training.checkpoint import load_policy
from dynacloth.training.evaluate import evaluate
from dynacloth.training.rollout import EVAL_STREAM, VALIDATION_STREAM, episode_seed
from dynacloth.training.select import candidates, read_selection, select_policy
from dynacloth.training.train import train
from tests.toy_goal_env import register_toy_env, tiny_config

EPOCHS = 4


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    directory = tmp_path_factory.mktemp("run")
    train(register_toy_env(), tiny_config(n_epochs=EPOCHS), directory, progress_bar=False)
    return directory


@pytest.fixture()
def run_dir(trained, tmp_path):
    """A copy of the trained run, free to change."""
    return shutil.copytree(trained, tmp_path / "run")


def set_test_success(run_dir, rates):
    """Rewrite progress.csv's test success (what ranks the candidates) to known values."""
    path = run_dir / "progress.csv"
    with open(path, newline="") as handle:
        rows = list(csv.DictReader(handle))
    for row, rate in zip(rows, rates, strict=True):
        row["test/success_rate"] = str(rate)
    with open(path, "w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)


def test_every_epochs_policy_is_kept(trained):
    kept = sorted((trained / "policies").iterdir())
    assert [path.name for path in kept] == [f"epoch_{e:04d}.pt" for e in range(EPOCHS)]
    assert [load_policy(path)[1]["epoch"] for path in kept] == list(range(EPOCHS))
    assert kept[-1].read_bytes() == (trained / "last_policy.pt").read_bytes()


def test_candidates_are_the_last_epoch_and_the_best_tested_others(run_dir):
    set_test_success(run_dir, [0.5, 0.9, 0.5, 0.1])
    assert [c.epoch for c in candidates(run_dir, 1)] == [3]
    assert [c.epoch for c in candidates(run_dir, 2)] == [1, 3]
    assert [c.epoch for c in candidates(run_dir, 3)] == [1, 2, 3]  # the later of two equals
    assert [c.epoch for c in candidates(run_dir, 10)] == [0, 1, 2, 3]
    assert candidates(run_dir, 2)[0].policy_file == run_dir / "policies" / "epoch_0001.pt"
    with pytest.raises(ValueError, match="candidates must be at least 1"):
        candidates(run_dir, 0)


def test_a_run_without_epoch_policies_offers_its_best_and_last(run_dir):
    shutil.rmtree(run_dir / "policies")
    best_epoch = load_policy(run_dir / "best_policy.pt")[1]["epoch"]
    chosen = candidates(run_dir, 10)
    assert {c.epoch for c in chosen} == {best_epoch, EPOCHS - 1}
    assert {c.policy_file.name for c in chosen} <= {"best_policy.pt", "last_policy.pt"}


def test_validation_episodes_are_not_evaluation_episodes():
    validation = {episode_seed(0, VALIDATION_STREAM, i) for i in range(1000)}
    assert not validation & {episode_seed(0, EVAL_STREAM, i) for i in range(1000)}


def test_the_winner_is_kept_and_a_stopped_selection_goes_on(run_dir, monkeypatch):
    played = []
    real = select.evaluate

    def counting(run, episodes, **kwargs):
        played.append(kwargs["policy"].name)
        assert kwargs["stream"] == VALIDATION_STREAM
        if len(played) == 2 and stop:
            raise KeyboardInterrupt
        return real(run, episodes, **kwargs)

    monkeypatch.setattr(select, "evaluate", counting)
    stop = True
    with pytest.raises(KeyboardInterrupt):
        select_policy(run_dir, count=3, episodes=6, n_envs=1)
    assert len(read_selection(run_dir)["candidates"]) == 1 and read_selection(run_dir)["chosen_epoch"] is None
    assert not (run_dir / "selected_policy.pt").exists()

    stop = False
    selection = select_policy(run_dir, count=3, episodes=6, n_envs=1)
    assert len(played) == 1 + 1 + 2  # the first candidate's score was kept
    record = read_selection(run_dir)
    assert record["chosen_epoch"] == selection.chosen.epoch and record["episodes"] == 6
    scores = [e["validation_success_rate"] for e in record["candidates"]]
    assert selection.validation_success_rate == max(scores)
    assert (run_dir / "selected_policy.pt").read_bytes() == selection.chosen.policy_file.read_bytes()
    # The selected policy evaluates as its epoch's file does, on evaluation episodes.
    assert (
        evaluate(run_dir, 5, policy="selected").success_rate
        == evaluate(run_dir, 5, policy=selection.chosen.policy_file).success_rate
    )

    select_policy(run_dir, count=3, episodes=6, n_envs=1)
    assert len(played) == 4  # nothing changed: nothing is played again
    select_policy(run_dir, count=3, episodes=7, n_envs=1)
    assert len(played) == 7  # other episodes: every candidate again
    assert not list(run_dir.glob("*.tmp"))


def test_select_and_evaluate_the_selection_from_the_command_line(run_dir, capsys):
    assert main(["evaluate", str(run_dir), "--episodes", "2", "--policy", "selected", "--no-progress"]) == 2
    assert "run `dynacloth select` first" in capsys.readouterr().err
    args = ["select", str(run_dir), "--candidates", "2", "--episodes", "4", "--envs", "1", "--no-progress"]
    assert main(args) == 0
    out = capsys.readouterr().out
    assert out.count("<- selected") == 1 and "validation" in out
    assert main(["evaluate", str(run_dir), "--episodes", "2", "--policy", "selected", "--save"]) == 0
    entries = json.loads((run_dir / "evaluations.json").read_text())
    assert [e["policy"] for e in entries] == ["selected_policy.pt"]
    assert main(["select", str(run_dir / "missing"), "--no-progress"]) == 2
    assert "holds no progress.csv" in capsys.readouterr().err


def test_a_kept_copy_keeps_the_selection_made_on_the_whole_run(run_dir, monkeypatch):
    """The kept copy holds the best, last and selected policies but not every epoch's: choosing again
    among those it holds would replace a winner that is neither."""
    set_test_success(run_dir, [0.5, 0.9, 0.5, 0.1])  # candidates of 3: epochs 1, 2 and 3
    validation = {1: 0.2, 2: 0.8, 3: 0.4}

    def scripted(run, episodes, **kwargs):
        epoch = load_policy(kwargs["policy"])[1]["epoch"]
        return SimpleNamespace(success_rate=validation[epoch], ci_low=0.0, ci_high=1.0)

    monkeypatch.setattr(select, "evaluate", scripted)
    assert select_policy(run_dir, count=3, episodes=6, n_envs=1).chosen.epoch == 2
    record = (run_dir / "selection.json").read_text()
    winner = (run_dir / "selected_policy.pt").read_bytes()

    shutil.copyfile(run_dir / "policies" / "epoch_0001.pt", run_dir / "best_policy.pt")  # as ranked above
    shutil.rmtree(run_dir / "policies")

    def unplayable(run, episodes, **kwargs):
        raise AssertionError(f"played {kwargs['policy']} again")

    monkeypatch.setattr(select, "evaluate", unplayable)
    selection = select_policy(run_dir, count=3, episodes=6, n_envs=1)
    assert selection.chosen.epoch == 2 and selection.validation_success_rate == 0.8
    assert (run_dir / "selection.json").read_text() == record
    assert (run_dir / "selected_policy.pt").read_bytes() == winner
    # Asked for something else, it chooses again among what the copy holds.
    monkeypatch.setattr(select, "evaluate", scripted)
    assert select_policy(run_dir, count=2, episodes=6, n_envs=1).chosen.epoch == 3
