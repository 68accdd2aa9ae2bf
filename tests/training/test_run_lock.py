import signal
import subprocess
import sys

import pytest

from dynacloth.training import commands
from dynacloth.training.run_lock import RunInUseError, check_run_dir_free, locked_run_dir
from dynacloth.training.train import train
from tests.toy_goal_env import register_toy_env, tiny_config

ENV_ID = register_toy_env()
pytestmark = pytest.mark.skipif(sys.platform == "win32", reason="run folders are locked with fcntl.flock")

HOLDER = """
import sys, time
from pathlib import Path
from dynacloth.training import commands
from dynacloth.training.run_lock import locked_run_dir
with locked_run_dir(Path(sys.argv[1])):
    print("held", flush=True)
    time.sleep(60)
"""


@pytest.fixture
def held_elsewhere(tmp_path):
    """tmp_path/run, locked by another process until the test ends (killed with SIGKILL)."""
    run_dir = tmp_path / "run"
    holder = subprocess.Popen([sys.executable, "-c", HOLDER, str(run_dir)], stdout=subprocess.PIPE, text=True)
    assert holder.stdout.readline().strip() == "held"
    yield run_dir, holder
    holder.kill()
    holder.wait()


def test_a_second_training_into_a_busy_run_folder_is_refused_and_writes_nothing(held_elsewhere):
    run_dir, _ = held_elsewhere
    with pytest.raises(RunInUseError, match="in use by another training process"):
        train(ENV_ID, tiny_config(n_cycles=1), run_dir, progress_bar=False)
    with pytest.raises(RunInUseError):
        check_run_dir_free(run_dir)
    assert sorted(path.name for path in run_dir.iterdir()) == [".lock"]


def test_a_killed_holder_leaves_no_stale_lock(held_elsewhere):
    run_dir, holder = held_elsewhere
    holder.send_signal(signal.SIGKILL)
    holder.wait()
    check_run_dir_free(run_dir)
    rows = train(ENV_ID, tiny_config(n_cycles=1), run_dir, progress_bar=False).progress
    assert len(rows) == 1


def test_the_lock_is_released_after_training(tmp_path):
    train(ENV_ID, tiny_config(n_cycles=1), tmp_path, progress_bar=False)
    with locked_run_dir(tmp_path):
        pass


def test_the_command_line_names_the_busy_folder_before_recording_demos(held_elsewhere, capsys, monkeypatch):
    from tests.training.test_commands import run

    run_dir, _ = held_elsewhere

    def must_not_record(*args, **kwargs):
        raise AssertionError("demonstrations were recorded for a run that cannot start")

    monkeypatch.setattr(commands, "default_demos", must_not_record)
    argv = ["train", "--task", ENV_ID, "--method", "ddpg-demo-her", "--out", str(run_dir), "--no-progress"]
    assert run(argv) == 2
    assert "in use by another training process" in capsys.readouterr().err
