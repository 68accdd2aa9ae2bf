"""scripts/park_runs.py parks the unfinished runs of a folder, restores them elsewhere, and drops the
parked copy of a run once it has finished."""

import json
import subprocess
import sys
from pathlib import Path

from dynacloth.training.train import train
from tests.toy_goal_env import register_toy_env, tiny_config

SCRIPT = Path(__file__).parents[2] / "scripts" / "park_runs.py"


def park_runs(*args):
    done = subprocess.run([sys.executable, str(SCRIPT), *map(str, args)], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    return done.stdout


def test_unfinished_runs_travel_and_finished_ones_leave_the_parked_folder(tmp_path):
    env_id = register_toy_env()
    runs, parked, elsewhere = tmp_path / "runs", tmp_path / "parked", tmp_path / "elsewhere"
    train(env_id, tiny_config(n_epochs=1, n_cycles=2), runs / "task" / "s0", progress_bar=False)
    train(env_id, tiny_config(n_epochs=2, n_cycles=2), runs / "task" / "s1", progress_bar=False)
    # s0 as a run killed after its first of two planned epochs.
    params_file = runs / "task" / "s0" / "params.json"
    params = json.loads(params_file.read_text())
    params["config"]["n_epochs"] = 2
    params_file.write_text(json.dumps(params))

    out = park_runs("park", runs, parked)

    assert "epoch 1, 4 episodes" in out
    assert (parked / "task" / "s0" / "checkpoint" / "state.pt").is_file()
    assert not (parked / "task" / "s1").exists()  # finished: results/sweeps keeps it, not the parking

    assert f"-> {elsewhere / 'task' / 's0'}" in park_runs("restore", parked, elsewhere)
    assert (elsewhere / "task" / "s0" / "checkpoint.pt").is_file()
    assert "left" in park_runs("restore", parked, elsewhere)

    train(env_id, tiny_config(n_epochs=2, n_cycles=2), runs / "task" / "s0", resume=True, progress_bar=False)
    assert "removed its parked copy" in park_runs("park", runs, parked)
    assert not (parked / "task" / "s0").exists()
    assert "nothing parked" in park_runs("restore", tmp_path / "none", elsewhere)


def test_a_run_in_its_first_epoch_is_parked(tmp_path):
    # Killed during epoch 0's test: the checkpoint holds the epoch's row, progress.csv only its header.
    env_id = register_toy_env()
    runs, parked = tmp_path / "runs", tmp_path / "parked"
    train(env_id, tiny_config(n_epochs=2, n_cycles=2), runs / "task" / "s0", progress_bar=False)
    progress = runs / "task" / "s0" / "progress.csv"
    progress.write_text(progress.read_text().splitlines()[0] + "\n")

    out = park_runs("park", runs, parked)

    assert f"-> {parked / 'task' / 's0'}" in out
    assert (parked / "task" / "s0" / "checkpoint" / "state.pt").is_file()
