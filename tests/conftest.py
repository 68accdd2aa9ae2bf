"""Shared fixtures: small helpers to build registered environments."""

from __future__ import annotations

import os

import pytest

import dynacloth  # noqa: F401  (registers the environments)
from dynacloth.envs import TASKS


def pytest_configure(config) -> None:
    # pytest-xdist workers share the cores: one torch thread each, as for training runs side by side.
    if os.environ.get("PYTEST_XDIST_WORKER"):
        os.environ.setdefault("OMP_NUM_THREADS", "1")
        try:
            import torch
        except ImportError:
            return
        torch.set_num_threads(1)


@pytest.fixture(params=[task.env_id for task in TASKS])
def env_id(request) -> str:
    return request.param
