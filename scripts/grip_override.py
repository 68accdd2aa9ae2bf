"""Success of a trained folding policy when its grip command is rewritten before the env sees it.

Plays the first N episodes that `dynacloth evaluate RUN --seed SEED` plays (same reset seeds, noise-free
policy, one episode at a time) once for each mode and prints, per mode, the successes with a Wilson 95 %
interval and the episodes it solves and the unchanged policy does not (and the other way round):

  as-is   the policy's own command (> 0 closes the gripper): the figure `dynacloth evaluate` gives
  hold    always closed: the gripper never lets go of what it holds
  latch   a closed gripper stays closed until the command falls below -OPEN_BELOW (a sticky grip)

    python scripts/grip_override.py RUN [--modes as-is,hold,latch] [--open-below 0.5] [--episodes 100]
        [--seed 500] [--policy best|last|selected|FILE]

The policy was trained with its own grip, so a rewritten one is a probe, not a task: a policy that lets go
and then moves away drags the corner with it under `hold`. What it measures is how many failures letting
go (or a command that flips near 0) accounts for, before a task version with a sticky grip is trained.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch

import dynacloth  # noqa: F401  (registers the environments)
from dynacloth.training.checkpoint import load_policy
from dynacloth.training.evaluate import POLICY_NAMES, resolve_policy_file, wilson_interval
from dynacloth.training.rollout import EVAL_STREAM, env_horizon, episode_seed, run_episodes
from dynacloth.training.run_info import read_params

MODES = ("as-is", "hold", "latch")


class GripOverride(gym.Wrapper):
    """Rewrites the last action component, the grip, as `mode` says (MODES); the velocity is left as it is.
    Invariant for "latch": `closed` is the grip the env was last given, and a reset opens it."""

    def __init__(self, env: gym.Env, mode: str, open_below: float = 0.5) -> None:
        super().__init__(env)
        if mode not in MODES:
            raise ValueError(f"mode must be one of {', '.join(MODES)}, got {mode!r}")
        if not getattr(env.unwrapped, "grip_action", False):
            raise ValueError(f"{env.spec.id if env.spec else env} has no grip command to rewrite")
        if open_below < 0.0:
            raise ValueError(f"open_below must be >= 0, got {open_below}")
        self.mode, self.open_below, self.closed = mode, open_below, False

    def reset(self, **kwargs):
        self.closed = False
        return self.env.reset(**kwargs)

    def step(self, action):
        action = np.array(action, copy=True)
        if self.mode == "hold" or (self.mode == "latch" and self.closed and action[-1] >= -self.open_below):
            action[-1] = 1.0
        self.closed = bool(action[-1] > 0.0)
        return self.env.step(action)


def solved_episodes(
    run_dir: Path,
    mode: str,
    episodes: int,
    seed: int = 500,
    policy: str = "best",
    open_below: float = 0.5,
) -> list[bool]:
    """Per episode, whether the run's policy solves it with its grip rewritten as `mode` says."""
    params = read_params(run_dir)
    agent, _ = load_policy(resolve_policy_file(run_dir, policy if policy in POLICY_NAMES else Path(policy)))
    env = GripOverride(gym.make(params["env_id"], **params["env_kwargs"]), mode, open_below)
    try:
        horizon = env_horizon(env)
        return [
            bool(
                run_episodes(
                    [env], agent.act_row_by_row, [episode_seed(seed, EVAL_STREAM, index)], horizon
                ).is_success[0, -1]
            )
            for index in range(episodes)
        ]
    finally:
        env.close()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run", type=Path, help="a run folder (params.json and a policy file)")
    parser.add_argument("--modes", default=",".join(MODES), help=f"comma-separated, of {', '.join(MODES)}")
    parser.add_argument("--open-below", type=float, default=0.5, help="latch: the command that opens it")
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--seed", type=int, default=500, help="evaluation seed, as dynacloth evaluate's")
    parser.add_argument("--policy", default="best", help="best, last, selected or a policy file")
    args = parser.parse_args()
    modes = args.modes.split(",")
    for mode in modes:
        if mode not in MODES:
            parser.error(f"--modes: {mode!r} is not one of {', '.join(MODES)}")
    if args.episodes < 1:
        parser.error("--episodes must be at least 1")
    torch.set_num_threads(1)
    baseline = None
    for mode in modes:
        solved = solved_episodes(args.run, mode, args.episodes, args.seed, args.policy, args.open_below)
        low, high = wilson_interval(sum(solved), len(solved))
        row = {
            "mode": mode,
            "solved": sum(solved),
            "episodes": len(solved),
            "ci": [round(low, 3), round(high, 3)],
        }
        if mode == "as-is":
            baseline = solved
        elif baseline is not None:
            row["gained"] = sum(b and not a for a, b in zip(baseline, solved, strict=True))
            row["lost"] = sum(a and not b for a, b in zip(baseline, solved, strict=True))
        print(json.dumps(row), flush=True)


if __name__ == "__main__":
    main()
