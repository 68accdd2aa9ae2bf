"""The ``rollout`` sub-command: play a hand-written motion or random actions on a task, with a video."""

from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from tqdm import tqdm

from dynacloth.demos import motions
from dynacloth.envs import task_entry


def add_rollout_parser(subparsers: Any) -> argparse.ArgumentParser:
    parser = subparsers.add_parser(
        "rollout",
        help="play a hand-written motion (or random actions) on a task and report success",
        description="Play open-loop reference motions on a task; print success and optionally save a video.",
    )
    parser.add_argument(
        "--task",
        default="sideways-fold",
        help="diagonal-fold, sideways-fold, place-on-table (latest version), or a Gymnasium id",
    )
    parser.add_argument(
        "--policy",
        default="swing",
        help="a reference motion of the task (swing, quasi-static; Sideways Folding also has tight-swing) "
        "or random",
    )
    parser.add_argument("--episodes", type=int, default=3)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--observed-points", type=int, default=8, choices=(4, 8, 12))
    parser.add_argument("--video", type=Path, default=None, help="write an .mp4 of all episodes")
    parser.set_defaults(func=run_rollout)
    return parser


def run_rollout(args: argparse.Namespace) -> int:
    if args.episodes < 1:
        raise ValueError("--episodes: must be >= 1")
    task = task_entry(args.task)
    if args.policy != "random":
        motions.reference_motion(task.env_id, args.policy)  # refuses an unknown motion before playing
    render_mode = "rgb_array" if args.video else None
    env = gym.make(task.env_id, observed_points=args.observed_points, render_mode=render_mode)
    frames: list[np.ndarray] = []
    successes, drifts = [], []
    start = time.perf_counter()
    for episode in tqdm(range(args.episodes), desc=f"{task.name} ({args.policy})", unit="episode"):
        recording = frames if args.video else None
        success, drift = _play(env, args.policy, task.env_id, args.seed + episode, recording)
        successes.append(success)
        drifts.append(drift)
    elapsed = time.perf_counter() - start
    env.close()
    for episode, (success, drift) in enumerate(zip(successes, drifts, strict=True)):
        moved = "" if drift is None else f", anchor points moved {100 * drift:.1f} cm"
        print(f"episode {episode} (seed {args.seed + episode}): {'success' if success else 'failure'}{moved}")
    print(f"success rate {np.mean(successes):.2f} over {args.episodes} episodes, {elapsed:.1f} s")
    if drifts[0] is not None:
        print(f"anchor points moved {100 * np.median(drifts):.1f} cm (median; max {100 * max(drifts):.1f})")
    if args.video:
        import imageio.v2 as imageio

        args.video.parent.mkdir(parents=True, exist_ok=True)
        imageio.mimsave(args.video, frames, fps=env.metadata["render_fps"])
        print(f"video: {args.video}")
    return 0


def _play(
    env: gym.Env, policy: str, task: str, seed: int, frames: list[np.ndarray] | None
) -> tuple[bool, float | None]:
    """One episode: whether it succeeded, and how far the task's anchor points moved (None: it has none)."""
    env.reset(seed=seed)
    env.action_space.seed(seed)
    motion = None if policy == "random" else motions.reference_motion(task, policy)()
    if motion is not None:
        motion.reset(env.unwrapped)
    info: dict[str, Any] = {}
    truncated = False
    step = 0
    while not truncated:
        action = env.action_space.sample() if motion is None else motion()
        _, _, _, truncated, info = env.step(action)
        if frames is not None and step % 2 == 0:
            frames.append(env.render())
        step += 1
    return bool(info["is_success"]), env.unwrapped.anchor_drift()
