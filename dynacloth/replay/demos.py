"""Demonstration files: an .npz holding one EpisodeBatch under its field names, and optional metadata.

The metadata (how the episodes were made) is one JSON object stored as a 1-element string array under
``METADATA_KEY``, so the file still loads with ``allow_pickle=False``. ``load_demos`` reads only the
episode arrays and ignores every other key, so files with and without metadata load alike.
"""

from __future__ import annotations

import json
import os
import zipfile
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from dynacloth.replay.episode import EPISODE_KEYS, EpisodeBatch, validate_episode_batch

METADATA_KEY = "metadata"
"""Name of the array holding the metadata JSON; never one of EPISODE_KEYS."""


def save_demos(
    path: str | os.PathLike[str], episodes: EpisodeBatch, metadata: Mapping[str, Any] | None = None
) -> Path:
    """Write episodes (and metadata, a JSON-serialisable mapping) to an uncompressed .npz.

    The write is atomic: a temporary file beside ``path``, then os.replace, so a reader never sees half
    a file.
    """
    path = Path(path)
    episodes = validate_episode_batch(episodes, source=str(path))
    arrays = dict(zip(EPISODE_KEYS, episodes, strict=True))
    if metadata is not None:
        arrays[METADATA_KEY] = np.array([_metadata_json(metadata)])
    path.parent.mkdir(parents=True, exist_ok=True)
    temporary = path.with_name(path.name + ".tmp")
    with open(temporary, "wb") as handle:
        np.savez(handle, **arrays)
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


def read_demo_metadata(path: str | os.PathLike[str]) -> dict[str, Any]:
    """The metadata saved with a demonstration .npz; ``{}`` for a file written without any.

    Raises ValueError if the file is missing or unreadable, or its metadata is not one JSON object.
    """
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"demonstration file {path} does not exist")
    try:
        with np.load(path, allow_pickle=False) as archive:
            if METADATA_KEY not in archive.files:
                return {}
            stored = archive[METADATA_KEY]
    except (zipfile.BadZipFile, EOFError, OSError, ValueError) as error:
        raise ValueError(f"{path}: not a readable .npz (truncated or corrupt?): {error}") from error
    if stored.shape != (1,) or stored.dtype.kind != "U":
        raise ValueError(
            f"{path}: '{METADATA_KEY}' must be a 1-element string array holding JSON, "
            f"got dtype {stored.dtype} and shape {stored.shape}"
        )
    try:
        metadata = json.loads(str(stored[0]))
    except json.JSONDecodeError as error:
        raise ValueError(f"{path}: '{METADATA_KEY}' is not valid JSON: {error}") from error
    if not isinstance(metadata, dict):
        raise ValueError(f"{path}: '{METADATA_KEY}' must hold a JSON object, got {type(metadata).__name__}")
    return metadata


def _metadata_json(metadata: Mapping[str, Any]) -> str:
    try:
        return json.dumps(dict(metadata), sort_keys=True, allow_nan=False)
    except (TypeError, ValueError) as error:
        raise ValueError(
            f"metadata: must be JSON-serialisable (finite numbers, str keys): {error}"
        ) from error
