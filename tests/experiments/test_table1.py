"""The table1 command end to end on a tiny budget, and its summary arithmetic."""

from __future__ import annotations

import json

import pytest

from dynacloth.cli import main
from dynacloth.experiments.table1 import (
    Cell,
    Table1Config,
    markdown_table,
    merge_tables,
    read_table1,
    summarise,
    write_table1,
)


def test_table1_command_writes_json_and_markdown(tmp_path, capsys) -> None:
    out = tmp_path / "table1"
    argv = ["table1", "--episodes", "1", "--repeats", "2", "--tasks", "diagonal-fold", "--no-progress"]
    assert main([*argv, "--modes", "none", "trajectory", "--out", str(out)]) == 0
    record = json.loads((out / "table1.json").read_text())
    assert [(c["mode"], c["repeat"]) for c in record["cells"]] == [
        ("none", 0),
        ("none", 1),
        ("trajectory", 0),
        ("trajectory", 1),
    ]
    assert all(c["episodes"] == 1 and c["successes"] in (0, 1) for c in record["cells"])
    assert set(record["summary"]) == {"none", "trajectory"}
    table = (out / "table1.md").read_text()
    assert "1.00 ± 0.00" in table.split("| none |")[1]  # the paper's static-task figure beside ours
    assert "| trajectory |" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("task", "message"),
    [
        ("folding", "unknown task 'folding'; known tasks: diagonal-fold"),
        ("dynacloth/SidewaysFold-v0", "--version"),
    ],
)
def test_table1_refuses_unknown_tasks_as_the_other_commands_do(task, message, tmp_path, capsys) -> None:
    with pytest.raises(SystemExit):
        main(["table1", "--tasks", task, "--out", str(tmp_path / "t")])
    assert message in capsys.readouterr().err
    assert not (tmp_path / "t").exists()


def test_summary_is_mean_and_std_over_repeats() -> None:
    cells = [Cell("sideways-fold", "speed", r, s, 10, 1.0) for r, s in enumerate((2, 4, 6))]
    summary = summarise(cells)["speed"]["sideways-fold"]
    assert summary["mean"] == pytest.approx(0.4)
    assert summary["std"] == pytest.approx(0.163299, rel=1e-4)
    assert "0.40 ± 0.16 / 0.41 ± 0.07" in markdown_table(cells)


def test_a_task_played_in_some_modes_only_is_marked_in_the_others() -> None:
    cells = [Cell("diagonal-fold", mode, 0, 5, 10, 1.0) for mode in ("none", "speed")]
    cells.append(Cell("place-on-table", "none", 0, 4, 10, 1.0))
    table = markdown_table(cells)
    assert "| none | 0.50 ± 0.00 / 1.00 ± 0.00 | 0.40 ± 0.00 / 0.52 ± 0.04 |" in table
    assert "| speed | 0.50 ± 0.00 / 0.99 ± 0.01 | not played / 0.41 ± 0.06 |" in table


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"episodes": 0}, "episodes"),
        ({"modes": ("fast",)}, "modes"),
        ({"tasks": ("x",)}, "tasks"),
        ({"motion": "tight-swing"}, "motion: dynacloth/DiagonalFold-v2 has no reference motion"),
        ({"motion": "tight-swing", "tasks": ("sideways-fold",), "version": "v0"}, "SidewaysFold-v0 has no"),
    ],
)
def test_bad_table1_config_is_refused(kwargs, message) -> None:
    with pytest.raises(ValueError, match=message):
        Table1Config(**kwargs)


def test_merge_replaces_only_the_cells_played_again() -> None:
    config = Table1Config(episodes=10, repeats=2, tasks=("diagonal-fold", "sideways-fold"), modes=("none",))
    kept = [Cell(t, "none", r, 5, 10, 1.0) for t in ("diagonal-fold", "sideways-fold") for r in range(2)]
    played = [Cell("diagonal-fold", "none", r, 10, 10, 2.0) for r in range(2)]
    merged_config, cells = merge_tables((config, kept), (config, played))
    assert [(c.task, c.repeat, c.successes) for c in cells] == [
        ("diagonal-fold", 0, 10),
        ("diagonal-fold", 1, 10),
        ("sideways-fold", 0, 5),
        ("sideways-fold", 1, 5),
    ]
    assert merged_config.tasks == ("diagonal-fold", "sideways-fold")


def test_update_keeps_the_other_tasks_cells(tmp_path) -> None:
    out = tmp_path / "table1"
    kept = Table1Config(episodes=1, repeats=1, tasks=("sideways-fold",), modes=("none",))
    write_table1(out, kept, [Cell("sideways-fold", "none", 0, 0, 1, 3.0)])
    argv = ["table1", "--episodes", "1", "--repeats", "1", "--modes", "none", "--no-progress"]
    assert main([*argv, "--tasks", "diagonal-fold", "--out", str(out), "--update"]) == 0
    config, cells = read_table1(out)
    assert config.tasks == ("diagonal-fold", "sideways-fold")
    assert [(c.task, c.seconds == 3.0) for c in cells] == [("diagonal-fold", False), ("sideways-fold", True)]
    assert "sideways-fold" in (out / "table1.md").read_text()


@pytest.mark.parametrize("flag", ["--update", "--resume"])
def test_a_table_of_other_episodes_is_refused_before_playing(flag, tmp_path, capsys) -> None:
    out = tmp_path / "table1"
    write_table1(out, Table1Config(episodes=5, repeats=1, modes=("none",)), [])
    before = (out / "table1.json").read_text()
    argv = ["table1", "--episodes", "1", "--repeats", "1", "--tasks", "diagonal-fold", "--no-progress"]
    assert main([*argv, "--out", str(out), flag]) == 2
    assert "episodes=5" in capsys.readouterr().err
    assert (out / "table1.json").read_text() == before


def test_a_table_of_another_motion_is_refused_and_says_which_motion(tmp_path, capsys) -> None:
    out = tmp_path / "table1"
    tight = Table1Config(
        episodes=1,
        repeats=1,
        tasks=("sideways-fold",),
        modes=("none",),
        motion="tight-swing",
    )
    write_table1(out, tight, [Cell("sideways-fold", "none", 0, 1, 1, 3.0)])
    assert "v2, demonstrator motion tight-swing;" in (out / "table1.md").read_text()
    argv = ["table1", "--episodes", "1", "--repeats", "1", "--tasks", "sideways-fold", "--modes", "none"]
    assert main([*argv, "--out", str(out), "--resume", "--no-progress"]) == 2
    assert "motion='tight-swing'" in capsys.readouterr().err


def test_a_table_written_before_motions_were_named_reads_as_the_swing(tmp_path) -> None:
    out = tmp_path / "table1"
    write_table1(out, Table1Config(episodes=1, repeats=1, tasks=("sideways-fold",), modes=("none",)), [])
    record = json.loads((out / "table1.json").read_text())
    del record["config"]["motion"]
    (out / "table1.json").write_text(json.dumps(record))
    assert read_table1(out)[0].motion == "swing"


class _Interrupted(Exception):
    pass


def test_an_interrupted_table_keeps_its_cells_and_resume_plays_only_the_rest(tmp_path, monkeypatch) -> None:
    import dynacloth.experiments.table1 as table1

    out = tmp_path / "table1"
    asked: list[tuple[str, str, int]] = []

    def play(task, mode, repeat, config, partial_dir=None, fail_at=None):
        asked.append((task, mode, repeat))
        if (mode, repeat) == fail_at:
            raise _Interrupted
        return Cell(task, mode, repeat, repeat + 1, config.episodes, 1.0)

    argv = ["table1", "--episodes", "4", "--repeats", "2", "--tasks", "diagonal-fold", "--no-progress"]
    argv += ["--modes", "none", "speed", "--out", str(out), "--resume"]
    monkeypatch.setattr(table1, "play_cell", lambda *job: play(*job, fail_at=("speed", 1)))
    with pytest.raises(_Interrupted):
        main(argv)
    config, cells = read_table1(out)
    assert [(c.mode, c.repeat) for c in cells] == [("none", 0), ("none", 1), ("speed", 0)]
    assert "Incomplete: 3 of 4 cells played" in (out / "table1.md").read_text()

    asked.clear()
    monkeypatch.setattr(table1, "play_cell", lambda *job: play(*job))
    assert main(argv) == 0
    assert asked == [("diagonal-fold", "speed", 1)]
    record = json.loads((out / "table1.json").read_text())
    assert [(c["mode"], c["repeat"], c["successes"]) for c in record["cells"]] == [
        ("none", 0, 1),
        ("none", 1, 2),
        ("speed", 0, 1),
        ("speed", 1, 2),
    ]
    assert record["missing_cells"] == 0
    assert "Incomplete" not in (out / "table1.md").read_text()


def test_cells_played_side_by_side_are_written_in_table_order(tmp_path) -> None:
    out = tmp_path / "table1"
    argv = ["table1", "--episodes", "1", "--repeats", "2", "--tasks", "diagonal-fold", "--modes", "none"]
    assert main([*argv, "--workers", "2", "--no-progress", "--out", str(out)]) == 0
    _, cells = read_table1(out)
    assert [(c.mode, c.repeat, c.episodes) for c in cells] == [("none", 0, 1), ("none", 1, 1)]


def test_a_cell_killed_midway_goes_on_from_its_last_chunk(tmp_path, monkeypatch) -> None:
    import dynacloth.demos.recording as recording
    import dynacloth.experiments.table1 as table1

    config = Table1Config(episodes=2, repeats=1, tasks=("diagonal-fold",), modes=("speed",), version="v0")
    whole = table1.play_cell("diagonal-fold", "speed", 0, config)
    monkeypatch.setattr(table1, "CHUNK_EPISODES", 1)
    real, calls = recording.record_episodes, []

    def record(*args, **kwargs):
        calls.append(kwargs["first_try"])
        if len(calls) == 2 and stop:
            raise _Interrupted
        return real(*args, **kwargs)

    monkeypatch.setattr(recording, "record_episodes", record)
    stop = True
    with pytest.raises(_Interrupted):
        table1.play_cell("diagonal-fold", "speed", 0, config, tmp_path)
    progress = json.loads((tmp_path / "diagonal-fold_speed_0.json").read_text())
    assert progress["played"] == 1
    stop = False
    calls.clear()
    resumed = table1.play_cell("diagonal-fold", "speed", 0, config, tmp_path)
    assert calls == [1]  # the first episode was not played again
    assert resumed.successes == whole.successes and resumed.episodes == 2
    # Progress made with other options is not taken up.
    other = Table1Config(
        episodes=2, repeats=1, tasks=("diagonal-fold",), modes=("speed",), version="v0", seed=1
    )
    calls.clear()
    table1.play_cell("diagonal-fold", "speed", 0, other, tmp_path)
    assert calls == [0, 1]


def test_a_finished_table_leaves_no_progress_files(tmp_path) -> None:
    out = tmp_path / "table1"
    argv = ["table1", "--episodes", "1", "--repeats", "1", "--tasks", "diagonal-fold", "--modes", "none"]
    (out / "cells-in-progress").mkdir(parents=True)
    (out / "cells-in-progress" / "diagonal-fold_none_0.json").write_text("{}")  # from an abandoned table
    assert main([*argv, "--no-progress", "--out", str(out)]) == 0
    assert not (out / "cells-in-progress").exists()
