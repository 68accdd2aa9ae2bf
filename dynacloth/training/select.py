"""select_policy(): of a run's candidate epochs, the policy that does best on validation episodes.

Training keeps as best_policy.pt the epoch whose test episodes (10 in the paper's schedule) scored
highest, and ten episodes rank noisy policies badly. select_policy() plays a few candidates (the epochs
with the highest test success, and the last epoch) on more episodes, drawn from a stream of their own
(VALIDATION_STREAM), and keeps the winner as selected_policy.pt. The winner's validation score is biased
upwards (it is the largest of several noisy scores); the figure to quote is what `dynacloth evaluate
--policy selected` measures on evaluation episodes, which the choice never saw.

selection.json records each candidate's score as soon as it is measured, so a stopped selection goes on
where it was; a candidate is played again only when its file, the episodes or the seed changed. A
finished selection stands while it has scored every candidate the run offers now: a run's kept copy
(scripts/keep_runs.py) holds fewer epoch policies than the run it was chosen from, and choosing again
among those would throw away the winner.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
from pathlib import Path
from typing import Any, NamedTuple

from dynacloth.experiments.files import copy_file_atomically, write_text_atomically
from dynacloth.training.checkpoint import (
    BEST_POLICY_FILE,
    EPOCH_POLICIES_DIR,
    LAST_POLICY_FILE,
    SELECTED_POLICY_FILE,
    load_torch_file,
)
from dynacloth.training.evaluate import evaluate
from dynacloth.training.logger import PROGRESS_FILE, read_progress
from dynacloth.training.rollout import VALIDATION_STREAM

SELECTION_FILE = "selection.json"
DEFAULT_CANDIDATES = 5
DEFAULT_EPISODES = 50


class Candidate(NamedTuple):
    epoch: int
    policy_file: Path
    test_success_rate: float
    """The epoch's test success in progress.csv: what ranked it."""


class Selection(NamedTuple):
    chosen: Candidate
    validation_success_rate: float
    scores: list[dict[str, Any]]
    """selection.json's candidate entries, in the order they were played."""
    path: Path
    """selected_policy.pt."""


def policy_files_by_epoch(run_dir: Path) -> dict[int, Path]:
    """Every policy file the run holds, by the epoch it was saved at: policies/epoch_*.pt, and the best
    and last policies for epochs without one (runs trained before every epoch's policy was kept)."""
    files = {
        int(path.stem.removeprefix("epoch_")): path
        for path in (run_dir / EPOCH_POLICIES_DIR).glob("epoch_*.pt")
    }
    for name in (BEST_POLICY_FILE, LAST_POLICY_FILE):
        if (run_dir / name).is_file():
            files.setdefault(int(load_torch_file(run_dir / name)["epoch"]), run_dir / name)
    return files


def candidates(run_dir: str | os.PathLike[str], count: int = DEFAULT_CANDIDATES) -> list[Candidate]:
    """The last tested epoch and the count - 1 other epochs of highest test success (the later first
    among equals) that have a policy file; fewer when the run holds fewer."""
    run_dir = Path(run_dir)
    if count < 1:
        raise ValueError(f"candidates must be at least 1, got {count}")
    if not (run_dir / PROGRESS_FILE).is_file():
        raise FileNotFoundError(f"{run_dir} holds no {PROGRESS_FILE}: has it finished an epoch?")
    chosen = ranked_candidates(tested_epochs(run_dir / PROGRESS_FILE), policy_files_by_epoch(run_dir), count)
    if not chosen:
        raise FileNotFoundError(f"{run_dir} holds no policy of a tested epoch")
    return chosen


def tested_epochs(progress_file: Path) -> dict[int, float]:
    """Each tested epoch's test success in a progress.csv."""
    return {
        int(row["epoch"]): row["test/success_rate"]
        for row in read_progress(progress_file)
        if not math.isnan(row["test/success_rate"])
    }


def ranked_candidates(tested: dict[int, float], files: dict[int, Path], count: int) -> list[Candidate]:
    """candidates() from the tested epochs' success and the policy files by epoch (none if no tested
    epoch has a file)."""
    pool = [Candidate(epoch, files[epoch], rate) for epoch, rate in tested.items() if epoch in files]
    if not pool:
        return []
    last = max(pool, key=lambda c: c.epoch)
    others = sorted(
        (c for c in pool if c != last), key=lambda c: (c.test_success_rate, c.epoch), reverse=True
    )
    return sorted([last, *others[: count - 1]], key=lambda c: c.epoch)


def file_sha256(path: Path) -> str:
    """The hex sha256 of a file's bytes: which policy a score belongs to, whatever the file is called."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def select_policy(
    run_dir: str | os.PathLike[str],
    count: int = DEFAULT_CANDIDATES,
    episodes: int = DEFAULT_EPISODES,
    seed: int | None = None,
    n_envs: int = 2,
    progress: bool = False,
) -> Selection:
    """Play each of candidates(run_dir, count) on `episodes` validation episodes (reset seeds from
    `seed`, default the run's), and copy the one with the highest success (ties: the higher test
    success, then the later epoch) to selected_policy.pt. Files are written atomically."""
    run_dir = Path(run_dir)
    if episodes < 1:
        raise ValueError(f"episodes must be at least 1, got {episodes}")
    chosen_from = candidates(run_dir, count)
    seed = int(load_torch_file(chosen_from[0].policy_file)["config"]["seed"]) if seed is None else seed
    standing = _standing_selection(run_dir, chosen_from, count, episodes, seed)
    if standing is not None:
        return standing
    known = {(e["epoch"], e["sha256"]): e for e in _read_scores(run_dir, episodes, seed)}
    scores: list[dict[str, Any]] = []
    for candidate in chosen_from:
        digest = file_sha256(candidate.policy_file)
        entry = known.get((candidate.epoch, digest))
        if entry is None:
            result = evaluate(
                run_dir,
                episodes,
                policy=candidate.policy_file,
                seed=seed,
                n_envs=n_envs,
                progress=progress,
                stream=VALIDATION_STREAM,
            )
            entry = {
                "epoch": candidate.epoch,
                "policy": str(candidate.policy_file.relative_to(run_dir)),
                "sha256": digest,
                "test_success_rate": candidate.test_success_rate,
                "validation_success_rate": result.success_rate,
                "ci_low": result.ci_low,
                "ci_high": result.ci_high,
            }
        scores.append(entry)
        _write_selection(run_dir, episodes, seed, scores, chosen=None, count=count)
    best = max(scores, key=lambda e: (e["validation_success_rate"], e["test_success_rate"], e["epoch"]))
    chosen = next(c for c in chosen_from if c.epoch == best["epoch"])
    copy_file_atomically(chosen.policy_file, run_dir / SELECTED_POLICY_FILE)
    _write_selection(run_dir, episodes, seed, scores, chosen=chosen.epoch, count=count)
    return Selection(chosen, best["validation_success_rate"], scores, run_dir / SELECTED_POLICY_FILE)


def read_selection(run_dir: str | os.PathLike[str]) -> dict[str, Any] | None:
    """The run's selection.json, or None."""
    path = Path(run_dir) / SELECTION_FILE
    return json.loads(path.read_text()) if path.is_file() else None


def _standing_selection(
    run_dir: Path, chosen_from: list[Candidate], count: int, episodes: int, seed: int
) -> Selection | None:
    """The run's finished selection, if it was made with the same count, episodes and seed, scored every
    one of chosen_from (the same epoch and bytes), and its winner is still selected_policy.pt; else None.
    Its chosen candidate's file is selected_policy.pt: the winner's epoch file may not be there."""
    record = read_selection(run_dir)
    if record is None or record.get("chosen_epoch") is None:
        return None
    scores = list(record.get("candidates", []))
    # A record from before the count was written: its number of candidates stands for it (where the run
    # offered fewer, choosing again from the recorded scores picks the same winner).
    made_with = (record.get("count", len(scores)), record.get("episodes"), record.get("seed"))
    if made_with != (count, episodes, seed):
        return None
    scored = {(e["epoch"], e["sha256"]) for e in scores}
    if any((c.epoch, file_sha256(c.policy_file)) not in scored for c in chosen_from):
        return None
    winner = next((e for e in scores if e["epoch"] == record["chosen_epoch"]), None)
    selected = run_dir / SELECTED_POLICY_FILE
    if winner is None or not selected.is_file() or file_sha256(selected) != winner["sha256"]:
        return None
    chosen = Candidate(winner["epoch"], selected, winner["test_success_rate"])
    return Selection(chosen, winner["validation_success_rate"], scores, selected)


def _read_scores(run_dir: Path, episodes: int, seed: int) -> list[dict[str, Any]]:
    """The candidate scores of an earlier selection with the same episodes and seed."""
    record = read_selection(run_dir)
    if record is None or (record.get("episodes"), record.get("seed")) != (episodes, seed):
        return []
    return list(record.get("candidates", []))


def _write_selection(
    run_dir: Path, episodes: int, seed: int, scores: list[dict[str, Any]], chosen: int | None, count: int
) -> None:
    record = {
        "episodes": episodes,
        "seed": seed,
        "count": count,
        "chosen_epoch": chosen,
        "candidates": scores,
    }
    write_text_atomically(run_dir / SELECTION_FILE, json.dumps(record, indent=2) + "\n")
