"""What cheaper physics settings buy, and whether the scripted demonstrators still succeed with them.

For each setting and task: the demonstrator (no randomisation, the recordings' 10 % action noise) plays
the same seeds; printed are its success rate, the median worst goal distance and the wall time per
control step, with the speed-up against the defaults measured in the same run.

    python benchmarks/physics_settings.py [--episodes 10] [--settings default tol1e-6 ...]
"""

from __future__ import annotations

import argparse
import dataclasses
import time

import gymnasium as gym
import numpy as np

import dynacloth  # noqa: F401
from dynacloth.demos.demonstrators import scripted_demonstrator
from dynacloth.demos.recording import ACTION_NOISE
from dynacloth.envs import task_entry
from dynacloth.envs.base import goal_distance
from dynacloth.sim.config import WorldConfig

SETTINGS: dict[str, dict[str, dict]] = {
    "default": {},
    "tol1e-6": {"physics": {"solver_tolerance": 1e-6}},
    "tol1e-5": {"physics": {"solver_tolerance": 1e-5}},
    "tol1e-6-it30": {"physics": {"solver_tolerance": 1e-6, "solver_iterations": 30}},
    "no-self-collision": {"cloth": {"self_collision": False}},
    "dt5ms-x4": {"physics": {"timestep": 0.005, "substeps": 4}},
}


def world_config(env_id: str, changes: dict[str, dict]) -> WorldConfig:
    base = gym.make(env_id).unwrapped.world_config
    sections = {name: dataclasses.replace(getattr(base, name), **values) for name, values in changes.items()}
    return dataclasses.replace(base, **sections)


def play(task_name: str, changes: dict[str, dict], seeds: range) -> tuple[float, float, float]:
    """(success rate, median worst goal distance in m, seconds per control step)."""
    task = task_entry(task_name)
    env = gym.make(task.env_id, world_config=world_config(task.env_id, changes))
    demonstrator = scripted_demonstrator(task.env_id)
    successes, worst, seconds, steps = [], [], 0.0, 0
    for seed in seeds:
        rng = np.random.default_rng(seed)
        obs, _ = env.reset(seed=seed)
        motion = demonstrator(rng)
        motion.reset(env.unwrapped)
        truncated, info = False, {}
        while not truncated:
            action = motion().astype(np.float64)
            action[:3] += rng.normal(0.0, ACTION_NOISE, size=3)
            start = time.perf_counter()
            obs, _, _, truncated, info = env.step(np.clip(action, -1.0, 1.0))
            seconds += time.perf_counter() - start
            steps += 1
        successes.append(info["is_success"])
        worst.append(goal_distance(obs["achieved_goal"], obs["desired_goal"]).max())
    env.close()
    return float(np.mean(successes)), float(np.median(worst)), seconds / steps


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--episodes", type=int, default=10)
    parser.add_argument("--tasks", nargs="+", default=["diagonal-fold", "sideways-fold", "place-on-table"])
    parser.add_argument("--settings", nargs="+", default=list(SETTINGS), choices=list(SETTINGS))
    args = parser.parse_args()
    print(f"{'task':<16} {'setting':<18} {'success':>8} {'median worst':>13} {'ms/step':>8} {'speed-up':>9}")
    for task in args.tasks:
        reference = None
        for name in args.settings:
            success, worst, per_step = play(task, SETTINGS[name], range(args.episodes))
            reference = reference or per_step
            print(
                f"{task:<16} {name:<18} {success:>8.2f} {100 * worst:>11.1f}cm {1000 * per_step:>8.2f} "
                f"{reference / per_step:>8.2f}x",
                flush=True,
            )


if __name__ == "__main__":
    main()
