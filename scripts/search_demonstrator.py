"""Cross-entropy search over a scripted demonstrator's parameters: how the reference swings are tuned.

    python scripts/search_demonstrator.py --task sideways-fold --world "v1:gripper.response_time=0.05" \
        --rounds 4 --population 12 --seeds 100 106 --workers 2 --out runs/search/sideways.json

A candidate is a set of keyword values of the task's reference motion (``sideways_corner_swing`` ...).
Every candidate plays the same episodes: each seed of --seeds once without noise and once with the
recordings' action noise (--noise, drawn from the seed), in the world --world describes (a version, with
fields changed). Its score is the success rate over those episodes; ties go to the smaller median of the
worst goal distance. Round 0 holds the motion's current defaults and samples around them; every round
samples from a Gaussian per parameter (clipped to its bounds, integers rounded), keeps the --elite best
and refits the Gaussian to them. Each round's best is printed, and the best candidate found is written
to --out as JSON (its parameters, score and the settings of the search), ready to become new defaults.
"""

from __future__ import annotations

import argparse
import functools
import inspect
import json
import os
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np


@dataclass(frozen=True)
class Parameter:
    """One searched keyword; ``index`` names a component of a tuple-valued keyword (e.g. ``peak``)."""

    name: str
    low: float
    high: float
    integer: bool = False
    index: int | None = None

    @property
    def label(self) -> str:
        return self.name if self.index is None else f"{self.name}[{self.index}]"


SEARCH_SPACES: dict[str, tuple[Parameter, ...]] = {
    "diagonal-fold": (
        Parameter("lift", 0.02, 0.12),
        Parameter("speed", 0.1, 1.0),
        Parameter("lower_speed", 0.05, 0.5),
    ),
    "sideways-fold": (
        Parameter("back", 0.0, 0.1),
        Parameter("lift", 0.0, 0.15),
        Parameter("lift_steps", 3, 25, integer=True),
        Parameter("peak", -0.05, 0.1, index=0),
        Parameter("peak", 0.15, 0.35, index=1),
        Parameter("peak", 0.05, 0.25, index=2),
        Parameter("swing_steps", 8, 40, integer=True),
        Parameter("lay_height", 0.02, 0.15),
        Parameter("lay_steps", 10, 60, integer=True),
        Parameter("goal_shift_gain", -1.0, 1.0),
        Parameter("inward", -0.03, 0.05),
    ),
    "place-on-table": (
        Parameter("back", 0.1, 0.35),
        Parameter("rise", -0.05, 0.1),
        Parameter("forward_speed", 0.3, 2.0),
        Parameter("up_speed", 0.2, 2.0),
        Parameter("swing_steps", 2, 12, integer=True),
        Parameter("final_height", 0.0, 0.08),
        Parameter("lay_speed", 0.3, 2.0),
    ),
}
"""What is searched per task, with bounds wide enough to hold every tuned value so far."""


@dataclass(frozen=True)
class Episodes:
    """The episodes every candidate plays, in the world one spec describes."""

    env_id: str
    world: str
    seeds: tuple[int, ...]
    noise: float
    fixed: tuple[tuple[str, Any], ...] = ()
    """Keyword values every candidate plays with (--fix), not searched."""


def reference_motion(env_id: str) -> tuple[Callable[..., Any], dict[str, Any]]:
    """(the motion function, its current keyword values) of the task's reference swing."""
    from dynacloth.demos.motions import reference_motions

    factory = reference_motions(env_id)["swing"]
    function = factory.func if isinstance(factory, functools.partial) else factory
    signature = inspect.signature(function).parameters.items()
    defaults = {name: p.default for name, p in signature if p.default is not p.empty}
    if isinstance(factory, functools.partial):
        defaults.update(factory.keywords)
    return function, defaults


def to_vector(space: tuple[Parameter, ...], values: dict[str, Any]) -> np.ndarray:
    return np.array([values[p.name] if p.index is None else values[p.name][p.index] for p in space], float)


def to_keywords(space: tuple[Parameter, ...], vector: np.ndarray, defaults: dict[str, Any]) -> dict[str, Any]:
    """Keyword values of a vector: clipped to the bounds, integers rounded, tuples reassembled."""
    keywords: dict[str, Any] = {}
    for p, value in zip(space, vector, strict=True):
        value = float(np.clip(value, p.low, p.high))
        value = int(round(value)) if p.integer else round(value, 4)
        if p.index is None:
            keywords[p.name] = value
        else:
            parts = list(keywords.get(p.name, defaults[p.name]))
            parts[p.index] = value
            keywords[p.name] = tuple(parts)
    return keywords


@functools.lru_cache(maxsize=1)
def _env(env_id: str, world: str) -> gym.Env:
    """One env per worker process, made once."""
    import dynacloth  # noqa: F401  (registers the environments)
    from dynacloth.sim.versions import world_config_from_spec

    return gym.make(env_id, world_config=world_config_from_spec(world)[1]).unwrapped


def score(episodes: Episodes, keywords: dict[str, Any]) -> tuple[float, float]:
    """(success rate, median worst goal distance in m) of the motion with these keywords."""
    from dynacloth.envs.base import goal_distance

    env = _env(episodes.env_id, episodes.world)
    function, defaults = reference_motion(episodes.env_id)
    successes, worst = [], []
    for seed in episodes.seeds:
        for noise in (0.0, episodes.noise):
            rng = np.random.default_rng(seed)
            obs, _ = env.reset(seed=seed)
            motion = function(**{**defaults, **dict(episodes.fixed), **keywords})
            motion.reset(env)
            info: dict[str, Any] = {}
            for _ in range(env.horizon):
                action = motion().astype(np.float64)
                action[:3] += rng.normal(0.0, noise, size=3)
                obs, _, _, _, info = env.step(np.clip(action, -1.0, 1.0))
                if info["sim_unstable"]:
                    break
            successes.append(float(info["is_success"]))
            worst.append(float(goal_distance(obs["achieved_goal"], obs["desired_goal"]).max()))
    return float(np.mean(successes)), float(np.median(worst))


def search(
    episodes: Episodes, rounds: int, population: int, elite: int, workers: int, seed: int
) -> dict[str, Any]:
    from dynacloth.envs import task_entry

    space = SEARCH_SPACES[task_entry(episodes.env_id).name]
    _, defaults = reference_motion(episodes.env_id)
    rng = np.random.default_rng(seed)
    mean = to_vector(space, defaults)
    std = np.array([(p.high - p.low) / 8 for p in space])
    best: dict[str, Any] | None = None
    with ProcessPoolExecutor(max_workers=workers) as pool:
        for round_index in range(rounds):
            vectors = [mean + std * rng.standard_normal(len(space)) for _ in range(population)]
            if round_index == 0:
                vectors[0] = mean  # the current defaults compete too
            candidates = [to_keywords(space, v, defaults) for v in vectors]
            scores = list(pool.map(score, [episodes] * len(candidates), candidates))
            order = sorted(range(len(candidates)), key=lambda i: (-scores[i][0], scores[i][1]))
            top = order[0]
            success, distance = scores[top]
            if best is None or (-success, distance) < (-best["success"], best["worst_distance"]):
                best = {"keywords": candidates[top], "success": success, "worst_distance": distance}
            print(
                f"round {round_index}: best success {scores[top][0]:.2f}, median worst distance "
                f"{100 * scores[top][1]:.1f} cm; {candidates[top]}",
                flush=True,
            )
            kept = np.array([to_vector(space, candidates[i]) for i in order[:elite]])
            mean = kept.mean(axis=0)
            std = np.maximum(kept.std(axis=0), np.array([(p.high - p.low) / 100 for p in space]))
    assert best is not None
    return best


def _fixed_keywords(parser: argparse.ArgumentParser, pairs: list[str], env_id: str) -> dict[str, Any]:
    """--fix's NAME=VALUE pairs (VALUE read as JSON): keywords of the motion outside the search space."""
    from dynacloth.envs import task_entry

    _, defaults = reference_motion(env_id)
    searched = {p.name for p in SEARCH_SPACES[task_entry(env_id).name]}
    fixed: dict[str, Any] = {}
    for pair in pairs:
        name, sep, value = pair.partition("=")
        if not sep or name not in defaults:
            parser.error(f"--fix {pair!r}: expected NAME=VALUE with NAME one of {sorted(defaults)}")
        if name in searched:
            parser.error(f"--fix {pair!r}: {name} is searched; fix only keywords outside the search space")
        try:
            fixed[name] = json.loads(value)
        except json.JSONDecodeError:
            parser.error(f"--fix {pair!r}: VALUE must be a number or JSON")
    return fixed


def main(argv: list[str] | None = None) -> int:
    import dynacloth  # noqa: F401
    from dynacloth.demos.recording import ACTION_NOISE
    from dynacloth.envs import task_entry
    from dynacloth.sim.versions import world_config_from_spec

    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--task", required=True, help="task name or Gymnasium id")
    parser.add_argument("--world", default=None, help="world spec, e.g. v1:gripper.response_time=0.05")
    parser.add_argument("--rounds", type=int, default=4)
    parser.add_argument("--population", type=int, default=12)
    parser.add_argument("--elite", type=int, default=4)
    parser.add_argument("--seeds", type=int, nargs=2, default=(100, 106), metavar=("FIRST", "END"))
    parser.add_argument("--noise", type=float, default=ACTION_NOISE)
    parser.add_argument("--workers", type=int, default=min(2, os.cpu_count() or 1))
    parser.add_argument("--seed", type=int, default=0, help="seed of the search's own draws")
    parser.add_argument(
        "--fix",
        nargs="+",
        default=[],
        metavar="NAME=VALUE",
        help="keyword values every candidate plays with, not searched (e.g. track_gain=50); with "
        "--rounds 1 --population 1 --elite 1 this scores the current defaults so changed",
    )
    parser.add_argument("--out", type=Path, required=True)
    args = parser.parse_args(argv)
    entry = task_entry(args.task)
    world = args.world or entry.version
    version, _ = world_config_from_spec(world)
    if version != entry.version:
        entry = task_entry(entry.name, version)
    if min(args.rounds, args.population, args.elite, args.workers) < 1 or args.elite > args.population:
        parser.error("rounds, population, elite and workers must be >= 1, and elite <= population")
    if args.seeds[1] <= args.seeds[0]:
        parser.error("--seeds FIRST END needs END > FIRST")
    fixed = _fixed_keywords(parser, args.fix, entry.env_id)
    episodes = Episodes(entry.env_id, world, tuple(range(*args.seeds)), args.noise, tuple(fixed.items()))
    best = search(episodes, args.rounds, args.population, args.elite, args.workers, args.seed)
    result = {**best, "fixed": fixed, "env_id": entry.env_id, "world": world}
    result.update(seeds=list(args.seeds), noise=args.noise)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=2) + "\n")
    print(f"best: success {best['success']:.2f}; wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
