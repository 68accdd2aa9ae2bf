"""The peer benchmark plays the same drop-and-swing in PyBullet and in our world and prints the ratio."""

from __future__ import annotations

import re

import pytest

from tests.script_module import load_script

pytest.importorskip("pybullet")


def test_both_engines_drop_and_swing_the_cloth(capsys) -> None:
    results = load_script("benchmarks/peer_speed.py").main(["--repeats", "1"])
    out = capsys.readouterr().out
    assert re.search(r"PyBullet / dynacloth wall time: \d+\.\d\dx", out)
    for figures in results.values():
        assert figures.wall_per_sim_second > 0
        # Both cloths came to rest on the table top (within a few node radii) and held together.
        assert 0.0 < figures.landed_centre_height < 0.02
        assert figures.max_stretch < 1.0
    # The v1 cloth's edges are near-inextensible in a swing (see "The cloth world").
    assert results["dynacloth (MuJoCo)"].max_stretch < 0.1
