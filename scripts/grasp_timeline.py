"""How a trained policy uses its grip, episode by episode, on the folding tasks.

For each of the first N episodes that `dynacloth evaluate RUN --seed SEED` plays (same reset seeds,
noise-free policy), this prints the step the gripper first holds a node and the step it first lets go
of it, how often it grasps again after that, the first and the last step at which the goal holds, the
mean size of the grip command from the first of those on (the grip closes above 0: a command near 0
flips with small changes of the observation), the closest and the final distance of the goal points,
and success; then a summary: how many episodes let go, the success of those that did and of those that
held to the end, and how long after letting go the failures left the goal for good.

    python scripts/grasp_timeline.py RUN [--episodes 20] [--seed 500] [--policy best|last|selected|FILE]

A policy that solves the task by holding the corner to the end and one that flings it and lets go can
have the same test success at one epoch and very different futures; this tells them apart.
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch

import dynacloth  # noqa: F401  (registers the environments)
from dynacloth.envs.base import goal_distance
from dynacloth.training.checkpoint import load_policy
from dynacloth.training.evaluate import POLICY_NAMES, resolve_policy_file
from dynacloth.training.rollout import EVAL_STREAM, env_horizon, episode_seed
from dynacloth.training.run_info import read_params


@dataclass(frozen=True)
class GraspRecord:
    """One episode's use of the grip (steps count from 0; None: never happened)."""

    episode: int
    success: bool
    first_hold: int | None
    first_release: int | None
    """First step after a hold at which the gripper holds nothing."""
    regrasps: int
    """How many times the gripper holds a node again after ``first_release``."""
    first_reached: int | None
    """First step at which every goal point is within the task's threshold."""
    last_reached: int | None
    """Last such step (the final one for a solved episode)."""
    grip_size: float | None
    """Mean absolute grip command from ``first_reached`` on."""
    closest: float
    """Smallest, over the episode's steps, of the largest goal-point distance (m)."""
    final: float
    """Largest goal-point distance at the last step (m)."""


def grasp_timeline(run_dir: Path, episodes: int, seed: int, policy: str = "best") -> list[GraspRecord]:
    params = read_params(run_dir)
    agent, _ = load_policy(resolve_policy_file(run_dir, policy if policy in POLICY_NAMES else Path(policy)))
    env = gym.make(params["env_id"], **params["env_kwargs"])
    if not getattr(env.unwrapped, "grip_action", False):
        raise ValueError(f"{params['env_id']} has no grip command: its grippers hold the cloth throughout")
    records = []
    try:
        horizon = env_horizon(env)
        for index in range(episodes):
            obs, info = env.reset(seed=episode_seed(seed, EVAL_STREAM, index))
            first_hold = first_release = first_reached = last_reached = None
            regrasps = 0
            was_holding = False
            grips = []
            closest = final = np.inf
            for step in range(horizon):
                action = agent.act_row_by_row(obs["observation"][None], obs["desired_goal"][None])[0]
                obs, _, _, truncated, info = env.step(action)
                holding = bool(np.any(env.unwrapped.world.grasped_nodes >= 0))
                if holding and first_hold is None:
                    first_hold = step
                if not holding and first_hold is not None and first_release is None:
                    first_release = step
                if holding and not was_holding and first_release is not None:
                    regrasps += 1
                was_holding = holding
                if info["is_success"]:
                    if first_reached is None:
                        first_reached = step
                    last_reached = step
                if first_reached is not None:
                    grips.append(abs(float(action[-1])))
                final = float(np.max(goal_distance(obs["achieved_goal"], obs["desired_goal"])))
                closest = min(closest, final)
                if truncated:
                    break
            success = bool(info["is_success"])
            grip_size = float(np.mean(grips)) if grips else None
            records.append(
                GraspRecord(
                    index,
                    success,
                    first_hold,
                    first_release,
                    regrasps,
                    first_reached,
                    last_reached,
                    grip_size,
                    closest,
                    final,
                )
            )
    finally:
        env.close()
    return records


def summary(records: list[GraspRecord]) -> str:
    released = [r for r in records if r.first_release is not None]
    held = [r for r in records if r.first_hold is not None and r.first_release is None]

    def rate(group: list[GraspRecord]) -> str:
        return f"{sum(r.success for r in group)}/{len(group)} solved" if group else "none"

    steps = f", median step {int(np.median([r.first_release for r in released]))}" if released else ""
    text = (
        f"{sum(r.success for r in records)}/{len(records)} solved; "
        f"let go during the episode: {len(released)} ({rate(released)}{steps}); "
        f"held to the end: {len(held)} ({rate(held)})"
    )
    if released:
        regrasps = int(np.median([r.regrasps for r in released]))
        text += f"; grasped again after letting go: {regrasps} times (median)"
    # A failure that let go after reaching the goal: how many steps after the release it left for good.
    lost = [
        r.last_reached + 1 - r.first_release for r in released if not r.success and r.last_reached is not None
    ]
    if lost:
        text += (
            f"; failures that let go left the goal for good {int(np.median(lost))} steps after letting go "
            f"(median; from {min(lost)} to {max(lost)}, negative: before)"
        )
    return text


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run", type=Path, help="a run folder (params.json and a policy file)")
    parser.add_argument("--episodes", type=int, default=20)
    parser.add_argument("--seed", type=int, default=500, help="evaluation seed, as dynacloth evaluate's")
    parser.add_argument("--policy", default="best", help="best, last, selected or a policy file")
    args = parser.parse_args()
    if args.episodes < 1:
        parser.error("--episodes must be at least 1")
    torch.set_num_threads(1)  # one policy row a step: more threads only contend with a training run
    records = grasp_timeline(args.run, args.episodes, args.seed, args.policy)
    print(
        "episode  solved  first hold  first release  grasped again  goal reached (steps)  |grip|  "
        "closest (cm)  final (cm)"
    )
    for r in records:
        hold = "-" if r.first_hold is None else r.first_hold
        release = "-" if r.first_release is None else r.first_release
        reached = "-" if r.first_reached is None else f"{r.first_reached}-{r.last_reached}"
        grip = "-" if r.grip_size is None else f"{r.grip_size:.2f}"
        print(
            f"{r.episode:7d}  {r.success!s:6}  {hold!s:>10}  {release!s:>13}  {r.regrasps:13d}  "
            f"{reached:>20}  {grip:>6}  {100 * r.closest:12.1f}  {100 * r.final:10.1f}"
        )
    print(summary(records))


if __name__ == "__main__":
    main()
