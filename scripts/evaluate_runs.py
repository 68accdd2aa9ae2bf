"""Evaluate every finished training run under the given folders, recording each figure in the run's
evaluations.json, and skip what is recorded already (so running it again after a stop goes on).

    python scripts/evaluate_runs.py runs/sweeps/ablation-v2 [--last] [--select] [--method ddpg-demo-her]

For each finished run (all its planned epochs, as `dynacloth report` counts them): its best policy on
--episodes fresh episodes from --seed (the README's 100 from seed 500); with --last its last policy
too; with --select, `dynacloth select` first (its last epoch and the other best-tested epochs on
validation episodes) and then the selected policy on the same fresh episodes. --method keeps only
runs of that method.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from dynacloth.experiments.curves import find_runs, read_run
from dynacloth.training.checkpoint import load_torch_file
from dynacloth.training.evaluate import POLICY_NAMES, evaluate
from dynacloth.training.evaluation_log import action_noise_of, read_evaluations, record_evaluation
from dynacloth.training.select import DEFAULT_CANDIDATES, DEFAULT_EPISODES, select_policy


def recorded(run: Path, policy: str, episodes: int, seed: int) -> bool:
    """Whether the run's evaluations.json holds this noise-free measurement of the policy's file as it is."""
    path = run / POLICY_NAMES[policy][0]
    if not path.is_file():
        return False
    epoch = int(load_torch_file(path)["epoch"])
    return any(
        (e["policy"], e["policy_epoch"], e["episodes"], e["seed"], action_noise_of(e))
        == (path.name, epoch, episodes, seed, 0.0)
        for e in read_evaluations(run)
    )


def evaluate_run(run: Path, policies: list[str], episodes: int, seed: int, n_envs: int) -> None:
    for policy in policies:
        if recorded(run, policy, episodes, seed):
            print(f"{run}: {policy} policy already evaluated")
            continue
        result = evaluate(run, episodes, policy=policy, seed=seed, n_envs=n_envs)
        record_evaluation(run, result)
        print(
            f"{run}: {policy} policy (epoch {result.policy_epoch}) solved {result.success_rate:.2f} "
            f"({result.ci_low:.2f}-{result.ci_high:.2f}) of {episodes}, seed {seed}",
            flush=True,
        )


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("folders", type=Path, nargs="+")
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--seed", type=int, default=500, help="evaluation seed (default 500)")
    parser.add_argument("--last", action="store_true", help="evaluate the last policy too")
    parser.add_argument("--select", action="store_true", help="select a policy, then evaluate it too")
    parser.add_argument("--candidates", type=int, default=DEFAULT_CANDIDATES)
    parser.add_argument("--validation-episodes", type=int, default=DEFAULT_EPISODES)
    parser.add_argument("--method", default=None, help="only runs of this method")
    parser.add_argument("--envs", type=int, default=2, help="episodes played side by side (default 2)")
    args = parser.parse_args()
    missing = [str(folder) for folder in args.folders if not folder.is_dir()]
    if missing:
        raise SystemExit(f"evaluate_runs: no such folder: {', '.join(missing)}")
    policies = ["best"] + (["last"] if args.last else []) + (["selected"] if args.select else [])
    for run in find_runs(args.folders):
        try:
            curve = read_run(run)
        except ValueError as error:
            print(f"{run}: skipped ({error})")
            continue
        if not curve.finished or (args.method is not None and curve.method != args.method):
            print(f"{run}: skipped ({'unfinished' if not curve.finished else curve.method})")
            continue
        if args.select:
            select_policy(run, args.candidates, args.validation_episodes, n_envs=args.envs)
        evaluate_run(run, policies, args.episodes, args.seed, args.envs)


if __name__ == "__main__":
    main()
