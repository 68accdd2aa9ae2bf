"""evaluations.json keeps one entry per measurement, and `dynacloth evaluate --save` writes it."""

import json
from pathlib import Path

import pytest

from dynacloth.cli import main
from dynacloth.training.evaluate import EvalResult
from dynacloth.training.evaluation_log import best_policy_evaluation, read_evaluations, record_evaluation


def measured(policy: str, epoch: int, episodes: int, seed: int, rate: float = 0.9) -> EvalResult:
    return EvalResult(rate, rate - 0.1, rate + 0.05, episodes, Path(policy), None, seed, epoch)


def test_a_measurement_made_again_replaces_its_entry(tmp_path):
    assert read_evaluations(tmp_path) == [] and best_policy_evaluation(tmp_path) is None
    record_evaluation(tmp_path, measured("best_policy.pt", 7, 100, 500))
    record_evaluation(tmp_path, measured("best_policy.pt", 7, 20, 0))
    record_evaluation(tmp_path, measured("last_policy.pt", 9, 200, 500))
    record_evaluation(tmp_path, measured("best_policy.pt", 7, 100, 500, rate=0.91))

    entries = read_evaluations(tmp_path)
    assert [(e["policy"], e["episodes"]) for e in entries] == [
        ("best_policy.pt", 20),
        ("last_policy.pt", 200),
        ("best_policy.pt", 100),
    ]
    best = best_policy_evaluation(tmp_path)
    assert (best["episodes"], best["seed"], best["success_rate"]) == (100, 500, 0.91)
    assert not list(tmp_path.glob("*.tmp"))


def test_a_file_that_is_not_a_list_of_evaluations_is_refused(tmp_path):
    (tmp_path / "evaluations.json").write_text(json.dumps({"success_rate": 1.0}))
    with pytest.raises(ValueError, match="not a list of evaluations"):
        read_evaluations(tmp_path)


def test_evaluate_save_records_the_result(tmp_path, capsys):
    from dynacloth.training.train import train
    from tests.toy_goal_env import register_toy_env, tiny_config

    train(register_toy_env(), tiny_config(n_epochs=1), tmp_path, progress_bar=False)
    assert main(["evaluate", str(tmp_path), "--episodes", "4", "--seed", "3"]) == 0
    assert read_evaluations(tmp_path) == []  # only --save records
    assert main(["evaluate", str(tmp_path), "--episodes", "4", "--seed", "3", "--save"]) == 0
    out = capsys.readouterr().out
    [entry] = read_evaluations(tmp_path)
    assert (entry["policy"], entry["policy_epoch"], entry["episodes"], entry["seed"]) == (
        "best_policy.pt",
        0,
        4,
        3,
    )
    assert f"success {entry['success_rate']:.3f}" in out and "evaluations.json" in out


def test_a_noisy_measurement_is_kept_beside_the_noise_free_one(tmp_path):
    record_evaluation(tmp_path, measured("best_policy.pt", 7, 100, 500, rate=0.9))
    record_evaluation(tmp_path, measured("best_policy.pt", 7, 100, 500, rate=0.4)._replace(action_noise=0.1))
    # An entry written before action noise was recorded counts as noise-free.
    entries = read_evaluations(tmp_path)
    assert [e["action_noise"] for e in entries] == [0.0, 0.1]
    assert best_policy_evaluation(tmp_path)["success_rate"] == 0.9
    assert best_policy_evaluation(tmp_path, action_noise=0.1)["success_rate"] == 0.4
    legacy = [{k: v for k, v in entries[0].items() if k != "action_noise"}]
    (tmp_path / "evaluations.json").write_text(json.dumps(legacy))
    record_evaluation(tmp_path, measured("best_policy.pt", 7, 100, 500, rate=0.95))
    assert [e["success_rate"] for e in read_evaluations(tmp_path)] == [0.95]


def test_evaluate_action_noise_from_the_command_line(tmp_path, capsys):
    from dynacloth.training.train import train
    from tests.toy_goal_env import register_toy_env, tiny_config

    train(register_toy_env(), tiny_config(n_epochs=1), tmp_path, progress_bar=False)
    assert main(["evaluate", str(tmp_path), "--episodes", "4", "--action-noise", "0.1", "--save"]) == 0
    assert "action noise 0.1)" in capsys.readouterr().out
    [entry] = read_evaluations(tmp_path)
    assert entry["action_noise"] == 0.1
    assert main(["evaluate", str(tmp_path), "--episodes", "4", "--action-noise", "-1"]) == 2
    assert "action_noise: must be a finite std >= 0" in capsys.readouterr().err
