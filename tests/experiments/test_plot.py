"""Learning curves are read back from run folders and drawn from exactly those numbers."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from dynacloth.cli import main
from dynacloth.experiments.curves import find_runs, group_curves, read_run


def fake_run(folder, env_id, method, seed, success, points=None, planned_epochs=None):
    folder.mkdir(parents=True)
    kwargs = {} if points is None else {"observed_points": points}
    config = {"method": method, "seed": seed, "n_epochs": planned_epochs or len(success)}
    params = {"config": config, "env_id": env_id, "env_kwargs": kwargs}
    (folder / "params.json").write_text(json.dumps(params))
    with open(folder / "progress.csv", "w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(["epoch", "test/success_rate", "total/env_steps", "time/epoch_s"])
        for epoch, value in enumerate(success):
            writer.writerow([epoch, value, 4000 * (epoch + 1), 10.0])
    return folder


@pytest.fixture
def sweep(tmp_path):
    fake_run(tmp_path / "a" / "s0", "dynacloth/SidewaysFold-v0", "ddpg-demo-her", 0, [0.0, 0.5, 1.0])
    fake_run(tmp_path / "a" / "s1", "dynacloth/SidewaysFold-v0", "ddpg-demo-her", 1, [0.0, 0.1, 0.3])
    fake_run(tmp_path / "a" / "s2", "dynacloth/SidewaysFold-v0", "ddpg-demo-her", 2, [0.2, 0.3])
    fake_run(tmp_path / "b" / "s0", "dynacloth/SidewaysFold-v0", "ddpg-her", 0, [0.0, 0.0, 0.1])
    fake_run(tmp_path / "c" / "s0", "dynacloth/DiagonalFold-v0", "ddpg-her", 0, [0.4, 0.9, 1.0])
    return tmp_path


def test_groups_hold_every_seed_and_their_median(sweep):
    groups = group_curves([read_run(path) for path in find_runs([sweep])])
    assert [(g.env_id.split("/")[1], g.label) for g in groups] == [
        ("SidewaysFold-v0", "ddpg-demo-her"),
        ("SidewaysFold-v0", "ddpg-her"),
        ("DiagonalFold-v0", "ddpg-her"),
    ]
    demo_her = groups[0]
    np.testing.assert_allclose(demo_her.seeds[:, :2], [[0.0, 0.5], [0.0, 0.1], [0.2, 0.3]])
    assert np.isnan(demo_her.seeds[2, 2])  # the shorter run is padded, not extended
    np.testing.assert_allclose(demo_her.median, [0.0, 0.3, 0.65])


def test_figure_draws_those_numbers(sweep):
    from dynacloth.experiments.plot import build_figure

    figure = build_figure(group_curves([read_run(p) for p in find_runs([sweep])]))
    sideways, diagonal = figure.axes
    curves = [line.get_ydata() for line in sideways.get_lines()]
    # Three light seed lines and the bold median for the first group, then one seed and its median.
    assert len(curves) == 6
    np.testing.assert_allclose(curves[3], [0.0, 0.3, 0.65])
    assert sideways.get_lines()[3].get_linewidth() > sideways.get_lines()[0].get_linewidth()
    np.testing.assert_allclose(diagonal.get_lines()[-1].get_ydata(), [0.4, 0.9, 1.0])


def test_plot_command_writes_the_figure_and_a_table(sweep, capsys):
    assert main(["plot", str(sweep / "a"), str(sweep / "c"), "--out", str(sweep / "fig")]) == 0
    assert (sweep / "fig" / "learning_curves.png").stat().st_size > 1000
    table = (sweep / "fig" / "learning_curves.md").read_text()
    assert "| SidewaysFold-v0 | ddpg-demo-her | 3 | 3 | 0.65 | 0.65 | 10,667 |" in table
    assert "DiagonalFold-v0" in capsys.readouterr().out


def test_group_by_observed_points(tmp_path):
    for points in (4, 8):
        fake_run(tmp_path / f"p{points}", "dynacloth/DiagonalFold-v0", "ddpg-demo-her", 0, [0.1], points)
    groups = group_curves([read_run(p) for p in find_runs([tmp_path])], group_by="observed_points")
    assert [g.label for g in groups] == ["4 points", "8 points"]


def test_group_by_demo_episodes_reads_what_each_run_trained_with(tmp_path):
    for name, method, demos in (
        ("d20", "ddpg-demo-her", 20),
        ("d100", "ddpg-demo-her", 100),
        ("her", "ddpg-her", None),
    ):
        run = fake_run(tmp_path / name, "dynacloth/SidewaysFold-v2", method, 0, [0.1])
        params = json.loads((run / "params.json").read_text())
        params["demo_episodes"] = demos  # as train() records it: None without demonstrations
        (run / "params.json").write_text(json.dumps(params))
    groups = group_curves([read_run(p) for p in find_runs([tmp_path])], group_by="demo_episodes")
    assert sorted(g.label for g in groups) == ["100 demos", "20 demos", "no demos"]


def test_group_by_a_config_field_reads_params_and_the_defaults_of_older_runs(tmp_path, capsys):
    for seed, random_eps in enumerate((0.0, 0.1, 0.0)):
        run = fake_run(
            tmp_path / f"s{seed}", "dynacloth/DiagonalFold-v2", "ddpg-demo-her", seed, [0.1 * seed]
        )
        params = json.loads((run / "params.json").read_text())
        params["config"]["random_eps"] = random_eps
        (run / "params.json").write_text(json.dumps(params))
    fake_run(tmp_path / "old", "dynacloth/DiagonalFold-v2", "ddpg-demo-her", 3, [0.5])
    runs = [read_run(p) for p in find_runs([tmp_path])]
    by_noise = group_curves(runs, group_by="random_eps")
    # The old run's params.json has no random_eps: it ran with the default, 0.1.
    assert {g.label: [r.seed for r in g.runs] for g in by_noise} == {
        "random_eps=0.0": [0, 2],
        "random_eps=0.1": [1, 3],
    }
    assert {g.label: [r.seed for r in g.runs] for g in group_curves(runs, group_by="n_step")} == {
        "n_step=1": [0, 1, 2, 3]
    }
    assert main(["plot", str(tmp_path), "--out", str(tmp_path / "fig"), "--group-by", "random_eps"]) == 0
    assert "random_eps=0.0" in capsys.readouterr().out


def test_folders_without_runs_are_refused(tmp_path, capsys):
    (tmp_path / "empty").mkdir()
    assert main(["plot", str(tmp_path / "empty"), "--out", str(tmp_path / "fig")]) == 2
    assert "no training runs" in capsys.readouterr().err
    with pytest.raises(ValueError, match="group_by"):
        group_curves([], group_by="colour")


@pytest.mark.parametrize(
    "title",
    [
        "DiagonalFold, DDPG + HER + demonstrations (paper configuration)",
        "A much longer title that keeps going: " * 4 + "Supercalifragilisticexpialidociousnessnesses",
    ],
)
def test_long_titles_fit_in_the_figure(tmp_path, title):
    from dynacloth.experiments.plot import build_figure

    fake_run(tmp_path / "r", "dynacloth/DiagonalFold-v1", "ddpg-demo-her", 0, [0.1, 0.4])
    figure = build_figure(group_curves([read_run(tmp_path / "r")]), title=title)
    figure.canvas.draw()
    renderer = figure.canvas.get_renderer()
    extent = figure._suptitle.get_window_extent(renderer)
    assert figure._suptitle.get_text().split() == title.split()  # wrapped, not cut
    assert 0 <= extent.x0 and extent.x1 <= figure.bbox.width
    assert 0 <= extent.y0 and extent.y1 <= figure.bbox.height
    for axis in figure.axes:  # and the axes make room for it
        assert axis.get_tightbbox(renderer).y1 <= extent.y0 + 1


def test_planned_epochs_follow_the_latest_resume(tmp_path):
    folder = fake_run(tmp_path / "r", "dynacloth/DiagonalFold-v1", "ddpg-demo-her", 0, [0.1, 0.4])
    params = json.loads((folder / "params.json").read_text())
    params["resumes"] = [{"from_epoch": 1, "n_epochs": 5, "device": "cpu", "torch_threads": 2}]
    (folder / "params.json").write_text(json.dumps(params))
    run = read_run(folder)
    assert run.planned_epochs == 5 and not run.finished
    assert run.seed == 0 and run.method == "ddpg-demo-her"
