"""ActionNoise: Gaussian noise on an env's velocity actions, drawn per episode from its reset seed.

It adds to every action what the scripted demonstrations add to theirs (``dynacloth.demos.recording``:
zero-mean Gaussian noise on the velocity components, the grip command left as it is, then a clip to the
action space), so a trained policy can be scored under the same disturbance as the demonstrators of
Table 1. The noise of an episode reset with ``seed=s`` comes from a generator seeded with (s,
NOISE_STREAM): it depends on that episode alone, not on how many envs play side by side or in which
order.
"""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np

NOISE_STREAM = 0x4E015E
"""Second word of the noise generator's seed, so its draws differ from the env's own."""


def check_noise_std(std: float, name: str = "action noise") -> float:
    """std as a float; a ValueError naming `name` unless it is a finite number >= 0."""
    if not (isinstance(std, int | float) and math.isfinite(std) and std >= 0.0):
        raise ValueError(f"{name}: must be a finite std >= 0, got {std!r}")
    return float(std)


class ActionNoise(gym.ActionWrapper):
    """Adds N(0, std²) to each velocity component of every action (every component but the grip,
    which the cloth envs put last when ``grip_action`` is set), then clips to the action space."""

    def __init__(self, env: gym.Env, std: float) -> None:
        super().__init__(env)
        if not isinstance(env.action_space, gym.spaces.Box):
            raise ValueError(f"ActionNoise needs a Box action space, got {env.action_space}")
        self.std = check_noise_std(std)
        size = int(np.prod(env.action_space.shape))
        grip = bool(getattr(env.unwrapped, "grip_action", False))
        self.noisy_dims = size - 1 if grip else size
        self._noise_rng = np.random.default_rng([0, NOISE_STREAM])

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        # Without a seed the episode continues the previous episode's noise stream.
        if seed is not None:
            self._noise_rng = np.random.default_rng([int(seed), NOISE_STREAM])
        return super().reset(seed=seed, options=options)

    def action(self, action: np.ndarray) -> np.ndarray:
        noisy = np.array(action, dtype=np.float64).reshape(-1)
        noisy[: self.noisy_dims] += self._noise_rng.normal(0.0, self.std, size=self.noisy_dims)
        space = self.action_space
        clipped = np.clip(noisy.reshape(space.shape), space.low, space.high)
        return clipped.astype(space.dtype)
