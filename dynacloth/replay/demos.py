"""Demonstration files: an .npz holding one EpisodeBatch under its field names."""

from __future__ import annotations

import os
import zipfile
from pathlib import Path

import numpy as np

from dynacloth.replay.episode import EPISODE_KEYS, EpisodeBatch, validate_episode_batch


def save_demos(path: str | os.PathLike[str], episodes: EpisodeBatch) -> Path:
    """Write episodes to an uncompressed .npz (atomically: a temporary file, then os.replace)."""
    path = Path(path)
    episodes = validate_episode_batch(episodes, source=str(path))
    path.parent.mkdir(parents=True, exist_ok=True)
    temporary = path.with_name(path.name + ".tmp")
    with open(temporary, "wb") as handle:
        np.savez(handle, **dict(zip(EPISODE_KEYS, episodes, strict=True)))
        handle.flush()
        os.fsync(handle.fileno())
    os.replace(temporary, path)
    return path


def load_demos(path: str | os.PathLike[str]) -> EpisodeBatch:
    """Read and validate a demonstration .npz; raise ValueError saying what is wrong with it."""
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"demonstration file {path} does not exist")
    try:
        with np.load(path, allow_pickle=False) as archive:
            arrays = {key: archive[key] for key in EPISODE_KEYS if key in archive.files}
    except (zipfile.BadZipFile, EOFError, OSError, ValueError) as error:
        raise ValueError(f"{path}: not a readable .npz (truncated or corrupt?): {error}") from error
    missing = [key for key in EPISODE_KEYS if key not in arrays]
    if missing:
        raise ValueError(f"{path}: missing arrays {missing}; a demonstration file holds {list(EPISODE_KEYS)}")
    return validate_episode_batch(EpisodeBatch(**arrays), source=str(path))
