"""Success rate of each task's reference motions (fast swing vs slow carry) over a range of seeds.

    python scripts/check_dynamic.py [--episodes 20] [--tasks sideways-fold place-on-table] [--version v1]

This is the evidence behind "the dynamic tasks are dynamic": a slow pick-and-place inside the workspace
fails them, a fast swing can solve them; the static task is solved by its demonstrator's carry (0.5 m/s),
and up to v1 by the slow carry too (from v2 the slow carry drags the corner a fold leaves in place).
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import numpy as np

import dynacloth  # noqa: F401
from dynacloth.demos import motions
from dynacloth.envs import task_entry
from dynacloth.sim.versions import LATEST_VERSION, VERSIONS

SLOW_MOTIONS = {
    "diagonal-fold": {"slow carry": lambda: motions.diagonal_carry(speed=0.1)},
    "sideways-fold": {
        "slow carry (corner)": motions.sideways_quasi_static,
        "slow carry (edge midpoint)": lambda: motions.sideways_quasi_static(grasp_u=0.5),
    },
    "place-on-table": {"slow carry": motions.place_quasi_static},
}
"""The slow motions, the same in every version; each dynamic task's fast swing is its version's own."""


def success_rate(env_id: str, make_motion, seeds: range) -> tuple[float, float]:
    env = gym.make(env_id).unwrapped
    successes, worst = [], []
    for seed in seeds:
        env.reset(seed=seed)
        motion = make_motion()
        motion.reset(env)
        info = {}
        for _ in range(env.horizon):
            _, _, _, _, info = env.step(motion())
        successes.append(info["is_success"])
        worst.append(np.linalg.norm(env.world.node_positions(env.goal_nodes) - env.goal, axis=1).max())
    return float(np.mean(successes)), float(np.median(worst))


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--episodes", type=int, default=20)
    parser.add_argument("--tasks", nargs="+", default=list(SLOW_MOTIONS))
    parser.add_argument("--version", default=LATEST_VERSION, choices=VERSIONS)
    args = parser.parse_args()
    print(f"{'task':<16}{'motion':<28}{'success':>9}{'median worst distance':>24}")
    for name in args.tasks:
        task = task_entry(name, version=args.version)
        reference = motions.reference_motions(task.env_id)["swing"]
        swing = {"fast swing" if task.dynamic else "carry (0.5 m/s)": reference}
        for label, make_motion in {**swing, **SLOW_MOTIONS[task.name]}.items():
            start = time.perf_counter()
            rate, median = success_rate(task.env_id, make_motion, range(args.episodes))
            print(
                f"{task.name:<16}{label:<28}{rate:>9.2f}{100 * median:>20.1f} cm"
                f"   ({time.perf_counter() - start:.0f} s)",
                flush=True,
            )


if __name__ == "__main__":
    main()
