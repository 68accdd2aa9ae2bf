"""The training-speed benchmark times an epoch of each setting, the overlapped test included."""

from __future__ import annotations

from tests.script_module import load_script
from tests.toy_goal_env import register_toy_env


def test_each_setting_gets_its_epoch_and_split_timed() -> None:
    benchmark = load_script("benchmarks/train_speed.py")
    env_id = register_toy_env()
    serial = benchmark.time_epoch(env_id, benchmark.parse_setting("serial-fp32"), cycles=2)
    overlapped = benchmark.time_epoch(env_id, benchmark.parse_setting("defaults"), cycles=2)
    for timing in (serial, overlapped):
        assert timing["epoch"] > 0 and timing["learn"] > 0 and timing["test"] > 0 and timing["collect"] > 0
        assert timing["full_epoch"] > timing["epoch"]  # 20 cycles take longer than 2
    # In line, the test is part of the epoch; overlapped, it runs beside the cycles.
    assert serial["epoch"] >= serial["test"]
    # The tester's and the collector's steps are not in this process (counted, not timed: timings of a
    # shared machine are noise).
    assert 0 < overlapped["physics_steps"] < serial["physics_steps"]
