"""How cloth-like a world configuration is, and what it costs, side by side with other configurations.

For each configuration (an environment version's preset, optionally with fields changed) it prints:

- material: areal mass (g/m^2), the bending model's plate rigidity D = E t^3 / (12 (1 - nu^2)) (N m) and
  the bending length (D / (areal weight))^(1/3) that a Peirce cantilever test would measure on it;
- stretch: the 99th percentile over control steps of the largest edge strain during each task's
  noise-free demonstrator episodes, and the largest edge strain of a cloth hanging at rest from two
  corners (after 3 s);
- repeatability: over episodes that differ only in where the cloth lies (no goal or gripper noise), the
  spread (root of the summed x and y variances) of where each dynamic task's swung corners land,
  measured in the cloth's start frame;
- success of those demonstrator episodes, and the cost: milliseconds per control step, and its ratio to
  the first configuration's, measured in the same run.

    python benchmarks/cloth_fidelity.py [--configs v0 v1 "v1:cloth.mass=0.02,physics.substeps=10"]
                                        [--episodes 20] [--tasks ...]

A configuration is ``VERSION`` or ``VERSION:section.field=value,...``; the demonstrator of the newest
version is played in every configuration unless the configuration names an older version.
"""

from __future__ import annotations

import argparse
import time
from dataclasses import dataclass

import gymnasium as gym
import numpy as np

import dynacloth  # noqa: F401  (registers the environments)
from dynacloth.demos.demonstrators import scripted_demonstrator
from dynacloth.envs import task_entry
from dynacloth.envs.place_on_table import PlaceOnTableConfig
from dynacloth.envs.sideways_fold import SidewaysFoldConfig
from dynacloth.sim.config import WorldConfig
from dynacloth.sim.versions import world_config_from_spec

DYNAMIC_TASKS = ("sideways-fold", "place-on-table")
PLACEMENT_ONLY = {
    "sideways-fold": SidewaysFoldConfig(goal_noise=0.0, gripper_position_noise=0.0),
    "place-on-table": PlaceOnTableConfig(goal_shift=0.0),
}
"""Start distributions in which only the cloth's placement varies."""
SWUNG_CORNERS = {"sideways-fold": ((1.0, 0.0),), "place-on-table": ((0.0, 0.0), (1.0, 0.0))}
"""The corners each dynamic task's swing flings, as grid coordinates (u, v)."""


@dataclass(frozen=True)
class Candidate:
    label: str
    version: str
    config: WorldConfig


def parse_candidate(text: str) -> Candidate:
    """``v1`` or ``v1:cloth.mass=0.02,physics.timestep=0.002``."""
    version, config = world_config_from_spec(text)
    return Candidate(text, version, config)


def material(config: WorldConfig) -> dict[str, float]:
    cloth = config.cloth
    areal_mass = cloth.mass / cloth.side**2
    rigidity = cloth.bending_young * cloth.bending_thickness**3 / (12 * (1 - cloth.poisson**2))
    bending_length = (rigidity / (areal_mass * config.physics.gravity)) ** (1 / 3)
    return {
        "areal_mass_g_m2": 1000 * areal_mass,
        "rigidity_Nm": rigidity,
        "bending_length_cm": 100 * bending_length,
    }


def demonstrator_episodes(candidate: Candidate, task: str, seeds: range, placement_only: bool) -> dict:
    """Noise-free demonstrator episodes: strain, success, cost, and where the swung corners land."""
    entry = task_entry(f"{task_entry(task).env_id.rsplit('-', 1)[0]}-{candidate.version}")
    kwargs = {"task_config": PLACEMENT_ONLY[task]} if placement_only else {}
    env = gym.make(entry.env_id, world_config=candidate.config, **kwargs).unwrapped
    demonstrator = scripted_demonstrator(entry.env_id, max_speed=candidate.config.gripper.max_speed)
    strains, successes, landings, seconds, steps = [], [], [], 0.0, 0
    corners = np.array([env.world.index.node_at(u, v) for u, v in SWUNG_CORNERS.get(task, ())], dtype=int)
    for seed in seeds:
        env.reset(seed=seed)
        motion = demonstrator(np.random.default_rng(seed))
        motion.reset(env)
        info: dict = {}
        for _ in range(env.horizon):
            start = time.perf_counter()
            _, _, _, _, info = env.step(motion())
            seconds += time.perf_counter() - start
            steps += 1
            strains.append(env.world.edge_strain().max())
            if info["sim_unstable"]:
                break
        successes.append(info["is_success"])
        if len(corners):
            landings.append(env.world.node_positions(corners) - env.start_node_positions[corners])
    env.close()
    spread = float("nan")
    if landings:
        xy = np.array(landings)[..., :2]  # (episodes, corners, 2)
        spread = float(np.sqrt(xy.var(axis=0).sum(axis=-1)).max())
    return {
        "p99_strain": float(np.percentile(strains, 99)),
        "success": float(np.mean(successes)),
        "ms_per_step": 1000 * seconds / steps,
        "landing_spread_cm": 100 * spread,
    }


def hanging_strain(candidate: Candidate, seconds: float = 3.0) -> float:
    """Largest edge strain of the Placing cloth hanging still from its two top corners."""
    env_id = f"dynacloth/PlaceOnTable-{candidate.version}"
    env = gym.make(env_id, world_config=candidate.config).unwrapped
    env.reset(seed=0)
    steps = int(round(seconds / candidate.config.physics.control_dt))
    worst = 0.0
    for step in range(steps):
        env.step(np.zeros(3))
        if step >= steps - 25:
            worst = max(worst, float(env.world.edge_strain().max()))
    env.close()
    return worst


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--configs", nargs="+", default=["v0", "v1"])
    parser.add_argument("--episodes", type=int, default=20)
    parser.add_argument("--tasks", nargs="+", default=["diagonal-fold", *DYNAMIC_TASKS])
    args = parser.parse_args(argv)
    candidates = [parse_candidate(text) for text in args.configs]
    seeds = range(args.episodes)
    reference_cost: dict[str, float] = {}
    for candidate in candidates:
        m = material(candidate.config)
        print(
            f"== {candidate.label}: {m['areal_mass_g_m2']:.0f} g/m^2, bending rigidity "
            f"{m['rigidity_Nm']:.2g} N m (bending length {m['bending_length_cm']:.1f} cm), "
            f"hanging at rest: {100 * hanging_strain(candidate):.1f} % strain",
            flush=True,
        )
        header = f"{'task':<16} {'p99 strain':>10} {'success':>8} {'landing spread':>15} {'ms/step':>8}"
        print(f"   {header} {'cost':>6}")
        for task in args.tasks:
            played = demonstrator_episodes(candidate, task, seeds, placement_only=False)
            spread = float("nan")
            if task in DYNAMIC_TASKS:
                placed = demonstrator_episodes(candidate, task, seeds, placement_only=True)
                spread = placed["landing_spread_cm"]
            cost = played["ms_per_step"]
            reference_cost.setdefault(task, cost)
            spread_text = f"{spread:>13.1f}cm" if np.isfinite(spread) else f"{'-':>15}"
            print(
                f"   {task:<16} {100 * played['p99_strain']:>9.1f}% {played['success']:>8.2f} "
                f"{spread_text} {cost:>8.2f} {cost / reference_cost[task]:>5.2f}x",
                flush=True,
            )


if __name__ == "__main__":
    main()
