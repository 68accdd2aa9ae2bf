"""PointReach: a tiny goal env for the agent's tests (a 2-D point moved by velocity actions to a goal).

It follows the contract the cloth envs follow: Dict observation of flat Boxes, Box actions in [-1, 1],
batched compute_reward, info["is_success"] every step, truncation at max_episode_steps and never a
termination, determinism under reset(seed=...).
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from dynacloth.agents.config import DDPGConfig
from dynacloth.replay.episode import EpisodeBatch, concatenate_episodes

ENV_ID = "dynacloth-test/PointReach-v0"
HORIZON = 20


class PointReachEnv(gym.Env):
    """Point and goal start uniformly in [-1, 1]²; each step moves the point by step_size * action;
    reward 0 within `threshold` of the goal, else -1."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(
        self, step_size: float = 0.2, threshold: float = 0.15, render_mode: str | None = None
    ) -> None:
        self.step_size = step_size
        self.threshold = threshold
        self.render_mode = render_mode
        box = gym.spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
        self.observation_space = gym.spaces.Dict(
            {"observation": box, "achieved_goal": box, "desired_goal": box}
        )
        self.action_space = gym.spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
        self._point = np.zeros(2, dtype=np.float32)
        self._goal = np.zeros(2, dtype=np.float32)

    def compute_reward(self, achieved_goal: np.ndarray, desired_goal: np.ndarray, info: Any) -> np.ndarray:
        distance = np.linalg.norm(np.asarray(achieved_goal) - np.asarray(desired_goal), axis=-1)
        return -(distance > self.threshold).astype(np.float32)

    def _obs(self) -> dict[str, np.ndarray]:
        return {
            "observation": self._point.copy(),
            "achieved_goal": self._point.copy(),
            "desired_goal": self._goal.copy(),
        }

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        self._point = self.np_random.uniform(-1.0, 1.0, size=2).astype(np.float32)
        self._goal = self.np_random.uniform(-1.0, 1.0, size=2).astype(np.float32)
        return self._obs(), {"is_success": self._success()}

    def step(self, action: np.ndarray):
        action = np.clip(np.asarray(action, dtype=np.float32), -1.0, 1.0)
        self._point = np.clip(self._point + self.step_size * action, -1.0, 1.0).astype(np.float32)
        obs = self._obs()
        info = {"is_success": self._success()}
        reward = float(self.compute_reward(obs["achieved_goal"], obs["desired_goal"], info))
        return obs, reward, False, False, info

    def _success(self) -> bool:
        return bool(np.linalg.norm(self._point - self._goal) <= self.threshold)

    def render(self) -> np.ndarray | None:
        if self.render_mode != "rgb_array":
            return None
        frame = np.full((64, 64, 3), 255, dtype=np.uint8)
        for position, colour in ((self._goal, (0, 160, 0)), (self._point, (200, 0, 0))):
            col, row = ((position + 1.0) / 2.0 * 63).astype(int)
            frame[max(row - 2, 0) : row + 3, max(col - 2, 0) : col + 3] = colour
        return frame


def register_toy_env() -> str:
    """Register PointReach once (idempotent); return its id."""
    if ENV_ID not in gym.registry:
        gym.register(id=ENV_ID, entry_point=PointReachEnv, max_episode_steps=HORIZON)
    return ENV_ID


def record_demos(n_episodes: int, seed: int, noise: float = 0.1) -> EpisodeBatch:
    """Episodes of a scripted reacher (full speed towards the goal, then hold) with Gaussian action noise."""
    from dynacloth.training.rollout import run_episodes

    env = gym.make(register_toy_env())
    rng = np.random.default_rng(seed)
    step_size = env.unwrapped.step_size  # type: ignore[attr-defined]

    def reach(obs: np.ndarray, goal: np.ndarray) -> np.ndarray:
        action = np.clip((goal - obs) / step_size, -1.0, 1.0)
        return np.clip(action + noise * rng.standard_normal(action.shape), -1.0, 1.0).astype(np.float32)

    seeds = [int(s) for s in rng.integers(0, 2**31, size=n_episodes)]
    batches = [run_episodes([env], reach, [s], HORIZON) for s in seeds]
    env.close()
    return concatenate_episodes(batches)


def tiny_config(**overrides: Any) -> DDPGConfig:
    """A DDPGConfig sized for PointReach: small networks and batches, short epochs (2 envs x 10 cycles).

    Serial collection and tests unless asked: a collector or tester process costs seconds to start,
    more than such a run."""
    values: dict[str, Any] = {
        "method": "ddpg-her",
        "hidden_layers": 2,
        "hidden_units": 64,
        "batch_size": 256,
        "demo_batch_size": 32,
        "buffer_size": 100_000,
        "n_epochs": 1,
        "n_cycles": 10,
        "n_batches": 20,
        "n_rollout_envs": 2,
        "n_test_rollouts": 10,
        "torch_threads": 1,
        "overlap_collection": False,
        "overlap_test": False,
    }
    values.update(overrides)
    return DDPGConfig(**values)
