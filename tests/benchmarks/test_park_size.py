"""The parking benchmark parks a real run folder, restores it and prints the sizes."""

from __future__ import annotations

from dynacloth.training.train import train
from tests.script_module import load_script
from tests.toy_goal_env import register_toy_env, tiny_config


def test_it_prints_the_parked_sizes_of_a_run(tmp_path, capsys) -> None:
    train(register_toy_env(), tiny_config(n_epochs=1, n_cycles=2), tmp_path / "run", progress_bar=False)
    ratio = load_script("benchmarks/park_size.py").main([str(tmp_path / "run")])
    out = capsys.readouterr().out
    assert "4 episodes in the buffer" in out
    assert "new episodes files: [])" in out  # the second parking had nothing new to write
    # Tiny toy arrays are smaller raw than lzma's headers: the ratio is printed, not judged here.
    assert f"packed ({ratio:.2f})" in out
