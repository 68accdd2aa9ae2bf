"""params.json: what a run was asked to do and with which software, and every resume of it since.

The file is written once, when a run starts; a resume only appends an entry to its ``resumes`` list, so
``config`` always holds the configuration the run started with. A resume may change only the fields in
RESUME_MAY_CHANGE; each entry records their values for the epochs from ``from_epoch`` on.
"""

from __future__ import annotations

import importlib.metadata
import json
import os
import platform
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

from dynacloth.agents.config import DDPGConfig

PARAMS_FILE = "params.json"
RESUME_MAY_CHANGE = ("n_epochs", "device", "torch_threads", "n_test_envs", "overlap_test")
"""Config fields a resumed run may set differently from the run it continues."""

FIELDS_ADDED_LATER = {
    "precision": "fp32",
    "overlap_collection": False,
    "n_test_envs": 1,
    "fused_adam": False,
    "backend": "cpu",
    "overlap_test": False,
    "n_collectors": 1,
    "critic_layer_norm": False,
    "target_policy_noise": 0.0,
    "target_noise_clip": 0.5,
    "n_step": 1,
}
"""Config fields that params.json files written before them lack, with the value such a run ran with."""


@dataclass(frozen=True)
class DemosInfo:
    """The demonstrations a run trains with, as params.json records them."""

    file: str
    """The run folder's copy, relative to the run folder (what a resume loads)."""
    episodes: int
    source: str | None
    """The resolved path of the .npz the run was given; None for a batch given in memory (e.g. recorded
    by the scripted demonstrator), whose only copy is ``file``."""


def package_version(name: str) -> str | None:
    """Installed distribution version, read from metadata (nothing is imported)."""
    try:
        return importlib.metadata.version(name)
    except importlib.metadata.PackageNotFoundError:
        return None


def software_versions() -> dict[str, str | None]:
    versions: dict[str, str | None] = {"python": platform.python_version()}
    for name in ("torch", "numpy", "mujoco", "gymnasium", "dynacloth"):
        versions[name] = package_version(name)
    return versions


def _now() -> str:
    return datetime.now(timezone.utc).isoformat(timespec="seconds")


def write_params(
    run_dir: Path,
    config: DDPGConfig,
    env_id: str,
    env_kwargs: dict[str, Any],
    demos: DemosInfo | None,
    torch_num_threads: int,
    precision: str,
) -> None:
    """A fresh run's params.json. ``demos`` keeps the source path it always held (None without a file);
    ``demos_file`` and ``demo_episodes`` say what the run folder holds (None without demonstrations);
    ``precision`` is the one the updates ran in (config.precision resolved on this machine)."""
    params = {
        "config": config.to_dict(),
        "env_id": env_id,
        "env_kwargs": env_kwargs,
        "demos": None if demos is None else demos.source,
        "demos_file": None if demos is None else demos.file,
        "demo_episodes": None if demos is None else demos.episodes,
        "started": _now(),
        "torch_num_threads": torch_num_threads,
        "precision": precision,
        "versions": software_versions(),
        "resumes": [],
    }
    _write_json(run_dir / PARAMS_FILE, params)


def record_resume(
    run_dir: Path, config: DDPGConfig, from_epoch: int, torch_num_threads: int, precision: str
) -> None:
    """Append to params.json's ``resumes``: when, from which epoch, and the settings that may differ
    from the run's start (RESUME_MAY_CHANGE, the torch threads and precision in use, the software
    versions)."""
    params = read_params(run_dir)
    settings = config.to_dict()
    entry = {
        "time": _now(),
        "from_epoch": from_epoch,
        **{name: settings[name] for name in RESUME_MAY_CHANGE},
        "torch_num_threads": torch_num_threads,
        "precision": precision,
        "versions": software_versions(),
    }
    params["resumes"] = [*params.get("resumes", []), entry]
    _write_json(run_dir / PARAMS_FILE, params)


def current_config(params: dict[str, Any]) -> dict[str, Any]:
    """params["config"] with the RESUME_MAY_CHANGE fields of the latest resume, if any (so n_epochs is
    the number of epochs the run is now meant to reach)."""
    config = dict(params.get("config", {}))
    resumes = params.get("resumes") or []
    if resumes:
        config.update({name: resumes[-1][name] for name in RESUME_MAY_CHANGE if name in resumes[-1]})
    return config


def read_params(run_dir: Path) -> dict[str, Any]:
    path = run_dir / PARAMS_FILE
    if not path.is_file():
        raise FileNotFoundError(f"{path} not found: is {run_dir} a training run directory?")
    return json.loads(path.read_text())


def check_recorded_demos(run_dir: Path, n_episodes: int) -> None:
    """ValueError if run_dir holds a run that recorded its own demonstrations (no file named) and did not
    record n_episodes of them: a resume trains on the run's own demonstrations, never on a new count."""
    path = run_dir / PARAMS_FILE
    if not path.is_file():
        return
    params = json.loads(path.read_text())
    recorded = params.get("demo_episodes")
    if params.get("demos") is None and recorded is not None and recorded != n_episodes:
        raise ValueError(
            f"cannot resume {run_dir}: it recorded {recorded} demonstrations, not {n_episodes}; "
            "a new number of demonstrations needs a new run folder"
        )


def _write_json(path: Path, data: dict[str, Any]) -> None:
    """Write through a temporary file and rename it, so a kill never leaves a half-written file."""
    temporary = path.with_name(path.name + ".tmp")
    temporary.write_text(json.dumps(data, indent=2, sort_keys=True) + "\n")
    os.replace(temporary, path)
