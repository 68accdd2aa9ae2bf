"""The command-line pipeline on real cloth with tiny budgets: record demos, train, resume, plot, evaluate."""

from __future__ import annotations

import json

from dynacloth.cli import main
from dynacloth.training.logger import read_progress

TINY = [
    "--set",
    "hidden_layers=1",
    "hidden_units=16",
    "batch_size=32",
    "demo_batch_size=8",
    "n_cycles=1",
    "n_batches=2",
    "n_test_rollouts=1",
]


def test_record_train_resume_plot_evaluate(tmp_path, capsys) -> None:
    demos, run = tmp_path / "demos.npz", tmp_path / "run"
    assert main(["demos", "record", "--task", "diagonal-fold", "--episodes", "2", "--out", str(demos)]) == 0
    train = ["train", "--task", "diagonal-fold", "--demos", str(demos), "--out", str(run), "--no-progress"]
    assert main([*train, "--epochs", "1", *TINY]) == 0
    assert main([*train, "--epochs", "2", "--resume", *TINY]) == 0
    rows = read_progress(run / "progress.csv")
    assert [row["epoch"] for row in rows] == [0, 1]
    assert rows[-1]["total/env_steps"] == 2 * 200
    params = json.loads((run / "params.json").read_text())
    assert params["config"]["hidden_units"] == 16 and params["config"]["n_epochs"] == 1  # as it started
    assert [entry["n_epochs"] for entry in params["resumes"]] == [2]
    assert (params["demos"], params["demos_file"], params["demo_episodes"]) == (str(demos), "demos.npz", 2)
    assert main(["plot", str(run), "--out", str(tmp_path / "fig")]) == 0
    assert (tmp_path / "fig" / "learning_curves.png").is_file()
    assert main(["evaluate", str(run), "--episodes", "1", "--save"]) == 0
    out = capsys.readouterr().out
    assert "success" in out and "the cloth's anchor points" in out  # corner C, where a fold leaves it
    [entry] = json.loads((run / "evaluations.json").read_text())
    assert 0.0 <= entry["anchor_drift_median"] <= entry["anchor_drift_max"]
    assert 0 <= entry["drifted_successes"] <= round(entry["success_rate"] * entry["episodes"])
    assert main(["evaluate", str(tmp_path / "does-not-exist"), "--episodes", "1"]) == 2
    assert f"no such run folder: {tmp_path / 'does-not-exist'}" in capsys.readouterr().err
