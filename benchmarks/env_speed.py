"""Control steps per second of each task, against bare MuJoCo physics on the same trajectory.

For each task the environment runs episodes of random actions while every physics substep's gripper
targets and grasp switches are recorded; the bare-physics pass then replays exactly that trajectory with
plain ``mj_step`` calls from the same initial state (same contacts, same solver work). The difference is
what the environment adds: action checks, gripper integration, grasp logic, stability checks and
observations. Blocks alternate env / raw so that machine noise hits both alike.

    python benchmarks/env_speed.py [--steps 600] [--repeats 3]
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import mujoco
import numpy as np

import dynacloth  # noqa: F401
from dynacloth.envs import LATEST_TASKS


def time_env(env, steps: int, seed: int) -> tuple[float, np.ndarray, list[np.ndarray], list[np.ndarray]]:
    """Run ``steps`` random steps; return seconds, the initial state and the per-substep inputs."""
    env.reset(seed=seed)
    env.action_space.seed(seed)
    model, data = env.world.model, env.world.data
    spec = mujoco.mjtState.mjSTATE_INTEGRATION
    initial = np.empty(mujoco.mj_stateSize(model, spec))
    mujoco.mj_getState(model, data, initial, spec)
    actions = [env.action_space.sample() for _ in range(steps)]
    mocaps, eqs = [], []
    original_step = mujoco.mj_step

    def recording_step(m, d, nstep=1):
        mocaps.append(d.mocap_pos.copy())
        eqs.append(d.eq_active.copy())
        original_step(m, d, nstep)

    # Record on a separate pass so the timed pass runs the real, unpatched code.
    mujoco.mj_step = recording_step
    try:
        for action in actions:
            _, _, _, truncated, _ = env.step(action)
            if truncated:
                break
    finally:
        mujoco.mj_step = original_step
    env.reset(seed=seed)
    start = time.perf_counter()
    for action in actions[: len(mocaps) // env.world_config.physics.substeps]:
        env.step(action)
    elapsed = time.perf_counter() - start
    return elapsed, initial, mocaps, eqs


def time_raw(env, initial: np.ndarray, mocaps: list[np.ndarray], eqs: list[np.ndarray]) -> float:
    model = env.world.model
    data = mujoco.MjData(model)
    mujoco.mj_setState(model, data, initial, mujoco.mjtState.mjSTATE_INTEGRATION)
    start = time.perf_counter()
    for mocap, eq in zip(mocaps, eqs, strict=False):
        data.mocap_pos[:] = mocap
        data.eq_active[:] = eq
        mujoco.mj_step(model, data)
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--steps", type=int, default=600, help="control steps per timed block")
    parser.add_argument("--repeats", type=int, default=3, help="alternating env/raw blocks per task")
    args = parser.parse_args()
    print(f"mujoco {mujoco.__version__}; {args.repeats} x {args.steps} control steps per task\n")
    print(f"{'task':<16}{'env steps/s':>12}{'raw steps/s':>12}{'env/raw time':>14}{'physics ms/step':>17}")
    for task in LATEST_TASKS:
        env = gym.make(task.env_id).unwrapped
        substeps = env.world_config.physics.substeps
        env_time = raw_time = 0.0
        n_steps = 0
        for repeat in range(args.repeats):
            elapsed, initial, mocaps, eqs = time_env(env, args.steps, seed=repeat)
            env_time += elapsed
            raw_time += time_raw(env, initial, mocaps, eqs)
            n_steps += len(mocaps) // substeps
        print(
            f"{task.name:<16}{n_steps / env_time:>12.0f}{n_steps / raw_time:>12.0f}"
            f"{env_time / raw_time:>14.3f}{1000 * raw_time / n_steps:>17.2f}"
        )


if __name__ == "__main__":
    main()
