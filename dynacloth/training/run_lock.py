"""An exclusive lock on a run folder, so that two trainings never write the same checkpoint and CSV.

The lock is an OS advisory lock (``flock``) on ``.lock`` inside the folder: it is released when the holder
exits for any reason, kill -9 included, so a killed run never leaves a stale lock behind. Platforms without
``fcntl`` (Windows) train without the lock.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator
from pathlib import Path

try:
    import fcntl
except ImportError:  # pragma: no cover - Windows
    fcntl = None  # type: ignore[assignment]

LOCK_FILE = ".lock"


class RunInUseError(RuntimeError):
    """Another process is training into the same run folder."""


@contextlib.contextmanager
def locked_run_dir(run_dir: Path) -> Iterator[None]:
    """Hold the run folder's lock for the duration of the block; raise RunInUseError if it is held."""
    run_dir.mkdir(parents=True, exist_ok=True)
    if fcntl is None:  # pragma: no cover - Windows
        yield
        return
    fd = os.open(run_dir / LOCK_FILE, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise RunInUseError(
                f"{run_dir} is in use by another training process; wait for it to stop or choose another "
                "output directory"
            ) from None
        yield
    finally:
        os.close(fd)  # closing the descriptor releases the lock


def check_run_dir_free(run_dir: Path) -> None:
    """Raise RunInUseError now if another process holds run_dir's lock (for commands that do minutes of
    work, such as recording demonstrations, before they train and take the lock themselves)."""
    if run_dir.is_dir():
        with locked_run_dir(run_dir):
            pass
