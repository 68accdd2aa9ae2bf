"""Mean and IQM over runs with stratified-bootstrap intervals, on synthetic runs with known answers."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest

from dynacloth.cli import main
from dynacloth.experiments.aggregate import (
    aggregate,
    bootstrap_interval,
    iqm,
    mean,
    run_score,
    stratified_bootstrap,
)
from dynacloth.experiments.curves import RunCurve

DIAG, SIDE, PLACE = "dynacloth/DiagonalFold-v0", "dynacloth/SidewaysFold-v0", "dynacloth/PlaceOnTable-v0"


def curve(env_id: str, method: str, seed: int, success: list[float], points: int | None = None) -> RunCurve:
    epochs = np.arange(len(success))
    return RunCurve(
        run_dir=Path(f"/runs/{env_id}/{method}/{seed}"),
        env_id=env_id,
        method=method,
        observed_points=points,
        seed=seed,
        epochs=epochs,
        success=np.array(success, dtype=float),
        env_steps=4000.0 * (epochs + 1),
        wall_seconds=1.0,
    )


def fake_run(folder: Path, env_id: str, method: str, seed: int, success: list[float]) -> None:
    """A run folder as train() leaves it, as far as curves.read_run looks."""
    folder.mkdir(parents=True)
    params = {"config": {"method": method, "seed": seed}, "env_id": env_id, "env_kwargs": {}}
    (folder / "params.json").write_text(json.dumps(params))
    with open(folder / "progress.csv", "w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(["epoch", "test/success_rate"])
        writer.writerows(enumerate(success))


def test_iqm_is_the_mean_of_the_middle_half():
    np.testing.assert_allclose(iqm(np.arange(8) / 10), 0.35)  # drops 0.0, 0.1 and 0.6, 0.7
    np.testing.assert_allclose(iqm(np.array([0.0, 0.5, 0.6, 1.0, 100.0])), np.mean([0.5, 0.6, 1.0]))
    np.testing.assert_allclose(iqm(np.array([[1.0, 2.0, 3.0], [0.0, 0.0, 9.0]])), [2.0, 3.0])  # n < 4: no cut


def test_scores_are_the_last_epochs_mean():
    run = curve(DIAG, "ddpg-her", 0, [0.0, 0.2, 0.4, 0.9])
    assert run_score(run) == 0.9
    assert run_score(run, last_k=2) == pytest.approx(0.65)
    assert run_score(run, last_k=10) == pytest.approx(0.375)
    with pytest.raises(ValueError, match="last_k"):
        run_score(run, last_k=0)


def test_runs_all_at_one_give_the_interval_one_one():
    runs = [
        curve(task, "ddpg-demo-her", seed, [0.0, 1.0]) for task in (DIAG, SIDE, PLACE) for seed in range(3)
    ]
    [row] = aggregate(runs)
    assert (row.group, row.runs_per_task, row.epochs) == ("ddpg-demo-her", (3, 3, 3), (2, 2))
    for interval in (row.mean, row.iqm):
        assert (interval.estimate, interval.low, interval.high) == (1.0, 1.0, 1.0)


def test_stratification_keeps_every_task_in_every_resample():
    # Task A's runs all score 0, task B's all 1: every stratified resample has the same share of each.
    strata = [np.zeros(3), np.ones(3)]
    values = stratified_bootstrap(strata, mean, 2000, np.random.default_rng(0))
    assert values.shape == (2000,) and np.all(values == 0.5)
    uneven = stratified_bootstrap([np.zeros(1), np.ones(3)], mean, 500, np.random.default_rng(0))
    assert np.all(uneven == 0.75)  # each task keeps its own number of runs
    # Without strata (one pool of the same six runs) the share of task B would vary from resample to resample.
    pooled = stratified_bootstrap([np.concatenate(strata)], mean, 2000, np.random.default_rng(0))
    assert pooled.min() < 0.5 < pooled.max()


def test_the_interval_holds_the_estimate_and_is_reproducible():
    rng = np.random.default_rng(1)
    strata = [rng.uniform(0, 1, 5), rng.uniform(0.5, 1, 5)]
    first = bootstrap_interval(strata, iqm, 2000, 0.95, np.random.default_rng(7))
    again = bootstrap_interval(strata, iqm, 2000, 0.95, np.random.default_rng(7))
    assert first == again
    assert 0.0 <= first.low <= first.estimate <= first.high <= 1.0
    narrower = bootstrap_interval(strata, iqm, 2000, 0.5, np.random.default_rng(7))
    assert first.low <= narrower.low <= narrower.high <= first.high
    with pytest.raises(ValueError, match="confidence"):
        bootstrap_interval(strata, iqm, confidence=1.0)


def test_the_mean_interval_matches_a_direct_resampling():
    strata = [np.array([0.0, 0.5, 1.0]), np.array([0.2, 0.4])]
    interval = bootstrap_interval(strata, mean, 2000, 0.95, np.random.default_rng(3))
    rng = np.random.default_rng(3)
    first = strata[0][rng.integers(0, 3, size=(2000, 3))]
    second = strata[1][rng.integers(0, 2, size=(2000, 2))]
    expected = np.percentile(np.concatenate([first, second], axis=1).mean(axis=1), [2.5, 97.5])
    np.testing.assert_allclose([interval.low, interval.high], expected)
    assert interval.estimate == pytest.approx(np.mean([0.0, 0.5, 1.0, 0.2, 0.4]))


def test_groups_follow_group_by_and_pool_tasks():
    runs = [
        curve(DIAG, "ddpg-her", 0, [0.2], points=4),
        curve(DIAG, "ddpg-her", 1, [0.4], points=8),
        curve(SIDE, "ddpg-demo-her", 0, [0.9], points=4),
        curve(SIDE, "ddpg-her", 0, [0.0, 0.6], points=8),
    ]
    by_method = aggregate(runs, group_by="method")
    assert [(r.group, r.tasks, r.runs_per_task, r.epochs) for r in by_method] == [
        ("ddpg-her", (DIAG, SIDE), (2, 1), (1, 2)),
        ("ddpg-demo-her", (SIDE,), (1,), (1, 1)),
    ]
    assert by_method[0].mean.estimate == pytest.approx(0.4)
    by_points = aggregate(runs, group_by="observed_points")
    assert [r.group for r in by_points] == ["4 points", "8 points"]
    with pytest.raises(ValueError, match="group_by"):
        aggregate(runs, group_by="seed")


def test_aggregate_command_prints_the_table(tmp_path, capsys):
    for seed, final in enumerate([0.2, 0.6, 1.0]):
        fake_run(tmp_path / "d" / f"s{seed}", DIAG, "ddpg-demo-her", seed, [0.0, final])
        fake_run(tmp_path / "s" / f"s{seed}", SIDE, "ddpg-demo-her", seed, [0.0, 1.0 - final])
    (tmp_path / "empty").mkdir()
    (tmp_path / "empty" / "progress.csv").write_text("epoch,test/success_rate\n")
    (tmp_path / "empty" / "params.json").write_text("{}")
    json_path = tmp_path / "agg.json"
    assert main(["aggregate", str(tmp_path), "--resamples", "200", "--json", str(json_path)]) == 0
    captured = capsys.readouterr()
    assert "| ddpg-demo-her | 2 | 3+3 | 2 | 0.50 [" in captured.out
    assert "no epochs logged yet" in captured.err
    assert '"group": "ddpg-demo-her"' in json_path.read_text()
