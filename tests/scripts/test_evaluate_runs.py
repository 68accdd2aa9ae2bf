"""scripts/evaluate_runs.py records each finished run's figures once, and goes on where it stopped."""

import json

import pytest

from dynacloth.training.train import train
from tests.script_module import load_script
from tests.toy_goal_env import register_toy_env, tiny_config

evaluate_runs = load_script("scripts/evaluate_runs.py")


def run_script(monkeypatch, *args: str) -> None:
    monkeypatch.setattr("sys.argv", ["evaluate_runs.py", *args])
    evaluate_runs.main()


def test_finished_runs_are_evaluated_once(tmp_path, monkeypatch, capsys):
    runs = tmp_path / "runs"
    train(register_toy_env(), tiny_config(n_epochs=2), runs / "done", progress_bar=False)
    train(register_toy_env(), tiny_config(n_epochs=1), runs / "cut", progress_bar=False)
    params = json.loads((runs / "cut" / "params.json").read_text())
    params["config"]["n_epochs"] = 2  # as if it had been stopped after its first of two epochs
    (runs / "cut" / "params.json").write_text(json.dumps(params))
    options = ["--episodes", "4", "--seed", "500", "--envs", "1", "--last", "--select"]
    options += ["--candidates", "2", "--validation-episodes", "3"]

    run_script(monkeypatch, str(runs), *options)

    entries = json.loads((runs / "done" / "evaluations.json").read_text())
    assert [(e["policy"], e["episodes"], e["seed"]) for e in entries] == [
        ("selected_policy.pt", 4, 500),
        ("best_policy.pt", 4, 500),
        ("last_policy.pt", 4, 500),
    ]
    # The selected policy is a copy of one of the epochs, here the best or the last: that one's figure is
    # the selected one's, not played again.
    selected, best, last = entries
    assert "same_file_as" not in selected
    twins = [e for e in (best, last) if "same_file_as" in e]
    assert twins and all(e["same_file_as"] == "selected_policy.pt" for e in twins)
    assert all((e["success_rate"], e["time"]) == (selected["success_rate"], selected["time"]) for e in twins)
    assert not (runs / "cut" / "evaluations.json").exists()
    assert "cut: skipped (unfinished)" in capsys.readouterr().out

    run_script(monkeypatch, str(runs), *options)
    assert json.loads((runs / "done" / "evaluations.json").read_text()) == entries
    assert capsys.readouterr().out.count("already evaluated") == 3
    run_script(monkeypatch, str(runs), "--episodes", "4", "--method", "ddpg")
    assert "done: skipped (ddpg-her)" in capsys.readouterr().out


def test_a_missing_folder_is_a_clear_error(tmp_path, monkeypatch):
    with pytest.raises(SystemExit, match="no such folder"):
        run_script(monkeypatch, str(tmp_path / "nope"))
