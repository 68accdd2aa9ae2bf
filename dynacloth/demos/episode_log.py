"""Wrappers that watch a recording from outside: which episodes were played, how they ended, how they looked.

``record_episodes`` only sees a Gymnasium env, so these wrappers add progress bars, per-episode seeds and
video frames without it knowing. Both pass every call through unchanged.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np


@dataclass(frozen=True)
class PlayedEpisode:
    """One episode played through an ``EpisodeLog``."""

    seed: int | None
    """The seed its reset was given (None if it was reset without one)."""
    success: bool
    """``info["is_success"]`` of its last step."""
    steps: int
    """How many steps it ran before it was truncated or terminated."""


class EpisodeLog(gym.Wrapper):
    """Records every finished episode as a ``PlayedEpisode``; calls ``on_episode_end`` with each one.

    An episode counts as finished when a step returns ``terminated`` or ``truncated``; an episode
    abandoned by a new reset before that is not recorded.
    """

    def __init__(self, env: gym.Env, on_episode_end: Callable[[PlayedEpisode], None] | None = None) -> None:
        super().__init__(env)
        self.episodes: list[PlayedEpisode] = []
        self._on_episode_end = on_episode_end
        self._seed: int | None = None
        self._steps = 0

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        self._seed, self._steps = seed, 0
        return self.env.reset(seed=seed, options=options)

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        self._steps += 1
        if terminated or truncated:
            episode = PlayedEpisode(self._seed, bool(info.get("is_success", False)), self._steps)
            self.episodes.append(episode)
            if self._on_episode_end is not None:
                self._on_episode_end(episode)
        return obs, reward, terminated, truncated, info


class FrameSink(gym.Wrapper):
    """Renders after every reset and after every ``every``-th step of an episode; hands frames to ``sink``.

    The frame after the episode's last step is always rendered, so each episode contributes its start,
    every ``every``-th state and its end: ``1 + ceil(T / every)`` frames for an episode of T steps.
    The wrapped env must have ``render_mode="rgb_array"``.
    """

    def __init__(self, env: gym.Env, sink: Callable[[np.ndarray], None], every: int = 2) -> None:
        if every < 1:
            raise ValueError(f"every: must be >= 1 step, got {every}")
        if env.render_mode != "rgb_array":
            raise ValueError(f"FrameSink needs render_mode='rgb_array', got {env.render_mode!r}")
        super().__init__(env)
        self._sink = sink
        self._every = every
        self._steps = 0

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        result = self.env.reset(seed=seed, options=options)
        self._steps = 0
        self._sink(self.env.render())
        return result

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        self._steps += 1
        if self._steps % self._every == 0 or terminated or truncated:
            self._sink(self.env.render())
        return obs, reward, terminated, truncated, info
