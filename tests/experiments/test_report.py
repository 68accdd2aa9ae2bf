"""The report checks each claim only against runs that can test it, and says which way they point."""

from __future__ import annotations

import json

import pytest

from dynacloth.cli import main
from dynacloth.experiments.report import table1_claims
from dynacloth.experiments.table1 import PAPER_TABLE1
from tests.experiments.test_plot import fake_run

DIAG, SIDE, PLACE = "dynacloth/DiagonalFold-v0", "dynacloth/SidewaysFold-v0", "dynacloth/PlaceOnTable-v0"


def test_report_marks_claims_supported_refuted_or_untested(tmp_path, capsys) -> None:
    runs = tmp_path / "ablation"
    for seed in range(3):
        for env_id, her, demo_her in ((DIAG, 0.9, 1.0), (SIDE, 0.0, 0.9), (PLACE, 0.1, 0.3)):
            fake_run(runs / env_id[10:] / "her" / f"s{seed}", env_id, "ddpg-her", seed, [0.0, her, her, her])
            fake_run(runs / env_id[10:] / "dh" / f"s{seed}", env_id, "ddpg-demo-her", seed, [0, 0, demo_her])
    table1 = tmp_path / "table1"
    table1.mkdir()
    summary = {
        mode: {
            "diagonal-fold": {"mean": 1.0, "episodes": 150},
            "sideways-fold": {"mean": 0.98 if mode == "none" else 0.3, "episodes": 150},
            "place-on-table": {"mean": 0.6 if mode == "none" else 0.55, "episodes": 150},  # p 0.19
        }
        for mode in ("none", "speed", "trajectory", "speed+trajectory")
    }
    (table1 / "table1.json").write_text(json.dumps({"summary": summary}))
    (table1 / "table1.md").write_text("| table |\n")
    out = tmp_path / "report"
    assert main(["report", "--table1", str(table1), "--ablation", str(runs), "--out", str(out)]) == 0
    report = (out / "report.md").read_text()
    assert (out / "ablation.png").is_file() and "![Ablation](ablation.png)" in report

    def status(claim: str) -> str:
        line = next(line for line in report.splitlines() if line.startswith(f"| {claim}"))
        return line.split("|")[2].strip()

    assert status("DDPG + HER solves the static task") == "**supported**"
    assert status("DDPG + HER does not solve the dynamic tasks") == "**supported**"
    assert status("DDPG + HER + demonstrations solves all three tasks") == "**not supported**"  # placing 0.3
    assert status("DDPG alone solves no task") == "**not tested**"  # no ddpg runs were given
    assert status("Speed and trajectory randomisation hurt sideways-fold") == "**supported**"
    assert status("Speed and trajectory randomisation hurt place-on-table") == "**not supported**"  # p 0.19
    assert status("8 observed points do at least as well as 4") == "**not tested**"
    assert "Total:" in report and "18 runs" in report


def test_table1_claims_without_results_are_untested() -> None:
    assert {v.status for v in table1_claims({})} == {"not tested"}


def test_the_papers_own_table1_supports_its_claims_about_randomisation() -> None:
    paper = {
        mode: {task: {"mean": mean, "episodes": 300} for task, (mean, _) in row.items()}
        for mode, row in PAPER_TABLE1.items()
    }  # 3 repeats of 100 episodes a cell
    verdicts = {v.claim.split(" (")[0]: v for v in table1_claims(paper)}
    assert verdicts["Randomisation leaves the static task nearly untouched"].status == "supported"
    for task in ("sideways-fold", "place-on-table"):
        verdict = verdicts[f"Speed and trajectory randomisation hurt {task} significantly"]
        assert verdict.status == "supported", verdict.evidence
    placing = verdicts["Speed and trajectory randomisation hurt place-on-table significantly"]
    assert "speed +0.11 (p 0.0035)" in placing.evidence  # z = 0.11 / 0.0407 = 2.70


def test_a_drop_within_chance_is_not_significant() -> None:
    from dynacloth.experiments.report import drop_p_value

    assert drop_p_value({"mean": 0.5, "episodes": 20}, {"mean": 0.4, "episodes": 20}) > 0.2
    assert drop_p_value({"mean": 0.5, "episodes": 2000}, {"mean": 0.4, "episodes": 2000}) < 1e-9
    assert drop_p_value({"mean": 0.4, "episodes": 150}, {"mean": 0.5, "episodes": 150}) > 0.9  # a rise
    assert drop_p_value({"mean": 1.0, "episodes": 150}, {"mean": 1.0, "episodes": 150}) == 1.0


def test_an_untested_claim_names_the_missing_runs_and_shows_the_others() -> None:
    from dynacloth.experiments.report import method_claims

    verdicts = {
        v.claim: v for v in method_claims({("dynacloth/DiagonalFold", "ddpg-demo-her"): [1.0, 0.8, 0.9]})
    }
    verdict = verdicts["DDPG + HER + demonstrations solves all three tasks"]
    assert verdict.status == "not tested"
    assert verdict.evidence == (
        "no runs of SidewaysFold ddpg-demo-her, PlaceOnTable ddpg-demo-her; "
        "median final success so far: DiagonalFold ddpg-demo-her: 0.90"
    )


def test_a_claim_decided_on_fewer_seeds_than_the_papers_names_them_and_is_provisional(tmp_path) -> None:
    from dynacloth.experiments.report import method_claims

    verdicts = {v.claim: v for v in method_claims({("dynacloth/DiagonalFold", "ddpg-her"): [0.5]})}
    verdict = verdicts["DDPG + HER solves the static task"]
    assert verdict.status == "not supported" and verdict.short_of_seeds
    assert verdict.evidence == "median final success: DiagonalFold ddpg-her: 0.50 (1 of 3 seeds)"

    fake_run(tmp_path / "runs" / "her", DIAG, "ddpg-her", 0, [0.0, 0.5, 0.5, 0.5])
    assert main(["report", "--ablation", str(tmp_path / "runs"), "--out", str(tmp_path / "report")]) == 0
    report = (tmp_path / "report" / "report.md").read_text()
    assert "a cell of fewer than the paper's 3 seeds (1 of 13, their seeds named" in report


def test_runs_stopped_before_their_planned_epochs_are_flagged(tmp_path) -> None:
    fake_run(tmp_path / "runs" / "done", DIAG, "ddpg-her", 0, [0.0, 0.5, 0.9])
    fake_run(tmp_path / "runs" / "cut", DIAG, "ddpg-her", 1, [0.0, 0.2], planned_epochs=50)
    assert main(["report", "--ablation", str(tmp_path / "runs"), "--out", str(tmp_path / "report")]) == 0
    report = (tmp_path / "report" / "report.md").read_text()
    assert "1 of 2 runs stopped before their planned epochs" in report
    assert "| 2 of 50 |" in report and "| 3 |" in report


def test_a_sweep_run_stopped_by_its_budget_counts_as_unfinished(tmp_path) -> None:
    from dynacloth.experiments.curves import read_run
    from dynacloth.experiments.sweep.status import STOPPED_BY_BUDGET, RunStatus, write_status

    run = fake_run(tmp_path / "run", DIAG, "ddpg-her", 0, [0.0, 0.2])  # params.json says n_epochs = 2
    assert read_run(run).finished
    write_status(run, RunStatus("run", str(run), STOPPED_BY_BUDGET, epochs=2, n_epochs=50))
    assert read_run(run).planned_epochs == 50 and not read_run(run).finished


def test_a_run_without_epochs_yet_is_skipped_not_fatal(tmp_path, capsys) -> None:
    fake_run(tmp_path / "runs" / "done", DIAG, "ddpg-her", 0, [0.0, 0.5, 0.9])
    fake_run(tmp_path / "runs" / "just-started", DIAG, "ddpg-her", 1, [])
    with pytest.warns(UserWarning, match="no epochs logged yet"):
        assert main(["report", "--ablation", str(tmp_path / "runs"), "--out", str(tmp_path / "report")]) == 0
    assert "| 3 |" in (tmp_path / "report" / "report.md").read_text()
    assert main(["plot", str(tmp_path / "runs"), "--out", str(tmp_path / "fig")]) == 0
    assert "skipped:" in capsys.readouterr().err


def test_compute_table_sums_cpu_time_where_runs_record_it(tmp_path) -> None:
    from dynacloth.experiments.curves import read_run
    from dynacloth.experiments.report import _compute_table

    old = read_run(fake_run(tmp_path / "old", DIAG, "ddpg-her", 0, [0.1, 0.2]))
    new = fake_run(tmp_path / "new", DIAG, "ddpg-her", 1, [0.1, 0.2])
    rows = (new / "progress.csv").read_text().splitlines()
    rows = [rows[0] + ",time/cpu_s"] + [row + ",1800" for row in rows[1:]]
    (new / "progress.csv").write_text("\n".join(rows) + "\n")
    assert old.cpu_seconds is None and read_run(new).cpu_seconds == 3600.0
    table = _compute_table([old, read_run(new)])
    assert "not recorded" in table and "| 1.00 h |" in table
    assert "16,000 env steps over 2 runs; 1.0 h of CPU time (1 of the runs record it)" in table


def test_the_ablations_8_point_runs_serve_the_observation_study_and_count_once(tmp_path) -> None:
    ablation, observation = tmp_path / "ablation", tmp_path / "observation"
    for seed in range(2):
        fake_run(ablation / "dh" / "p8" / f"s{seed}", DIAG, "ddpg-demo-her", seed, [0.5, 1.0], points=8)
        fake_run(ablation / "her" / "p8" / f"s{seed}", DIAG, "ddpg-her", seed, [0.5, 0.9], points=8)
        fake_run(observation / "p4" / f"s{seed}", DIAG, "ddpg-demo-her", seed, [0.1, 0.4], points=4)
    args = ["report", "--ablation", str(ablation), "--observation", str(observation), str(ablation / "dh")]
    assert main([*args, "--out", str(tmp_path / "report")]) == 0
    report = (tmp_path / "report" / "report.md").read_text()
    assert "over 6 runs" in report  # not 8: the two 8-point runs are listed once under Compute
    line = next(line for line in report.splitlines() if "as well as 4 on every task" in line)
    assert "DiagonalFold 8 points: 0.75 (2 of 3 seeds); DiagonalFold 4 points: 0.25 (2 of 3 seeds)" in line
    # "every task": one task's runs cannot decide it, and the tasks without runs are named
    assert "**not tested**" in line and "no runs of SidewaysFold 8 points, SidewaysFold 4 points" in line


def test_runs_of_v1_are_judged_and_versions_are_not_mixed(tmp_path, capsys) -> None:
    side_v1 = "dynacloth/SidewaysFold-v1"
    for seed, curve in enumerate(([0.2, 0.9, 1.0, 0.9], [0.1, 0.8, 0.9, 1.0])):
        fake_run(tmp_path / "v1" / f"s{seed}", side_v1, "ddpg-demo-her", seed, curve)
    assert main(["report", "--ablation", str(tmp_path / "v1"), "--out", str(tmp_path / "report")]) == 0
    report = (tmp_path / "report" / "report.md").read_text()
    assert "Runs on the tasks' v1." in report
    assert "SidewaysFold ddpg-demo-her: 0.92" in report  # median of the seeds' last-3-epoch means
    fake_run(tmp_path / "mixed" / "v0", SIDE, "ddpg-demo-her", 0, [0.0, 0.1, 0.2])
    fake_run(tmp_path / "mixed" / "v1", side_v1, "ddpg-demo-her", 1, [0.0, 0.1, 0.2])
    assert main(["report", "--ablation", str(tmp_path / "mixed"), "--out", str(tmp_path / "report2")]) != 0
    assert "the runs of a task are of several env versions (SidewaysFold: v0, v1)" in capsys.readouterr().err
    assert not (tmp_path / "report2" / "report.md").exists()


def test_tasks_may_differ_in_version_as_a_suite_version_has_them(tmp_path) -> None:
    # v2 changed the folding tasks only: its study has SidewaysFold-v2 runs beside PlaceOnTable-v1 ones.
    fake_run(tmp_path / "runs" / "side", "dynacloth/SidewaysFold-v2", "ddpg-demo-her", 0, [0.2, 0.9])
    fake_run(tmp_path / "runs" / "place", "dynacloth/PlaceOnTable-v1", "ddpg-demo-her", 0, [0.1, 0.8])
    assert main(["report", "--ablation", str(tmp_path / "runs"), "--out", str(tmp_path / "report")]) == 0
    assert "Runs on SidewaysFold-v2, PlaceOnTable-v1." in (tmp_path / "report" / "report.md").read_text()


def test_recorded_evaluations_of_best_policies_are_reported_with_their_median(tmp_path) -> None:
    from pathlib import Path

    from dynacloth.training.evaluate import EvalResult
    from dynacloth.training.evaluation_log import record_evaluation

    side_v1 = "dynacloth/SidewaysFold-v1"
    for seed, rate in enumerate((0.93, 0.96, 0.5)):
        run = fake_run(tmp_path / "runs" / f"s{seed}", side_v1, "ddpg-demo-her", seed, [0.2, 0.9, 1.0])
        measured = EvalResult(rate, rate - 0.05, rate + 0.03, 100, Path("best_policy.pt"), None, 500, 2)
        record_evaluation(run, measured)
    fake_run(tmp_path / "runs" / "unevaluated", side_v1, "ddpg-her", 0, [0.0, 0.1])
    assert main(["report", "--ablation", str(tmp_path / "runs"), "--out", str(tmp_path / "report")]) == 0
    report = (tmp_path / "report" / "report.md").read_text()
    assert "## Best policies on fresh episodes" in report
    assert "| 0.96 (0.91-0.99) on 100, seed 500 |" in report
    assert "Median over seeds: SidewaysFold ddpg-demo-her: 0.93 over 3 seeds." in report
    assert "unevaluated" not in report.split("## Best policies")[1].split("## Compute")[0]
    assert report.count("| - |") == 3  # no run's evaluation measured its anchor points yet


def test_the_anchor_points_drift_is_reported_from_the_evaluation_that_measured_it(tmp_path) -> None:
    from pathlib import Path

    from dynacloth.training.evaluate import EvalResult
    from dynacloth.training.evaluation_log import record_evaluation

    run = fake_run(tmp_path / "runs" / "s0", "dynacloth/SidewaysFold-v1", "ddpg-demo-her", 0, [0.2, 0.9])
    policy = Path("best_policy.pt")
    record_evaluation(run, EvalResult(0.9, 0.8, 0.95, 100, policy, None, 500, 1))
    drifts = (0.20, 0.17, 0.02, 0.16)  # the third episode failed, the others slid the cloth
    record_evaluation(run, EvalResult(0.75, 0.3, 0.95, 4, policy, None, 500, 1, 0.0, drifts, 3))
    assert main(["report", "--ablation", str(tmp_path / "runs"), "--out", str(tmp_path / "report")]) == 0
    row = next(line for line in (tmp_path / "report" / "report.md").read_text().splitlines() if "| `" in line)
    assert "| 0.90 (0.80-0.95) on 100, seed 500 | 16.5 cm; 3 of 3 (on 4, seed 500) |" in row


def test_selected_policies_have_a_table_of_their_own(tmp_path) -> None:
    from pathlib import Path

    from dynacloth.training.evaluate import EvalResult
    from dynacloth.training.evaluation_log import record_evaluation

    run = fake_run(tmp_path / "runs" / "s0", "dynacloth/SidewaysFold-v1", "ddpg-demo-her", 0, [0.2, 0.9])
    record_evaluation(run, EvalResult(0.7, 0.6, 0.8, 100, Path("best_policy.pt"), None, 500, 1))
    assert main(["report", "--ablation", str(tmp_path / "runs"), "--out", str(tmp_path / "report")]) == 0
    assert "## Selected policies" not in (tmp_path / "report" / "report.md").read_text()
    record_evaluation(run, EvalResult(0.85, 0.77, 0.91, 100, Path("selected_policy.pt"), None, 500, 0))
    assert main(["report", "--ablation", str(tmp_path / "runs"), "--out", str(tmp_path / "report")]) == 0
    best, selected = (tmp_path / "report" / "report.md").read_text().split("## Selected policies")
    assert "| 0.70 (0.60-0.80) on 100, seed 500 |" in best and "0.85" not in best.split("## Best")[1]
    assert "| selected policy's epoch |" in selected
    assert "| 0 | 0.85 (0.77-0.91) on 100, seed 500 |" in selected
    assert "Median over seeds: SidewaysFold ddpg-demo-her: 0.85 over 1 seed." in selected


def test_a_mean_of_exactly_the_solved_level_counts_as_solved(tmp_path) -> None:
    # (0.9 + 0.7 + 0.8) / 3 is 0.7999999999999999 in floating point: still "solved" (>= 0.8).
    for seed in range(3):
        fake_run(tmp_path / "runs" / f"s{seed}", DIAG, "ddpg-her", seed, [0.0, 0.9, 0.7, 0.8])
    assert main(["report", "--ablation", str(tmp_path / "runs"), "--out", str(tmp_path / "report")]) == 0
    line = next(
        line
        for line in (tmp_path / "report" / "report.md").read_text().splitlines()
        if line.startswith("| DDPG + HER solves the static task")
    )
    assert "**supported**" in line and "0.80" in line
