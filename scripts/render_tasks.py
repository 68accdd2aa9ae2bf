"""Render the README pictures: for each task, frames of its reference swing motion side by side.

python scripts/render_tasks.py [--out docs/images]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import gymnasium as gym
import imageio.v2 as imageio
import numpy as np

import dynacloth  # noqa: F401
from dynacloth.demos.motions import reference_motions
from dynacloth.envs import LATEST_TASKS

FRAME_STEPS = {
    "diagonal-fold": (0, 25, 50, 199),
    "sideways-fold": (0, 20, 28, 299),
    "place-on-table": (0, 18, 28, 499),
}
"""Control steps shown for each task: the start, two moments of the motion, the end."""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--out", type=Path, default=Path("docs/images"))
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    for task in LATEST_TASKS:
        env = gym.make(task.env_id, render_mode="rgb_array", render_width=400, render_height=300)
        env.reset(seed=args.seed)
        motion = reference_motions(task.env_id)["swing"]()
        motion.reset(env.unwrapped)
        wanted = FRAME_STEPS[task.name]
        frames = [env.render()] if 0 in wanted else []
        info = {}
        for step in range(1, task.horizon + 1):
            _, _, _, _, info = env.step(motion())
            if step in wanted or step == task.horizon and len(frames) < len(wanted):
                frames.append(env.render())
        strip = np.concatenate(frames, axis=1)
        path = args.out / f"{task.name}.png"
        imageio.imwrite(path, strip)
        print(f"{path}: success={info['is_success']}")
        env.close()


if __name__ == "__main__":
    main()
