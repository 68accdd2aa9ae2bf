"""Epoch time of the training loop on a cloth task, for several agent settings side by side in one run.

Each setting plays one shortened epoch of the paper's schedule (``--cycles`` cycles of 1 training
episode + 40 updates of batch 1024 (896 + 128 demo rows) on 4 x 256 networks, then 10 test episodes)
and prints its wall time, the busy time of its parts (collection, learning, test; collection and
learning overlap when ``overlap_collection`` is on), the time inside env.step in this process (the
collector's and tester's are not counted), a full 20-cycle epoch extrapolated from it, and the ratio of
that to the first setting's. With ``overlap_test`` (a default) the epoch is timed in its steady state:
the previous epoch's 10 test episodes play in the tester process beside its cycles, and the epoch
ends when both are done; the extrapolation assumes the test beside every cycle (an upper bound), so
``--cycles 20`` measures the real figure.

A setting is ``NAME`` or ``NAME:field=value,field=value`` (DDPGConfig overrides); names:
  serial-fp32  the settings before overlap, bf16 and fused Adam (run_info.FIELDS_ADDED_LATER): float32,
               collection then learning, tests one at a time, as the authors ran it
  defaults     today's DDPGConfig defaults

    python benchmarks/train_speed.py [--task diagonal-fold] [--cycles 5]
        [--settings serial-fp32 defaults "defaults:precision=fp32" "defaults:overlap_collection=false"]

Run it on an otherwise idle machine: both cores are used by the overlapped settings.
"""

from __future__ import annotations

import argparse
import time
from typing import Any

import gymnasium as gym
import torch

import dynacloth  # noqa: F401
from dynacloth.agents.config import DDPGConfig, parse_overrides
from dynacloth.envs import task_entry
from dynacloth.replay.episode import concatenate_episodes
from dynacloth.training.loop import Trainer, epoch_row
from dynacloth.training.run_info import FIELDS_ADDED_LATER
from dynacloth.training.train import build_trainer

PRESETS: dict[str, dict[str, Any]] = {
    "serial-fp32": dict(FIELDS_ADDED_LATER),
    "defaults": {},
}


class TimedEnv(gym.Wrapper):
    """Accumulates the wall time spent inside step(), and counts the steps."""

    def __init__(self, env: gym.Env) -> None:
        super().__init__(env)
        self.step_seconds = 0.0
        self.steps = 0

    def step(self, action):
        start = time.perf_counter()
        out = self.env.step(action)
        self.step_seconds += time.perf_counter() - start
        self.steps += 1
        return out


def parse_setting(text: str) -> dict[str, Any]:
    name, _, overrides = text.partition(":")
    if name not in PRESETS:
        raise SystemExit(f"unknown setting {name!r}: choose from {sorted(PRESETS)}")
    return {**PRESETS[name], **parse_overrides([o for o in overrides.split(",") if o])}


def time_epoch(env_id: str, values: dict[str, Any], cycles: int) -> dict[str, float]:
    config = DDPGConfig(method="ddpg-demo-her", n_cycles=cycles, **values)
    torch.set_num_threads(config.torch_threads or torch.get_num_threads())
    torch.manual_seed(config.seed)
    envs = [TimedEnv(gym.make(env_id)) for _ in range(max(config.n_rollout_envs, config.n_test_envs))]
    warm_up = build_trainer(config, envs, demos=None)
    # Demo rows are sampled from a few exploring episodes: sampling costs the same as from real demos.
    demos = [warm_up.collect(10_000 + i) for i in range(2)]
    trainer = build_trainer(config, envs, demos=concatenate_episodes(demos))
    trainer.collect(10_002)  # the agent's buffer needs an episode before the first batch
    if config.overlap_collection:
        for collector in trainer.start_collectors():
            collector.wait_ready()  # a one-off cost of a run, not of an epoch
    if config.overlap_test:
        trainer.submit_test(0)
        trainer.finish_test()  # starting the tester is a one-off cost of a run, too
    for env in envs:
        env.step_seconds, env.steps = 0.0, 0
    row = overlapped_epoch(trainer) if config.overlap_test else trainer.run_epoch(0)
    physics = sum(env.step_seconds for env in envs)
    physics_steps = sum(env.steps for env in envs)
    trainer.close()
    for env in envs:
        env.close()
    if config.overlap_test:
        per_cycle, test_part = row["time/epoch_s"] / cycles, 0.0
    else:
        per_cycle, test_part = (row["time/epoch_s"] - row["time/test_s"]) / cycles, row["time/test_s"]
    return {
        "precision": trainer.agent.precision,
        "epoch": row["time/epoch_s"],
        "collect": row["time/collect_s"],
        "learn": row["time/learn_s"],
        "test": row["time/test_s"],
        "physics": physics,
        "physics_steps": physics_steps,
        "updates_per_s": cycles * config.n_batches / row["time/learn_s"],
        "full_epoch": per_cycle * DDPGConfig.n_cycles + test_part,
    }


def overlapped_epoch(trainer: Trainer) -> dict[str, float]:
    """One epoch as overlap_test plays it once a run is under way: an earlier epoch's test (here, a test
    of the same policy) in the tester beside the cycles; its wall time ends when both are done."""
    start = time.perf_counter()
    trainer.submit_test(0)
    training = trainer.train_epoch(0)
    test, _ = trainer.finish_test()
    return {**epoch_row(training, test, test_overlapped=True), "time/epoch_s": time.perf_counter() - start}


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--task", default="diagonal-fold", help="task name or Gymnasium id")
    parser.add_argument("--cycles", type=int, default=5, help="cycles of the shortened epoch")
    parser.add_argument("--settings", nargs="+", default=["serial-fp32", "defaults"])
    args = parser.parse_args()
    task = task_entry(args.task)
    print(f"{task.env_id}: {args.cycles} cycles + 10 test episodes per setting; times in seconds")
    header = (
        f"{'setting':44s} {'prec':>5s} {'epoch':>6s} {'collect':>7s} {'learn':>6s} {'test':>5s} "
        f"{'physics':>7s} {'upd/s':>6s} {'20-cycle epoch':>14s} {'ratio':>6s}"
    )
    print(header)
    baseline = None
    for text in args.settings:
        t = time_epoch(task.env_id, parse_setting(text), args.cycles)
        baseline = baseline or t["full_epoch"]
        print(
            f"{text:44s} {t['precision']:>5s} {t['epoch']:6.1f} {t['collect']:7.1f} {t['learn']:6.1f} "
            f"{t['test']:5.1f} {t['physics']:7.1f} {t['updates_per_s']:6.1f} {t['full_epoch']:14.1f} "
            f"{t['full_epoch'] / baseline:6.2f}"
        )


if __name__ == "__main__":
    main()
