"""Evaluate every finished training run under the given folders, recording each figure in the run's
evaluations.json, and skip what is recorded already (so running it again after a stop goes on).

    python scripts/evaluate_runs.py runs/sweeps/ablation-v2 [--last] [--select] [--method ddpg-demo-her]

For each finished run (all its planned epochs, as `dynacloth report` counts them): with --select,
`dynacloth select` (its last epoch and the other best-tested epochs on validation episodes) and then
the selected policy, the headline figure, on --episodes fresh episodes from --seed (the README's 100
from seed 500); its best policy on the same episodes; with --last its last policy too. A policy file
with the same bytes as one measured already (the selected policy is a copy of an epoch's, often the
best or the last) gets that file's figure, marked ``same_file_as``, instead of being played again.
--method keeps only runs of that method.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from dynacloth.experiments.curves import find_runs, read_run
from dynacloth.training.checkpoint import load_torch_file
from dynacloth.training.evaluate import POLICY_NAMES, evaluate
from dynacloth.training.evaluation_log import (
    measurement,
    read_evaluations,
    record_entry,
    record_evaluation,
)
from dynacloth.training.select import DEFAULT_CANDIDATES, DEFAULT_EPISODES, file_sha256, select_policy


def recorded(run: Path, policy: str, episodes: int, seed: int) -> dict | None:
    """The run's evaluations.json entry of this noise-free measurement of the policy's file as it is, or
    None."""
    path = run / POLICY_NAMES[policy][0]
    if not path.is_file():
        return None
    epoch = int(load_torch_file(path)["epoch"])
    wanted = (path.name, epoch, episodes, seed, 0.0)
    return next((e for e in read_evaluations(run) if measurement(e) == wanted), None)


def same_file_measured(run: Path, policy: str, episodes: int, seed: int) -> dict | None:
    """The recorded measurement of another of the run's policy files with the same bytes (the selected
    policy is a copy of one of the epochs, often the best or the last), or None. Evaluation is
    deterministic, so playing the copy again would only repeat that figure."""
    digest = file_sha256(run / POLICY_NAMES[policy][0])
    for other in POLICY_NAMES:
        path = run / POLICY_NAMES[other][0]
        if other != policy and path.is_file() and file_sha256(path) == digest:
            entry = recorded(run, other, episodes, seed)
            if entry is not None:
                return entry
    return None


def evaluate_run(run: Path, policies: list[str], episodes: int, seed: int, n_envs: int) -> None:
    for policy in policies:
        if recorded(run, policy, episodes, seed) is not None:
            print(f"{run}: {policy} policy already evaluated")
            continue
        if not (run / POLICY_NAMES[policy][0]).is_file():
            print(f"{run}: no {policy} policy")
            continue
        twin = same_file_measured(run, policy, episodes, seed)
        if twin is not None:
            played = twin.get("same_file_as", twin["policy"])  # the file whose episodes were played
            record_entry(run, {**twin, "policy": POLICY_NAMES[policy][0], "same_file_as": played})
            print(f"{run}: {policy} policy is {played}: {twin['success_rate']:.2f}, as measured")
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
    # The headline figure first: a stop between two measurements loses the least of interest.
    policies = (["selected"] if args.select else []) + ["best"] + (["last"] if args.last else [])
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
