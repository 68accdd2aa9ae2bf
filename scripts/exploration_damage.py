"""How much the training exploration spoils a trained policy's episodes.

    python scripts/exploration_damage.py RUN [--episodes 20] [--policy best]

Plays the run's policy on the same fresh episodes four ways and prints each one's success and how often
the grip let go per episode:

- noise-free (what the test and `dynacloth evaluate` measure);
- with the training exploration (DDPGAgent.explore: Gaussian noise of noise_eps, and with probability
  random_eps a uniform random action, grip included), what the training episodes are played with;
- the same, with the grip command left to the policy;
- Gaussian noise on the velocity commands only (no random actions).

When the training exploration solves far fewer episodes than the policy without it, the replay buffer
fills with spoilt episodes: a diagnostic of why a curve stalls, not a figure of the policy.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch

import dynacloth  # noqa: F401  (registers the environments)
from dynacloth.agents.agent import DDPGAgent
from dynacloth.training.checkpoint import load_policy
from dynacloth.training.evaluate import POLICY_NAMES
from dynacloth.training.rollout import EVAL_STREAM, env_dims, env_horizon, episode_seed, run_episodes
from dynacloth.training.run_info import read_params

Policy = Callable[[np.ndarray, np.ndarray], np.ndarray]


def ways_to_play(agent: DDPGAgent, seed: int, grip: int | None) -> dict[str, Policy]:
    """The four ways, each with its own noise generator seeded alike; grip: the action's grip column (the
    env's, as policy files written before it was recorded do not say), or None."""
    c = agent.config
    explore_rng, kept_grip_rng, gauss_rng = (np.random.default_rng(seed) for _ in range(3))

    def exploring(obs: np.ndarray, goal: np.ndarray) -> np.ndarray:
        return agent.explore(obs, goal, explore_rng)

    def exploring_but_grip(obs: np.ndarray, goal: np.ndarray) -> np.ndarray:
        action = agent.explore(obs, goal, kept_grip_rng)
        if grip is not None:
            action[:, grip] = agent.act(obs, goal)[:, grip]
        return action

    def velocity_noise(obs: np.ndarray, goal: np.ndarray) -> np.ndarray:
        action = agent.act(obs, goal)
        moved = slice(0, grip) if grip is not None else slice(None)
        action[:, moved] += c.noise_eps * c.max_u * gauss_rng.standard_normal(action[:, moved].shape)
        return np.clip(action, -c.max_u, c.max_u).astype(np.float32)

    return {
        "noise-free": agent.act,
        f"training exploration (noise_eps {c.noise_eps}, random_eps {c.random_eps})": exploring,
        "the same, grip left to the policy": exploring_but_grip,
        "Gaussian noise on the velocities only": velocity_noise,
    }


def measure(run: Path, episodes: int, policy: str = "best", seed: int = 900) -> dict[str, tuple[int, float]]:
    """{way: (episodes solved, grip releases per episode)} over `episodes` episodes from `seed`."""
    agent, _ = load_policy(run / POLICY_NAMES[policy][0])
    params = read_params(run)
    env = gym.make(params["env_id"], **params["env_kwargs"])
    horizon, grip = env_horizon(env), env_dims(env).grip_dim
    seeds = [episode_seed(seed, EVAL_STREAM, index) for index in range(episodes)]
    results: dict[str, tuple[int, float]] = {}
    try:
        for name, play in ways_to_play(agent, seed, grip).items():
            solved, releases = 0, []
            for each in seeds:
                batch = run_episodes([env], play, [each], horizon)
                solved += int(batch.is_success[0, -1])
                if grip is not None:
                    closed = batch.action[0, :, grip] > 0
                    releases.append(int(np.sum(closed[:-1] & ~closed[1:])))
            results[name] = (solved, float(np.mean(releases)) if releases else float("nan"))
    finally:
        env.close()
    return results


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("run", type=Path)
    parser.add_argument("--episodes", type=int, default=20)
    parser.add_argument("--policy", choices=tuple(POLICY_NAMES), default="best")
    parser.add_argument("--seed", type=int, default=900, help="seed of the episodes and the noise")
    args = parser.parse_args()
    if not args.run.is_dir():
        raise SystemExit(f"exploration_damage: no such run folder: {args.run}")
    torch.set_num_threads(1)
    print(f"| {args.run} ({args.episodes} episodes) | solved | grip releases per episode |")
    print("|---|---|---|")
    for name, (solved, releases) in measure(args.run, args.episodes, args.policy, args.seed).items():
        print(f"| {name} | {solved} / {args.episodes} | {releases:.1f} |", flush=True)


if __name__ == "__main__":
    main()
