"""Command-line smoke runs of ``dynacloth rollout`` with tiny budgets."""

from __future__ import annotations

import imageio.v2 as imageio

from dynacloth.cli import main


def test_rollout_reports_success_and_writes_a_video(tmp_path, capsys) -> None:
    video = tmp_path / "diagonal.mp4"
    code = main(["rollout", "--task", "diagonal-fold", "--episodes", "1", "--video", str(video)])
    out = capsys.readouterr().out
    assert code == 0
    assert "episode 0 (seed 0): success, anchor points moved" in out  # the carry folds: corner C stays
    assert "anchor points moved" in out.splitlines()[-2]
    frames = imageio.mimread(video)
    assert len(frames) == 100 and frames[0].shape == (480, 640, 3)


def test_rollout_random_policy_on_another_task(capsys) -> None:
    code = main(["rollout", "--task", "sideways", "--policy", "random", "--episodes", "1", "--seed", "3"])
    assert code == 0
    assert "success rate" in capsys.readouterr().out


def test_rollout_bad_arguments_give_a_clear_error(capsys) -> None:
    assert main(["rollout", "--task", "napkin", "--episodes", "1"]) == 2
    assert "unknown task 'napkin'" in capsys.readouterr().err
    assert main(["rollout", "--task", "diagonal-fold", "--episodes", "0"]) == 2
    assert "--episodes" in capsys.readouterr().err
    assert main(["rollout", "--task", "diagonal-fold", "--policy", "fling", "--episodes", "1"]) == 2
    assert "no reference motion 'fling'; it has swing, quasi-static" in capsys.readouterr().err
