"""The paper's Table 1: success of each task's scripted demonstrator under each randomisation mode.

Every (task, mode, repeat) cell plays ``episodes`` noisy episodes of the demonstrator; the table reports
the mean and standard deviation over repeats of the share that succeeded, beside the paper's figures.
"""

from __future__ import annotations

import json
import os
import time
from collections.abc import Callable, Iterable
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
from tqdm import tqdm

from dynacloth.demos.randomisation import MODES
from dynacloth.experiments.files import write_text_atomically
from dynacloth.sim.versions import LATEST_VERSION, VERSIONS

TASKS: tuple[str, ...] = ("diagonal-fold", "sideways-fold", "place-on-table")
PAPER_TABLE1: dict[str, dict[str, tuple[float, float]]] = {
    "none": {"diagonal-fold": (1.00, 0.00), "sideways-fold": (0.99, 0.01), "place-on-table": (0.52, 0.04)},
    "speed": {"diagonal-fold": (0.99, 0.01), "sideways-fold": (0.41, 0.07), "place-on-table": (0.41, 0.06)},
    "trajectory": {
        "diagonal-fold": (1.00, 0.00),
        "sideways-fold": (0.12, 0.03),
        "place-on-table": (0.09, 0.05),
    },
    "speed+trajectory": {
        "diagonal-fold": (1.00, 0.00),
        "sideways-fold": (0.08, 0.04),
        "place-on-table": (0.14, 0.02),
    },
}
"""Jangir et al. (2020), Table 1: mean +- std success over 3 x 100 episodes (SOFA cloth)."""


@dataclass(frozen=True)
class Table1Config:
    episodes: int = 100
    """Episodes per (task, mode, repeat) cell."""
    repeats: int = 3
    tasks: tuple[str, ...] = TASKS
    modes: tuple[str, ...] = MODES
    action_noise: float = 0.1
    """Std of the Gaussian noise on the velocity actions, as in the recorded demonstrations."""
    seed: int = 0
    """Repeat r of a cell resets its episodes with seeds seed + 100_000 * r + k, for k < episodes."""
    workers: int = 1
    """Processes playing cells side by side."""
    version: str = LATEST_VERSION
    """Environment version whose tasks and demonstrators are played (``v0`` for the first release)."""
    motion: str = "swing"
    """The reference motion each task's demonstrator plays (``swing``: the version's demonstrator; see
    ``dynacloth.demos.motions.REFERENCE_MOTIONS`` for the others). Every task in ``tasks`` must have it."""

    def __post_init__(self) -> None:
        for name in ("episodes", "repeats", "workers"):
            if getattr(self, name) < 1:
                raise ValueError(f"{name}: must be >= 1, got {getattr(self, name)}")
        unknown = [mode for mode in self.modes if mode not in MODES]
        if unknown or not self.modes:
            raise ValueError(f"modes: must be a non-empty subset of {list(MODES)}, got {list(self.modes)}")
        bad_tasks = [task for task in self.tasks if task not in TASKS]
        if bad_tasks or not self.tasks:
            raise ValueError(f"tasks: must be a non-empty subset of {list(TASKS)}, got {list(self.tasks)}")
        if self.version not in VERSIONS:
            raise ValueError(f"version: must be one of {list(VERSIONS)}, got {self.version!r}")
        if not self.action_noise >= 0.0:
            raise ValueError(f"action_noise: must be >= 0, got {self.action_noise}")
        from dynacloth.demos.motions import reference_motion
        from dynacloth.envs import task_entry

        for task in self.tasks:
            try:
                reference_motion(task_entry(task, version=self.version).env_id, self.motion)
            except ValueError as error:
                raise ValueError(f"motion: {error}") from None


@dataclass(frozen=True)
class Cell:
    task: str
    mode: str
    repeat: int
    successes: int
    episodes: int
    seconds: float


CHUNK_EPISODES = 10
"""A cell being played records its progress every this many episodes (play_cell's partial_dir)."""
CELLS_IN_PROGRESS = "cells-in-progress"
"""The folder beside table1.json where cells being played keep their progress."""


def play_cell(
    task: str, mode: str, repeat: int, config: Table1Config, partial_dir: Path | None = None
) -> Cell:
    """Play one cell's episodes (in this process) and count the successes at the final step.

    With partial_dir, the cell's progress (episodes played, successes, the noise generator's state) is
    written there atomically every CHUNK_EPISODES episodes, and a cell whose progress is there goes on
    from it: a killed cell loses at most CHUNK_EPISODES episodes and counts what an uninterrupted one
    would (record_episodes in parts)."""
    import gymnasium as gym

    import dynacloth  # noqa: F401  (registers the environments in a worker process)
    from dynacloth.demos.demonstrators import scripted_demonstrator
    from dynacloth.demos.recording import record_episodes
    from dynacloth.envs import task_entry

    start = time.perf_counter()
    env_id = task_entry(task, version=config.version).env_id
    env = gym.make(env_id)
    demonstrator = scripted_demonstrator(
        env_id, mode, max_speed=env.unwrapped.world_config.gripper.max_speed, motion=config.motion
    )
    seed = config.seed + 100_000 * repeat
    rng = np.random.default_rng(seed)
    progress = _read_progress(partial_dir, task, mode, repeat, config)
    played, successes, earlier_seconds = 0, 0, 0.0
    if progress is not None:
        played, successes, earlier_seconds = progress["played"], progress["successes"], progress["seconds"]
        rng.bit_generator.state = progress["rng"]
    while played < config.episodes:
        n = min(CHUNK_EPISODES, config.episodes - played)
        batch, _ = record_episodes(
            env,
            demonstrator,
            n,
            seed=seed,
            action_noise=config.action_noise,
            only_successful=False,
            rng=rng,
            first_try=played,
        )
        played, successes = played + n, successes + int(batch.is_success[:, -1].sum())
        if partial_dir is not None:
            seconds = earlier_seconds + time.perf_counter() - start
            _write_progress(partial_dir, task, mode, repeat, config, played, successes, seconds, rng)
    env.close()
    return Cell(task, mode, repeat, successes, config.episodes, earlier_seconds + time.perf_counter() - start)


def _progress_path(partial_dir: Path, task: str, mode: str, repeat: int) -> Path:
    return partial_dir / f"{task}_{mode}_{repeat}.json"


def _measures(config: Table1Config) -> dict[str, object]:
    """What a cell's episodes depend on besides its task, mode and repeat."""
    fields = ("episodes", "action_noise", "seed", "version", "motion")
    return {name: getattr(config, name) for name in fields}


def _read_progress(
    partial_dir: Path | None, task: str, mode: str, repeat: int, config: Table1Config
) -> dict | None:
    """The cell's recorded progress, or None where there is none or it was played with other options."""
    if partial_dir is None or not _progress_path(partial_dir, task, mode, repeat).is_file():
        return None
    try:
        record = json.loads(_progress_path(partial_dir, task, mode, repeat).read_text())
    except ValueError:  # not written by _write_progress (which writes whole files): start the cell over
        return None
    return record if isinstance(record, dict) and record.get("measures") == _measures(config) else None


def _write_progress(
    partial_dir: Path,
    task: str,
    mode: str,
    repeat: int,
    config: Table1Config,
    played: int,
    successes: int,
    seconds: float,
    rng: np.random.Generator,
) -> None:
    partial_dir.mkdir(parents=True, exist_ok=True)
    record = {
        "measures": _measures(config),
        "played": played,
        "successes": successes,
        "seconds": seconds,
        "rng": rng.bit_generator.state,
    }
    write_text_atomically(_progress_path(partial_dir, task, mode, repeat), json.dumps(record) + "\n")


def run_table1(
    config: Table1Config,
    progress_bar: bool = True,
    done: Iterable[Cell] = (),
    on_cell: Callable[[Cell], None] | None = None,
    partial_dir: Path | None = None,
) -> list[Cell]:
    """Every cell of the table, in task, mode, repeat order.

    Cells in ``done`` (from an interrupted table of the same config) are taken as they are and not played
    again. ``on_cell`` is called with each cell as soon as it has been played, in the order they finish;
    then its progress file in partial_dir (see play_cell), if any, is removed.
    """
    jobs = table_jobs(config)
    cells: dict[tuple[str, str, int], Cell] = {
        (c.task, c.mode, c.repeat): c for c in done if (c.task, c.mode, c.repeat) in jobs
    }
    to_play = [job for job in jobs if job not in cells]
    bar = tqdm(total=len(to_play), desc="table 1 cells", unit="cell", disable=not progress_bar)

    def finished(cell: Cell) -> None:
        cells[(cell.task, cell.mode, cell.repeat)] = cell
        bar.set_postfix_str(f"{cell.task} {cell.mode}: {cell.successes}/{cell.episodes}")
        bar.update()
        if on_cell is not None:
            on_cell(cell)
        if partial_dir is not None:
            _progress_path(partial_dir, cell.task, cell.mode, cell.repeat).unlink(missing_ok=True)

    if config.workers == 1:
        for job in to_play:
            finished(play_cell(*job, config, partial_dir))
    else:
        with ProcessPoolExecutor(max_workers=config.workers) as pool:
            futures = [pool.submit(play_cell, *job, config, partial_dir) for job in to_play]
            for future in as_completed(futures):
                finished(future.result())
    bar.close()
    if partial_dir is not None and partial_dir.is_dir() and not any(partial_dir.iterdir()):
        partial_dir.rmdir()
    return [cells[job] for job in jobs]


def missing_cells(config: Table1Config, cells: Iterable[Cell]) -> int:
    """How many of the config's (task, mode, repeat) cells ``cells`` lacks."""
    have = {(c.task, c.mode, c.repeat) for c in cells}
    return sum(job not in have for job in table_jobs(config))


def table_jobs(config: Table1Config) -> list[tuple[str, str, int]]:
    """The config's (task, mode, repeat) cells, in task, mode, repeat order."""
    return [(t, m, r) for t in config.tasks for m in config.modes for r in range(config.repeats)]


def summarise(cells: list[Cell]) -> dict[str, dict[str, dict[str, float]]]:
    """{mode: {task: {"mean", "std", "episodes"}}} of per-repeat success rates (std over repeats)."""
    summary: dict[str, dict[str, dict[str, float]]] = {}
    for mode in dict.fromkeys(cell.mode for cell in cells):
        for task in dict.fromkeys(cell.task for cell in cells):
            rates = [c.successes / c.episodes for c in cells if c.mode == mode and c.task == task]
            if rates:
                summary.setdefault(mode, {})[task] = {
                    "mean": float(np.mean(rates)),
                    "std": float(np.std(rates)),
                    "episodes": float(sum(c.episodes for c in cells if c.mode == mode and c.task == task)),
                }
    return summary


def markdown_table(cells: list[Cell]) -> str:
    """Our mean +- std per cell, the paper's figure beside it."""
    summary = summarise(cells)
    tasks = list(dict.fromkeys(cell.task for cell in cells))
    lines = [
        "| randomisation | " + " | ".join(f"{task} (ours / paper)" for task in tasks) + " |",
        "|---|" + "---|" * len(tasks),
    ]
    for mode, row in summary.items():
        entries = []
        for task in tasks:
            paper_mean, paper_std = PAPER_TABLE1[mode][task]
            paper = f"{paper_mean:.2f} ± {paper_std:.2f}"
            # A table built a few modes at a time (--update) may lack a task's cell in some modes.
            ours = f"{row[task]['mean']:.2f} ± {row[task]['std']:.2f}" if task in row else "not played"
            entries.append(f"{ours} / {paper}")
        lines.append(f"| {mode} | " + " | ".join(entries) + " |")
    return "\n".join(lines) + "\n"


def read_table1(out_dir: str | os.PathLike[str]) -> tuple[Table1Config, list[Cell]]:
    """The config and cells of a table written by write_table1."""
    path = Path(out_dir) / "table1.json"
    try:
        record = json.loads(path.read_text())
        # A table written before environment versions existed was played on v0.
        values = {"version": "v0", **record["config"]}
        config = Table1Config(**{**values, "tasks": tuple(values["tasks"]), "modes": tuple(values["modes"])})
        cells = [Cell(**cell) for cell in record["cells"]]
    except (OSError, ValueError, KeyError, TypeError) as error:
        raise ValueError(f"{path} is not a readable Table 1 ({error})") from error
    return config, cells


def check_mergeable(kept: Table1Config, played: Table1Config) -> None:
    """Raise ValueError unless cells played with ``played`` may replace cells of a ``kept`` table."""
    for name in ("episodes", "repeats", "action_noise", "seed", "version", "motion"):
        if getattr(kept, name) != getattr(played, name):
            raise ValueError(
                f"cannot update a table with {name}={getattr(kept, name)!r} by cells played with "
                f"{name}={getattr(played, name)!r}; use the same value or write to another --out"
            )


def merge_tables(
    kept: tuple[Table1Config, list[Cell]], played: tuple[Table1Config, list[Cell]]
) -> tuple[Table1Config, list[Cell]]:
    """``kept``'s cells with every (task, mode, repeat) that ``played`` measured replaced by its cell.

    For re-measuring one task's column (say, after its demonstrator changed) without replaying the
    others. Both tables must have the same episodes, repeats, noise, seed, version and motion, so every
    cell of the result measures the same thing.
    """
    (old, old_cells), (new, new_cells) = kept, played
    check_mergeable(old, new)
    cells = {(c.task, c.mode, c.repeat): c for c in old_cells}
    cells.update({(c.task, c.mode, c.repeat): c for c in new_cells})
    order = sorted(cells, key=lambda key: (TASKS.index(key[0]), MODES.index(key[1]), key[2]))
    config = Table1Config(
        episodes=new.episodes,
        repeats=new.repeats,
        tasks=tuple(t for t in TASKS if t in old.tasks or t in new.tasks),
        modes=tuple(m for m in MODES if m in old.modes or m in new.modes),
        action_noise=new.action_noise,
        seed=new.seed,
        workers=new.workers,
        version=new.version,
        motion=new.motion,
    )
    return config, [cells[key] for key in order]


def write_table1(out_dir: str | os.PathLike[str], config: Table1Config, cells: list[Cell]) -> Path:
    """Write table1.json (config, every cell, summary, paper figures) and table1.md; return out_dir."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    wall = sum(cell.seconds for cell in cells)
    missing = missing_cells(config, cells)
    record = {
        "config": asdict(config),
        "cells": [asdict(cell) for cell in cells],
        "summary": summarise(cells),
        "paper": {mode: {t: list(v) for t, v in row.items()} for mode, row in PAPER_TABLE1.items()},
        "cell_seconds_total": wall,
        "missing_cells": missing,
    }
    write_text_atomically(out / "table1.json", json.dumps(record, indent=2) + "\n")
    motion = "" if config.motion == "swing" else f", demonstrator motion {config.motion}"
    header = (
        f"Scripted demonstrators: success over {config.repeats} x {config.episodes} episodes "
        f"(mean ± std over repeats), action noise {config.action_noise}, environment version "
        f"{config.version}{motion}; {wall:.0f} s of episodes.\n\n"
    )
    if missing:
        expected = len(config.tasks) * len(config.modes) * config.repeats
        header += (
            f"Incomplete: {expected - missing} of {expected} cells played; a mean ± std here is over the "
            "repeats played so far (`dynacloth table1 ... --resume` with the same options plays the "
            "rest).\n\n"
        )
    write_text_atomically(out / "table1.md", header + markdown_table(cells))
    return out
