"""Throughput of the batched cloth worlds: control steps per second summed over worlds.

For each task, in one run: a single env; ClothVectorEnv (threads around MuJoCo's GIL-free ``mj_step``) at
N worlds with 1 and 2 threads; Gymnasium's AsyncVectorEnv (one process per world) at the same N; and the
ratios vector/single and ours/AsyncVectorEnv. Random actions, the same number of world-steps in every
measurement. Then peak resident memory per world at the largest N, from fresh subprocesses.

    python benchmarks/vector_speed.py [--tasks diagonal-fold] [--sizes 1 4 16 64] [--world-steps 2000]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time

import gymnasium as gym
import numpy as np

import dynacloth  # noqa: F401
from dynacloth.envs import task_entry
from dynacloth.envs.vector import ClothVectorEnv


def steps_per_second(envs, world_steps: int, seed: int) -> float:
    """World-steps per second over about ``world_steps`` steps summed over the envs' worlds."""
    n = getattr(envs, "num_envs", 1)
    envs.reset(seed=seed)
    rng = np.random.default_rng(seed)
    space = envs.action_space
    steps = max(2, world_steps // n)
    actions = rng.uniform(-1.0, 1.0, size=(steps, *space.shape)).astype(np.float32)
    envs.step(actions[0])  # warm-up (first contacts, thread start)
    start = time.perf_counter()
    for action in actions[1:]:
        envs.step(action)
    return n * (steps - 1) / (time.perf_counter() - start)


def peak_rss_mb(env_id: str, n: int) -> float:
    """Peak resident memory (MB) of a fresh process that builds n worlds and steps them 5 times."""
    # VmHWM, not getrusage's ru_maxrss: the latter survives fork + exec, so a child of a large benchmark
    # process would report at least the parent's peak.
    code = (
        "import numpy as np, dynacloth\n"
        "from dynacloth.envs.vector import ClothVectorEnv\n"
        f"v = ClothVectorEnv({env_id!r}, {n}, num_threads=1)\n"
        "v.reset(seed=0)\n"
        "for _ in range(5): v.step(np.zeros(v.action_space.shape, dtype=np.float32))\n"
        "hwm = [l for l in open('/proc/self/status') if l.startswith('VmHWM')][0]\n"
        "print(int(hwm.split()[1]) / 1024)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return float(out.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--tasks", nargs="+", default=["diagonal-fold", "sideways-fold", "place-on-table"])
    parser.add_argument("--sizes", nargs="+", type=int, default=[1, 4, 16, 64])
    parser.add_argument("--world-steps", type=int, default=2000)
    parser.add_argument("--no-async", action="store_true", help="skip AsyncVectorEnv")
    parser.add_argument("--json", default=None, help="also write the figures to this file")
    args = parser.parse_args()
    results: dict[str, dict] = {}
    for name in args.tasks:
        task = task_entry(name)
        single = gym.make(task.env_id)
        row: dict[str, float] = {"single": steps_per_second(single, args.world_steps, 0)}
        single.close()
        print(f"\n{task.name}: single env {row['single']:.0f} steps/s")
        header = ("N", "1 thread", "2 threads", "async", "2thr/single", "2thr/async")
        print(" ".join(f"{h:>{w}}" for h, w in zip(header, (4, 10, 10, 10, 12, 11), strict=True)))
        for n in args.sizes:
            for threads in (1, 2):
                envs = ClothVectorEnv(task.env_id, n, num_threads=min(threads, n))
                row[f"vec{n}_t{threads}"] = steps_per_second(envs, args.world_steps, 0)
                envs.close()
            if not args.no_async:
                envs = gym.make_vec(task.env_id, num_envs=n, vectorization_mode="async")
                row[f"async{n}"] = steps_per_second(envs, args.world_steps, 0)
                envs.close()
            two, theirs = row[f"vec{n}_t2"], row.get(f"async{n}", float("nan"))
            print(
                f"{n:>4} {row[f'vec{n}_t1']:>10.0f} {two:>10.0f} {theirs:>10.0f} "
                f"{two / row['single']:>12.2f} {two / theirs:>11.2f}"
            )
        largest = max(args.sizes)
        base, big = peak_rss_mb(task.env_id, 1), peak_rss_mb(task.env_id, largest)
        row["rss_per_world_mb"] = (big - base) / max(1, largest - 1)
        print(
            f"peak RSS: {base:.1f} MB with 1 world, {big:.1f} MB with {largest}: "
            f"{1024 * row['rss_per_world_mb']:.0f} KB per extra world"
        )
        results[task.name] = row
    if args.json:
        with open(args.json, "w") as handle:
            json.dump(results, handle, indent=2)


if __name__ == "__main__":
    main()
