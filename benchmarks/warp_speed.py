"""Throughput of the MuJoCo Warp backend against N, beside the CPU backend on the same machine.

For each task, in one run: the CPU backend (ClothVectorEnv, one world per core on as many threads), then
the warp backend at each N: control steps per second summed over worlds, device memory per world (the
bytes of MuJoCo Warp's per-world arrays), and the ratio to the CPU backend. Random actions, as in
vector_speed.py; a world that diverges is reset on the next step, as in training. The first warp build
also prints its set-up time (kernel compilation when Warp's cache is cold, CUDA graph capture).

    python benchmarks/warp_speed.py --device cuda --sizes 1 256 4096 16384
    python benchmarks/warp_speed.py --device cpu --sizes 1 4 --steps 5      # Warp's CPU device, for checks
"""

from __future__ import annotations

import argparse
import json
import os
import time
from typing import Any

import gymnasium as gym
import numpy as np
import warp as wp

import dynacloth  # noqa: F401
from dynacloth.envs import task_entry
from dynacloth.envs.vector import ClothVectorEnv


def steps_per_second(envs: gym.vector.VectorEnv, steps: int, seed: int) -> float:
    """World-steps per second over ``steps`` batched steps after one warm-up step."""
    envs.reset(seed=seed)
    rng = np.random.default_rng(seed)
    actions = rng.uniform(-1.0, 1.0, size=(steps + 1, *envs.action_space.shape)).astype(np.float32)
    envs.step(actions[0])
    wp.synchronize()
    start = time.perf_counter()
    for action in actions[1:]:
        envs.step(action)
    wp.synchronize()
    return envs.num_envs * steps / (time.perf_counter() - start)


def device_bytes(obj: Any, seen: set[int] | None = None) -> int:
    """Bytes of every Warp array reachable from ``obj``'s attributes (MuJoCo Warp's Data and its parts)."""
    seen = set() if seen is None else seen
    if id(obj) in seen:
        return 0
    seen.add(id(obj))
    if isinstance(obj, wp.array):
        return int(obj.capacity or 0)
    if not hasattr(obj, "__dict__") and not hasattr(obj, "__dataclass_fields__"):
        return 0
    fields = vars(obj) if hasattr(obj, "__dict__") else {}
    return sum(device_bytes(value, seen) for value in fields.values())


def main(argv: list[str] | None = None) -> dict[str, dict[str, float]]:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--tasks", nargs="+", default=["diagonal-fold", "sideways-fold", "place-on-table"])
    parser.add_argument("--device", default="cuda" if wp.is_cuda_available() else "cpu")
    parser.add_argument("--sizes", nargs="+", type=int, default=None, help="numbers of worlds")
    parser.add_argument("--steps", type=int, default=20, help="batched control steps per measurement")
    parser.add_argument("--cpu-steps", type=int, default=200, help="world-steps of the CPU backend")
    parser.add_argument("--json", default=None, help="also write the figures to this file")
    args = parser.parse_args(argv)
    sizes = args.sizes or ([1, 16, 256, 1024, 4096, 16384] if args.device.startswith("cuda") else [1, 4])
    cores = os.cpu_count() or 1
    print(f"warp backend on {wp.get_device(args.device)}; CPU backend on {cores} cores")
    results: dict[str, dict[str, float]] = {}
    for name in args.tasks:
        task = task_entry(name)
        cpu = ClothVectorEnv(task.env_id, cores, num_threads=cores)
        row: dict[str, float] = {"cpu": steps_per_second(cpu, max(1, args.cpu_steps // cores), 0)}
        cpu.close()
        print(f"\n{task.env_id}: CPU backend {row['cpu']:.0f} steps/s ({cores} worlds on {cores} threads)")
        print(f"{'N':>6} {'steps/s':>10} {'MB/world':>9} {'vs CPU':>8}")
        for n in sizes:
            start = time.perf_counter()
            envs = gym.make_vec(
                task.env_id,
                num_envs=n,
                vectorization_mode="vector_entry_point",
                backend="warp",
                device=args.device,
            )
            if "setup_s" not in row:
                envs.reset(seed=0)
                envs.step(np.zeros(envs.action_space.shape, dtype=np.float32))
                wp.synchronize()
                row["setup_s"] = time.perf_counter() - start
                print(f"  (first build, reset and step: {row['setup_s']:.1f} s)")
            speed = steps_per_second(envs, args.steps, 0)
            per_world_mb = device_bytes(envs.unwrapped.worlds.data) / n / 2**20
            row[f"warp{n}"], row[f"mb_per_world{n}"] = speed, per_world_mb
            print(f"{n:>6} {speed:>10.0f} {per_world_mb:>9.2f} {speed / row['cpu']:>7.2f}x")
            envs.close()
        results[task.name] = row
    if args.json:
        with open(args.json, "w") as handle:
            json.dump(results, handle, indent=2)
    return results


if __name__ == "__main__":
    main()
