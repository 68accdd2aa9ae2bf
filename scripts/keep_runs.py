"""Copy the small files of finished training runs into a folder that is committed (results/).

A run folder holds checkpoints and TensorBoard logs that are large and machine-bound; what a figure
needs is its params.json, progress.csv, best policy and recorded evaluations, and the policy that
`dynacloth select` chose with its record. This copies those (and last_policy.pt with --last) for every
run folder under SOURCE, keeping the folder layout relative to SOURCE, so that `dynacloth evaluate`,
`plot`, `aggregate` and `report` work on DEST from a fresh clone.

    python scripts/keep_runs.py runs/speed results/diagonal-fold-v1 [--last] [--finished] [--no-candidates]

A run that `dynacloth select` has not chosen from yet (no selected_policy.pt) also keeps its candidates'
epoch policies (policies/epoch_*.pt: the last tested epoch and the best-tested ones), so that the
selection can be made on the kept copy when the run folder is gone; --no-candidates leaves them behind
for runs that will never be selected from (the studies' runs: about 4 MB each).

Only runs that have finished an epoch (they hold progress.csv and best_policy.pt) are copied, and with
--finished only those that have all their planned epochs (as `dynacloth report` counts them); each
file is written through a temporary name, so an interrupted copy leaves no half-written file. A copy of
another run at the same place (params.json says it started at another time) loses the files this run
does not hold, so it never keeps that run's evaluations; a copy of the same run keeps the evaluations
made on the copy beside those made on the run (the run's win where both measured the same).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from dynacloth.experiments.curves import read_run
from dynacloth.experiments.files import copy_file_atomically, write_text_atomically
from dynacloth.training.checkpoint import EPOCH_POLICIES_DIR, SELECTED_POLICY_FILE
from dynacloth.training.evaluation_log import EVALUATIONS_FILE, merged_evaluations, read_evaluations
from dynacloth.training.select import candidates

KEPT = (
    "params.json",
    "progress.csv",
    "best_policy.pt",
    "evaluations.json",
    "selected_policy.pt",
    "selection.json",
)
"""What is copied of a run, where it has it (evaluations.json: `dynacloth evaluate --save`;
selected_policy.pt and selection.json: `dynacloth select`)."""


def run_folders(source: Path) -> list[Path]:
    """Folders under source (source included) that hold a run's params.json."""
    return sorted(path.parent for path in source.rglob("params.json"))


def keep(
    run: Path,
    source: Path,
    dest: Path,
    names: tuple[str, ...],
    finished_only: bool = False,
    with_candidates: bool = True,
) -> Path | None:
    if not all((run / name).is_file() for name in ("progress.csv", "best_policy.pt")):
        return None
    if finished_only and not read_run(run).finished:
        return None
    target = dest / run.relative_to(source)
    target.mkdir(parents=True, exist_ok=True)
    another_run = started(target) not in (None, started(run))
    for name in names:
        if name == EVALUATIONS_FILE and (run / name).is_file() and not another_run:
            # Evaluations made on the copy and on the run are all of this run: keep both.
            merged = merged_evaluations(read_evaluations(target), read_evaluations(run))
            write_text_atomically(target / name, json.dumps(merged, indent=2) + "\n")
        elif (run / name).is_file():
            copy_file_atomically(run / name, target / name)
        elif another_run:
            (target / name).unlink(missing_ok=True)
    if with_candidates and not (run / SELECTED_POLICY_FILE).is_file() and (run / EPOCH_POLICIES_DIR).is_dir():
        (target / EPOCH_POLICIES_DIR).mkdir(exist_ok=True)
        for candidate in candidates(run):
            if candidate.policy_file.parent.name == EPOCH_POLICIES_DIR:
                copy_file_atomically(
                    candidate.policy_file, target / EPOCH_POLICIES_DIR / candidate.policy_file.name
                )
    return target


def started(run: Path) -> str | None:
    """When the run in this folder started (its params.json), or None where there is none."""
    path = run / "params.json"
    return json.loads(path.read_text()).get("started") if path.is_file() else None


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("source", type=Path)
    parser.add_argument("dest", type=Path)
    parser.add_argument("--last", action="store_true", help="also copy last_policy.pt")
    parser.add_argument(
        "--finished", action="store_true", help="copy only runs that have all their planned epochs"
    )
    parser.add_argument(
        "--no-candidates",
        action="store_true",
        help="do not copy the epoch policies `dynacloth select` would choose from (runs never selected)",
    )
    args = parser.parse_args()
    if not args.source.is_dir():
        raise SystemExit(f"keep_runs: no such folder: {args.source}")
    names = KEPT + (("last_policy.pt",) if args.last else ())
    runs = run_folders(args.source)
    if not runs:
        raise SystemExit(f"keep_runs: no run folders (with params.json) under {args.source}")
    for run in runs:
        target = keep(
            run,
            args.source,
            args.dest,
            names,
            finished_only=args.finished,
            with_candidates=not args.no_candidates,
        )
        why = "not all its planned epochs" if args.finished else "no finished epoch"
        print(f"{run} -> {target}" if target else f"{run}: skipped ({why})")


if __name__ == "__main__":
    main()
