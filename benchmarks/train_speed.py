"""Throughput of the training loop on a cloth task: env steps/s, gradient updates/s, and where time goes.

Runs a few cycles of the paper's schedule (1 training episode + 40 updates of batch 1024, 4 x 256
networks) and splits wall time into physics (inside env.step), the rest of collection (policy inference,
noise, buffer and normaliser updates) and learning (sampling HER batches + gradient steps).

    python benchmarks/train_speed.py [--task diagonal-fold] [--cycles 3] [--torch-threads 1]
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym

import dynacloth  # noqa: F401
from dynacloth.agents.config import DDPGConfig
from dynacloth.envs import task_entry
from dynacloth.training.train import build_trainer


class TimedEnv(gym.Wrapper):
    """Accumulates the wall time spent inside step()."""

    def __init__(self, env: gym.Env) -> None:
        super().__init__(env)
        self.step_seconds = 0.0

    def step(self, action):
        start = time.perf_counter()
        out = self.env.step(action)
        self.step_seconds += time.perf_counter() - start
        return out


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--task", default="diagonal-fold")
    parser.add_argument("--cycles", type=int, default=3)
    parser.add_argument("--torch-threads", type=int, default=1)
    args = parser.parse_args()
    task = task_entry(args.task)
    config = DDPGConfig(method="ddpg-her", torch_threads=args.torch_threads)
    import torch

    torch.set_num_threads(args.torch_threads)
    env = TimedEnv(gym.make(task.env_id))
    trainer = build_trainer(config, [env], demos=None)
    trainer.collect(0)  # warm-up: the buffer needs an episode before the first batch
    env.step_seconds = 0.0
    collect = learn = 0.0
    for cycle in range(1, args.cycles + 1):
        start = time.perf_counter()
        trainer.collect(cycle)
        middle = time.perf_counter()
        trainer.learn()
        collect += middle - start
        learn += time.perf_counter() - middle
    steps = args.cycles * task.horizon
    updates = args.cycles * config.n_batches
    total = collect + learn
    print(f"{task.name}, {args.cycles} cycles, batch {config.batch_size}, torch threads {args.torch_threads}")
    print(f"env steps/s while collecting: {steps / collect:8.1f}")
    print(f"gradient updates/s:           {updates / learn:8.1f}")
    print(f"env steps/s overall:          {steps / total:8.1f}")
    print(
        f"time share: physics {env.step_seconds / total:.0%}, other collection "
        f"{(collect - env.step_seconds) / total:.0%}, learning {learn / total:.0%}"
    )


if __name__ == "__main__":
    main()
