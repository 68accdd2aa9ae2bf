"""N cloth worlds stepped in one call, on threads: MuJoCo releases the GIL inside ``mj_step``.

``ClothVectorEnv`` is a Gymnasium ``VectorEnv`` (a ``SyncVectorEnv`` whose per-world work runs on a thread
pool): batched dict observations, the autoreset modes Gymnasium documents (next-step by default), and
``compute_reward`` on batches. Each world is an ordinary single environment, so world i of a vector env
reset with seed s + i gives exactly what ``gym.make`` reset with s + i gives.

A world that diverges is truncated with ``info["sim_unstable"]`` (as a single environment is) and is
reset alone by the autoreset; the other worlds go on untouched.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from copy import deepcopy
from functools import partial
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.envs.registration import load_env_creator
from gymnasium.vector import AutoresetMode, SyncVectorEnv
from gymnasium.vector.utils import concatenate, iterate
from gymnasium.wrappers import TimeLimit


class ClothVectorEnv(SyncVectorEnv):
    """``num_envs`` worlds of one registered dynacloth task, stepped side by side on ``num_threads``."""

    def __init__(
        self,
        env_id: str,
        num_envs: int,
        num_threads: int | None = None,
        max_episode_steps: int | None = None,
        autoreset_mode: str | AutoresetMode = AutoresetMode.NEXT_STEP,
        **env_kwargs: Any,
    ) -> None:
        if num_envs < 1:
            raise ValueError(f"num_envs: must be >= 1, got {num_envs}")
        threads = min(num_envs, os.cpu_count() or 1) if num_threads is None else num_threads
        if threads < 1:
            raise ValueError(f"num_threads: must be >= 1 or None, got {num_threads}")
        spec = gym.spec(env_id)
        if spec.entry_point is None:
            raise ValueError(f"{env_id} has no single-environment entry point to vectorise")
        creator = spec.entry_point if callable(spec.entry_point) else load_env_creator(spec.entry_point)
        kwargs = {**spec.kwargs, **env_kwargs}
        super().__init__(
            [partial(_make_world, creator, kwargs, max_episode_steps)] * num_envs,
            copy=True,
            autoreset_mode=autoreset_mode,
        )
        self.num_threads = threads
        # Invariant: world i is only ever touched by chunk i * threads // num_envs, so no two threads
        # step the same MjData, and results are gathered in world order.
        self._chunks = [list(chunk) for chunk in np.array_split(np.arange(num_envs), threads) if len(chunk)]
        self._pool = ThreadPoolExecutor(max_workers=threads) if threads > 1 else None

    # ------------------------------------------------------------------ stepping
    def step(self, actions: Any):
        actions = np.asarray(actions)
        expected = self.action_space.shape
        if actions.shape != expected:
            raise ValueError(f"actions: expected shape {expected} (num_envs, action), got {actions.shape}")
        per_world = list(iterate(self.action_space, actions))
        mode = self.autoreset_mode
        if mode == AutoresetMode.DISABLED and np.any(self._autoreset_envs):
            done = np.flatnonzero(self._autoreset_envs).tolist()
            raise RuntimeError(
                f"worlds {done} have finished their episodes: reset them (autoreset is disabled)"
            )
        results = self._map(lambda i: self._advance(i, per_world[i]))
        infos: dict[str, Any] = {}
        for i, (kind, result) in enumerate(results):
            if kind == "reset":  # the next-step autoreset of a world whose episode ended
                self._env_obs[i], env_info = result
                self._rewards[i], self._terminations[i], self._truncations[i] = 0.0, False, False
            else:
                (
                    self._env_obs[i],
                    self._rewards[i],
                    self._terminations[i],
                    self._truncations[i],
                    env_info,
                ) = result[0]
                if result[1] is not None:  # same-step autoreset: the episode's end, then the new start
                    infos = self._add_info(infos, {"final_obs": self._env_obs[i], "final_info": env_info}, i)
                    self._env_obs[i], env_info = result[1]
            infos = self._add_info(infos, env_info, i)
        self._observations = concatenate(self.single_observation_space, self._env_obs, self._observations)
        self._autoreset_envs = np.logical_or(self._terminations, self._truncations)
        return (
            deepcopy(self._observations),
            np.copy(self._rewards),
            np.copy(self._terminations),
            np.copy(self._truncations),
            infos,
        )

    def _advance(self, i: int, action: Any) -> tuple[str, Any]:
        env = self.envs[i]
        if self.autoreset_mode == AutoresetMode.NEXT_STEP and self._autoreset_envs[i]:
            return "reset", env.reset()
        result = env.step(action)
        restart = None
        if self.autoreset_mode == AutoresetMode.SAME_STEP and (result[2] or result[3]):
            restart = env.reset()
        return "step", (result, restart)

    def _map(self, work: Callable[[int], Any]) -> list[Any]:
        if self._pool is None:
            return [work(i) for i in range(self.num_envs)]
        chunks = self._pool.map(lambda chunk: [work(i) for i in chunk], self._chunks)
        return [result for chunk in chunks for result in chunk]

    # ------------------------------------------------------------------ goal-env API
    def compute_reward(self, achieved_goal: np.ndarray, desired_goal: np.ndarray, info: Any = None):
        """The task's sparse reward on goals of any leading batch shape (e.g. (num_envs, 3k))."""
        return self.envs[0].unwrapped.compute_reward(achieved_goal, desired_goal, info)

    def close_extras(self, **kwargs: Any) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True)
            self._pool = None
        super().close_extras(**kwargs)


def _make_world(
    creator: Callable[..., gym.Env], kwargs: dict[str, Any], max_episode_steps: int | None
) -> gym.Env:
    env = creator(**kwargs)
    horizon = getattr(env, "horizon", None)
    if max_episode_steps is not None and max_episode_steps != horizon:
        env = TimeLimit(env, max_episode_steps=max_episode_steps)
    return env


BACKENDS = ("cpu", "warp")
"""Simulation backends of the vector envs: MuJoCo on CPU threads, or MuJoCo Warp (GPU, or its CPU device)."""


def make_vector_env(env_id: str, num_envs: int, backend: str = "cpu", **kwargs: Any) -> gym.vector.VectorEnv:
    """``num_envs`` worlds of ``env_id`` on ``backend``: ClothVectorEnv ("cpu") or WarpClothVectorEnv
    ("warp", with ``device="cuda"`` or ``"cpu"``; needs the optional ``dynacloth[warp]`` extra)."""
    if backend == "cpu":
        return ClothVectorEnv(env_id, num_envs, **kwargs)
    if backend != "warp":
        raise ValueError(f"backend: must be one of {', '.join(BACKENDS)}, got {backend!r}")
    try:
        from dynacloth.envs.warp_vector import WarpClothVectorEnv
    except ImportError as error:
        raise ImportError(
            f"backend='warp' needs MuJoCo Warp and PyTorch ({error}); install them with "
            "pip install 'dynacloth[warp]'"
        ) from error
    return WarpClothVectorEnv(env_id, num_envs, **kwargs)


def _vector_env_of(env_id: str) -> Callable[..., gym.vector.VectorEnv]:
    def make(num_envs: int, backend: str = "cpu", **kwargs: Any) -> gym.vector.VectorEnv:
        return make_vector_env(env_id, num_envs, backend, **kwargs)

    make.__doc__ = f"``num_envs`` worlds of {env_id} on ``backend`` (see make_vector_env)."
    return make


diagonal_fold_v0_vector_env = _vector_env_of("dynacloth/DiagonalFold-v0")
sideways_fold_v0_vector_env = _vector_env_of("dynacloth/SidewaysFold-v0")
place_on_table_v0_vector_env = _vector_env_of("dynacloth/PlaceOnTable-v0")
diagonal_fold_v1_vector_env = _vector_env_of("dynacloth/DiagonalFold-v1")
sideways_fold_v1_vector_env = _vector_env_of("dynacloth/SidewaysFold-v1")
place_on_table_v1_vector_env = _vector_env_of("dynacloth/PlaceOnTable-v1")
diagonal_fold_v2_vector_env = _vector_env_of("dynacloth/DiagonalFold-v2")
sideways_fold_v2_vector_env = _vector_env_of("dynacloth/SidewaysFold-v2")


def vector_entry_point(env_id: str) -> str:
    """The ``module:function`` string registered as a task's vector entry point (a string, not a
    callable, so that the env spec stays serialisable, e.g. for Minari datasets)."""
    name, version = env_id.split("/")[-1].split("-")
    snake = "".join(f"_{c.lower()}" if c.isupper() else c for c in name).lstrip("_")
    return f"{__name__}:{snake}_{version}_vector_env"
