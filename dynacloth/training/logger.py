"""Per-epoch scalars to progress.csv and, when the tensorboard package is installed, TensorBoard."""

from __future__ import annotations

import csv
import math
import warnings
from collections.abc import Mapping
from pathlib import Path
from typing import Any

PROGRESS_FILE = "progress.csv"

PROGRESS_COLUMNS: tuple[str, ...] = (
    "epoch",
    "test/success_rate",
    "train/success_rate",
    "test/mean_q",
    "train/mean_q",
    "losses/actor",
    "losses/critic",
    "losses/bc",
    "losses/q_filter_pass_rate",
    "time/epoch_s",
    "time/collect_s",
    "time/learn_s",
    "time/test_s",
    "time/cpu_s",
    "total/env_steps",
    "total/episodes",
)
"""progress.csv's header; every column but "epoch" is also a TensorBoard tag. The time/ columns but the
last are wall seconds: the epoch's, then the busy time of collecting, learning and testing within it
(collecting and learning overlap with DDPGConfig.overlap_collection; with overlap_test, the test runs
during the next epoch and time/epoch_s leaves it out). time/cpu_s is the epoch's CPU time, of the
training process (all its threads), the collector process and the tester process. A run resumed from an
older progress.csv keeps its rows, with the columns it lacked left empty."""


def read_progress(path: Path) -> list[dict[str, float]]:
    """progress.csv's rows as floats (NaN where empty or "nan")."""
    with open(path, newline="") as handle:
        return [{key: _to_float(value) for key, value in row.items()} for row in csv.DictReader(handle)]


def _to_float(text: str) -> float:
    return math.nan if text in ("", "nan") else float(text)


def _format(value: float) -> str:
    """Ints as ints; floats with repr, which reads back to the identical float."""
    return str(value) if isinstance(value, int) else repr(float(value))


def truncate_progress(path: Path, keep_epochs: int) -> None:
    """Drop rows of epochs >= keep_epochs: work a killed run logged after its last checkpoint."""
    if not path.exists():
        return
    with open(path, newline="") as handle:
        rows = [row for row in csv.DictReader(handle) if int(float(row["epoch"])) < keep_epochs]
    with open(path, "w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=PROGRESS_COLUMNS)
        writer.writeheader()
        writer.writerows(rows)


class RunLogger:
    """Appends one row per epoch to progress.csv and mirrors it as TensorBoard scalars."""

    def __init__(self, run_dir: Path) -> None:
        self.path = run_dir / PROGRESS_FILE
        if not self.path.exists():
            with open(self.path, "w", newline="") as handle:
                csv.DictWriter(handle, fieldnames=PROGRESS_COLUMNS).writeheader()
        self._tensorboard = _open_tensorboard(run_dir / "tensorboard")

    def log_epoch(self, metrics: Mapping[str, float]) -> None:
        missing = set(PROGRESS_COLUMNS) - set(metrics)
        if missing:
            raise ValueError(f"epoch metrics lack {sorted(missing)}")
        with open(self.path, "a", newline="") as handle:
            csv.DictWriter(handle, fieldnames=PROGRESS_COLUMNS, extrasaction="ignore").writerow(
                {key: _format(metrics[key]) for key in PROGRESS_COLUMNS}
            )
        if self._tensorboard is not None:
            step = int(metrics["epoch"])
            for key in PROGRESS_COLUMNS[1:]:
                self._tensorboard.add_scalar(key, float(metrics[key]), step)
            self._tensorboard.flush()

    def close(self) -> None:
        if self._tensorboard is not None:
            self._tensorboard.close()


def _open_tensorboard(log_dir: Path) -> Any:
    try:
        from torch.utils.tensorboard import SummaryWriter
    except ImportError:
        warnings.warn(
            "the tensorboard package is not installed: TensorBoard scalars are skipped "
            "(progress.csv is still written); pip install tensorboard to get them",
            stacklevel=3,
        )
        return None
    return SummaryWriter(log_dir=str(log_dir))
