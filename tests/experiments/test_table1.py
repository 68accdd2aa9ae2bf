"""The table1 command end to end on a tiny budget, and its summary arithmetic."""

from __future__ import annotations

import json

import pytest

from dynacloth.cli import main
from dynacloth.experiments.table1 import Cell, Table1Config, markdown_table, summarise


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


def test_summary_is_mean_and_std_over_repeats() -> None:
    cells = [Cell("sideways-fold", "speed", r, s, 10, 1.0) for r, s in enumerate((2, 4, 6))]
    summary = summarise(cells)["speed"]["sideways-fold"]
    assert summary["mean"] == pytest.approx(0.4)
    assert summary["std"] == pytest.approx(0.163299, rel=1e-4)
    assert "0.40 ± 0.16 / 0.41 ± 0.07" in markdown_table(cells)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [({"episodes": 0}, "episodes"), ({"modes": ("fast",)}, "modes"), ({"tasks": ("x",)}, "tasks")],
)
def test_bad_table1_config_is_refused(kwargs, message) -> None:
    with pytest.raises(ValueError, match=message):
        Table1Config(**kwargs)
