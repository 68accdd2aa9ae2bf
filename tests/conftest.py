"""Shared fixtures: small helpers to build registered environments."""

from __future__ import annotations

import pytest

import dynacloth  # noqa: F401  (registers the environments)
from dynacloth.envs import TASKS


@pytest.fixture(params=[task.env_id for task in TASKS])
def env_id(request) -> str:
    return request.param
