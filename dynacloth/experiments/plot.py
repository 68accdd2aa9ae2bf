"""Figures of learning curves: per task, test success vs epoch, the median over seeds in bold and each
seed lighter in the same colour (as in the paper's figures)."""

from __future__ import annotations

import os
import textwrap
from pathlib import Path

import numpy as np

from dynacloth.experiments.curves import CurveGroup


def plot_groups(groups: list[CurveGroup], out_path: str | os.PathLike[str], title: str = "") -> Path:
    """Write build_figure(groups) to out_path (format from its suffix, e.g. .png or .pdf)."""
    figure = build_figure(groups, title)
    out = Path(out_path)
    out.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(out, dpi=120)
    _pyplot().close(figure)
    return out


def _pyplot():
    try:
        import matplotlib
    except ModuleNotFoundError as error:
        raise ValueError("plotting needs matplotlib: pip install 'dynacloth[train]'") from error
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def build_figure(groups: list[CurveGroup], title: str = ""):
    """A matplotlib figure with one subplot per task; per group, one light line per seed, then the
    median in bold (so each axis's last line of a colour is that group's median)."""
    plt = _pyplot()

    tasks = list(dict.fromkeys(group.env_id for group in groups))
    labels = list(dict.fromkeys(group.label for group in groups))
    colours = {label: plt.get_cmap("tab10")(index % 10) for index, label in enumerate(labels)}
    # Constrained layout makes room for the (possibly several-line) suptitle as well as the labels.
    figure, axes = plt.subplots(
        1, len(tasks), figsize=(4.2 * len(tasks), 3.4), squeeze=False, layout="constrained"
    )
    for axis, task in zip(axes[0], tasks, strict=True):
        for group in (g for g in groups if g.env_id == task):
            colour = colours[group.label]
            for seed_curve in group.seeds:
                axis.plot(group.epochs, seed_curve, color=colour, alpha=0.3, linewidth=1.0)
            axis.plot(
                group.epochs,
                group.median,
                color=colour,
                linewidth=2.5,
                label=f"{group.label} (n={len(group.runs)})",
            )
        axis.set_title(task.split("/")[-1])
        axis.set_xlabel("epoch")
        axis.set_ylim(-0.03, 1.03)
        axis.grid(alpha=0.3)
        axis.legend(fontsize=8, loc="upper left")
    axes[0][0].set_ylabel("test success rate")
    if title:
        fit_suptitle(figure, title)
    return figure


def fit_suptitle(figure, title: str, margin: float = 0.96):
    """figure.suptitle(title), wrapped at word boundaries into as few lines as keep it within `margin`
    of the figure's width (a single word longer than that is shrunk instead); returns the Text artist."""
    text = figure.suptitle(title)
    renderer = figure.canvas.get_renderer()
    limit = margin * figure.bbox.width
    width = len(title)
    while text.get_window_extent(renderer).width > limit and width > 1:
        width = max(1, int(width * 0.9))
        text.set_text(textwrap.fill(title, width, break_long_words=False))
    while text.get_window_extent(renderer).width > limit and text.get_fontsize() > 4:
        text.set_fontsize(text.get_fontsize() * 0.9)
    return text


def curve_table(groups: list[CurveGroup]) -> str:
    """Markdown: per task and group, runs, epochs, final and best median success, env steps, CPU time."""
    lines = [
        "| task | group | runs | epochs | final median | best median | env steps / run | wall time / run |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for group in groups:
        median = group.median
        steps = np.mean([run.env_steps[-1] for run in group.runs])
        wall = np.mean([run.wall_seconds for run in group.runs])
        lines.append(
            f"| {group.env_id.split('/')[-1]} | {group.label} | {len(group.runs)} | {len(group.epochs)} | "
            f"{median[-1]:.2f} | {np.nanmax(median):.2f} | {steps:,.0f} | {wall / 60:.1f} min |"
        )
    return "\n".join(lines) + "\n"
