"""The cloth fidelity benchmark runs on a tiny budget and parses the configurations it is given."""

from __future__ import annotations

import re

import pytest

from dynacloth.sim.versions import physics_preset
from tests.script_module import load_script


def load_benchmark():
    return load_script("benchmarks/cloth_fidelity.py")


def test_a_configuration_is_a_version_with_fields_changed() -> None:
    benchmark = load_benchmark()
    candidate = benchmark.parse_candidate("v1:cloth.mass=0.02,physics.substeps=5,cloth.self_collision=false")
    expected = physics_preset("v1")
    assert candidate.version == "v1"
    assert candidate.config.cloth.mass == 0.02 and candidate.config.physics.substeps == 5
    assert candidate.config.cloth.self_collision is False
    assert candidate.config.table == expected.table
    with pytest.raises(ValueError, match="cloth.colour=red"):
        benchmark.parse_candidate("v1:cloth.colour=red")


def test_the_benchmark_prints_every_figure_on_a_tiny_budget(capsys) -> None:
    load_benchmark().main(["--configs", "v1", "--episodes", "2", "--tasks", "sideways-fold"])
    out = capsys.readouterr().out
    assert re.search(r"150 g/m\^2, bending rigidity 2\.6e-05 N m .* hanging at rest: \d+\.\d % strain", out)
    row = next(line for line in out.splitlines() if line.strip().startswith("sideways-fold"))
    numbers = [float(x) for x in re.findall(r"\d+\.\d+", row)]
    assert len(numbers) == 5 and numbers[-1] == 1.0  # strain, success, spread, ms/step, cost ratio 1.00x
