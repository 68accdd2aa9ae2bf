"""Sweep files on the toy PointReach env (no cloth is simulated): writing TOML and tiny [set] values."""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any

from dynacloth.agents.config import DDPGConfig
from tests.toy_goal_env import ENV_ID, tiny_config

REGISTER = "tests.toy_goal_env:register_toy_env"
AXIS_FIELDS = ("method", "seed", "n_epochs")
TINY_SET: dict[str, Any] = {
    name: value
    for name, value in tiny_config(n_rollout_envs=1, n_cycles=4, n_batches=10, n_test_rollouts=4)
    .to_dict()
    .items()
    if name not in AXIS_FIELDS and value != getattr(DDPGConfig, name)
}
"""tiny_config's non-default fields as a [set] table, shortened: one rollout env (one CPU), 4 cycles."""


def toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if value is None:
        return '"none"'
    if isinstance(value, list | tuple):
        return "[" + ", ".join(toml_value(item) for item in value) + "]"
    if isinstance(value, str | Path):
        return json.dumps(str(value))
    return repr(value)


def toml_key(key: str) -> str:
    return key if re.fullmatch(r"[A-Za-z0-9_-]+", key) else json.dumps(key)


def write_sweep(
    folder: Path,
    name: str = "toy",
    tables: dict[str, dict[str, Any]] | None = None,
    **keys: Any,
) -> Path:
    """folder/NAME.toml: a toy sweep (1 task, ddpg-her, seed 0, 2 epochs, TINY_SET) updated by keys and
    tables ({"set": {...}} replaces TINY_SET; fields swept in "grid.set" are left out of TINY_SET)."""
    top: dict[str, Any] = {
        "name": name,
        "tasks": [ENV_ID],
        "methods": ["ddpg-her"],
        "seeds": [0],
        "epochs": 2,
        "register": [REGISTER],
        **keys,
    }
    tables = dict(tables or {})
    swept = tables.get("grid.set", {})
    all_tables = {"set": {k: v for k, v in TINY_SET.items() if k not in swept}, **tables}
    lines = [f"{key} = {toml_value(value)}" for key, value in top.items() if value is not None]
    for table, values in all_tables.items():
        lines.append(f"\n[{table}]")
        lines += [f"{toml_key(key)} = {toml_value(value)}" for key, value in values.items()]
    path = folder / f"{name.replace('/', '_')}.toml"
    path.write_text("\n".join(lines) + "\n")
    return path
