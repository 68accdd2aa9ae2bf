"""scripts/keep_runs.py keeps what a figure needs, and the kept copy evaluates like the run."""

import json
import shutil
import subprocess
import sys
from pathlib import Path

from dynacloth.cli import main
from dynacloth.training.evaluate import evaluate
from dynacloth.training.select import candidates
from dynacloth.training.train import train
from tests.toy_goal_env import register_toy_env, tiny_config

SCRIPT = Path(__file__).parents[2] / "scripts" / "keep_runs.py"


def test_kept_runs_keep_their_layout_and_evaluate_from_the_copy(tmp_path):
    runs = tmp_path / "runs"
    train(register_toy_env(), tiny_config(n_epochs=1), runs / "sweep" / "seed-0", progress_bar=False)
    assert main(["evaluate", str(runs / "sweep" / "seed-0"), "--episodes", "3", "--save"]) == 0
    select = ["select", str(runs / "sweep" / "seed-0"), "--episodes", "2", "--envs", "1", "--no-progress"]
    assert main(select) == 0
    (runs / "unfinished").mkdir()
    (runs / "unfinished" / "params.json").write_text("{}")

    done = subprocess.run(
        [sys.executable, str(SCRIPT), str(runs), str(tmp_path / "results")], capture_output=True, text=True
    )

    assert done.returncode == 0, done.stderr
    assert "unfinished: skipped" in done.stdout
    kept = tmp_path / "results" / "sweep" / "seed-0"
    names = ["best_policy.pt", "evaluations.json", "params.json", "progress.csv"]
    names += ["selected_policy.pt", "selection.json"]  # not policies/: the candidates stay behind
    assert sorted(path.name for path in kept.iterdir()) == names
    assert not (tmp_path / "results" / "unfinished").exists()
    original = evaluate(runs / "sweep" / "seed-0", episodes=10)
    copy = evaluate(kept, episodes=10)
    assert copy.success_rate == original.success_rate
    selected = evaluate(runs / "sweep" / "seed-0", episodes=10, policy="selected")
    assert evaluate(kept, episodes=10, policy="selected").success_rate == selected.success_rate


def test_a_copy_keeps_its_own_evaluations_of_the_same_run_but_not_another_runs(tmp_path):
    results = tmp_path / "results"
    old, new = tmp_path / "old" / "s0", tmp_path / "new" / "s0"
    for run in (old, new):
        train(register_toy_env(), tiny_config(n_epochs=1), run, progress_bar=False)
    params = json.loads((new / "params.json").read_text())
    (new / "params.json").write_text(json.dumps({**params, "started": "a later start"}))

    def keep(source: Path) -> None:
        done = subprocess.run([sys.executable, str(SCRIPT), str(source), str(results)], capture_output=True)
        assert done.returncode == 0, done.stderr

    keep(old.parent)
    assert main(["evaluate", str(results / "s0"), "--episodes", "3", "--save"]) == 0
    keep(old.parent)  # the same run again: the evaluation made on the copy stays
    assert (results / "s0" / "evaluations.json").is_file()
    assert main(["evaluate", str(old), "--episodes", "2", "--save"]) == 0
    keep(old.parent)  # ... beside one made on the run since
    kept = json.loads((results / "s0" / "evaluations.json").read_text())
    assert [e["episodes"] for e in kept] == [3, 2]
    keep(new.parent)  # another run at the same place: that evaluation was not of it
    assert not (results / "s0" / "evaluations.json").exists()
    assert (results / "s0" / "params.json").read_text() == (new / "params.json").read_text()


def test_a_missing_source_is_a_clear_error(tmp_path):
    done = subprocess.run(
        [sys.executable, str(SCRIPT), str(tmp_path / "nope"), str(tmp_path)], capture_output=True, text=True
    )
    assert done.returncode != 0 and "no such folder" in done.stderr


def test_finished_keeps_only_runs_with_all_their_planned_epochs(tmp_path):
    runs = tmp_path / "runs"
    for name in ("done", "cut"):
        train(register_toy_env(), tiny_config(n_epochs=1), runs / name, progress_bar=False)
    params = json.loads((runs / "cut" / "params.json").read_text())
    params["config"]["n_epochs"] = 2  # as if it had been stopped after its first of two epochs
    (runs / "cut" / "params.json").write_text(json.dumps(params))

    done = subprocess.run(
        [sys.executable, str(SCRIPT), str(runs), str(tmp_path / "results"), "--finished"],
        capture_output=True,
        text=True,
    )

    assert done.returncode == 0, done.stderr
    assert "cut: skipped (not all its planned epochs)" in done.stdout
    assert (tmp_path / "results" / "done" / "progress.csv").is_file()
    assert not (tmp_path / "results" / "cut").exists()


def test_a_run_not_yet_selected_keeps_the_candidates_and_is_selected_from_the_copy(tmp_path):
    run = tmp_path / "runs" / "s0"
    train(register_toy_env(), tiny_config(n_epochs=3, n_cycles=2), run, progress_bar=False)
    wanted = sorted(c.policy_file.name for c in candidates(run, 2))

    done = subprocess.run([sys.executable, str(SCRIPT), str(tmp_path / "runs"), str(tmp_path / "results")])

    assert done.returncode == 0
    kept = tmp_path / "results" / "s0"
    assert sorted(path.name for path in (kept / "policies").iterdir()) == sorted(
        c.policy_file.name for c in candidates(run)
    )
    shutil.rmtree(tmp_path / "runs")  # the machine is gone; the selection is made on the copy
    assert [c.policy_file.name for c in candidates(kept, 2)] == wanted
    assert (
        main(["select", str(kept), "--candidates", "2", "--episodes", "2", "--envs", "1", "--no-progress"])
        == 0
    )
    assert (kept / "selected_policy.pt").is_file()


def test_no_candidates_leaves_the_epoch_policies_behind(tmp_path):
    run = tmp_path / "runs" / "s0"
    train(register_toy_env(), tiny_config(n_epochs=3, n_cycles=2), run, progress_bar=False)
    assert candidates(run)  # the run has epoch policies to choose from

    done = subprocess.run(
        [sys.executable, str(SCRIPT), str(tmp_path / "runs"), str(tmp_path / "results"), "--no-candidates"]
    )

    assert done.returncode == 0
    kept = tmp_path / "results" / "s0"
    assert (kept / "best_policy.pt").is_file() and (kept / "progress.csv").is_file()
    assert not (kept / "policies").exists()
