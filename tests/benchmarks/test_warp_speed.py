"""The warp speed benchmark runs on Warp's CPU device on a tiny budget and prints every figure."""

from __future__ import annotations

import re

import pytest

from tests.script_module import load_script

pytest.importorskip("mujoco_warp")


def test_the_benchmark_prints_speed_memory_and_ratio_per_size(capsys) -> None:
    benchmark = load_script("benchmarks/warp_speed.py")
    results = benchmark.main(
        [
            "--device",
            "cpu",
            "--tasks",
            "diagonal-fold",
            "--sizes",
            "1",
            "2",
            "--steps",
            "2",
            "--cpu-steps",
            "4",
        ]
    )
    out = capsys.readouterr().out
    rows = [line.split() for line in out.splitlines() if re.match(r"\s+[12]\s+\d", line)]
    assert [row[0] for row in rows] == ["1", "2"]
    row = results["diagonal-fold"]
    assert row["warp1"] > 0 and row["warp2"] > 0 and row["cpu"] > 0
    # Every world holds its own state: two worlds take more device memory than one.
    assert row["mb_per_world2"] * 2 > row["mb_per_world1"]
