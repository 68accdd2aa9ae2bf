"""params.json: what a run was asked to do and with which software."""

from __future__ import annotations

import importlib.metadata
import json
import platform
from pathlib import Path
from typing import Any

from dynacloth.agents.config import DDPGConfig

PARAMS_FILE = "params.json"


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


def write_params(
    run_dir: Path, config: DDPGConfig, env_id: str, env_kwargs: dict[str, Any], demos: str | None
) -> None:
    params = {
        "config": config.to_dict(),
        "env_id": env_id,
        "env_kwargs": env_kwargs,
        "demos": demos,
        "versions": software_versions(),
    }
    (run_dir / PARAMS_FILE).write_text(json.dumps(params, indent=2, sort_keys=True) + "\n")


def read_params(run_dir: Path) -> dict[str, Any]:
    path = run_dir / PARAMS_FILE
    if not path.is_file():
        raise FileNotFoundError(f"{path} not found: is {run_dir} a training run directory?")
    return json.loads(path.read_text())
