"""The goal-conditioned cloth environment base: a template ``step()`` that every task fills in.

``step`` = validate action -> task maps it to gripper commands -> grasp -> simulate the control step ->
observe -> success and reward. Tasks only describe their start state, goal, workspace and action mapping.
"""

from __future__ import annotations

import warnings
from abc import abstractmethod
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np

from dynacloth.envs.observation import ObservationLayout, observed_nodes
from dynacloth.sim.config import WorldConfig
from dynacloth.sim.render import CameraView, WorldRenderer
from dynacloth.sim.scene import SceneLayout
from dynacloth.sim.versions import LATEST_VERSION, goal_includes_anchors, physics_preset
from dynacloth.sim.world import NO_NODE, ClothWorld, Workspace

Observation = dict[str, np.ndarray]


@dataclass(frozen=True)
class EpisodeStart:
    """Where an episode begins."""

    cloth_offset: np.ndarray
    """Translation of the undeformed cloth from its reference pose (m)."""
    gripper_positions: np.ndarray
    """Initial gripper centres, shape (n_grippers, 3)."""
    grip: np.ndarray
    """Whether each gripper holds the node under it from the first step."""
    workspace: Workspace
    """Box the grippers are confined to for the episode."""
    workspace_marker: np.ndarray | None = None
    """Where to draw the workspace limit plane, if the task draws one."""


def _vector_space(size: int) -> gym.spaces.Box:
    return gym.spaces.Box(-np.inf, np.inf, shape=(size,), dtype=np.float64)


def goal_distance(achieved_goal: np.ndarray, desired_goal: np.ndarray) -> np.ndarray:
    """Distance of each goal point, shape (..., n_points), from goals flattened as (..., 3 * n_points)."""
    achieved = np.asarray(achieved_goal, dtype=float)
    desired = np.asarray(desired_goal, dtype=float)
    if achieved.shape != desired.shape or achieved.shape[-1] % 3:
        raise ValueError(
            f"achieved_goal {achieved.shape} and desired_goal {desired.shape} must have one shape (..., 3k)"
        )
    diff = (achieved - desired).reshape(*achieved.shape[:-1], -1, 3)
    return np.linalg.norm(diff, axis=-1)


class ClothGoalEnv(gym.Env[Observation, np.ndarray]):
    """A cloth task with a fixed horizon and a sparse reward: 0 when every goal point is reached, else -1.

    Episodes are never terminated; they are truncated at ``horizon`` steps (as in the paper, which always
    runs the full horizon), or earlier if the simulation diverges (``info["sim_unstable"]``).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 25}

    horizon: int
    """Episode length in control steps."""
    distance_threshold: float
    """A goal point is reached when within this distance (m)."""
    goal_points_uv: tuple[tuple[float, float], ...]
    """Grid coordinates (u, v) of the cloth points that must reach the goals, in goal order."""
    anchor_points_uv: tuple[tuple[float, float], ...] = ()
    """Grid coordinates of the cloth points the task's intended motion leaves where they started (a fold's
    bottom layer). From v2 their start positions follow the task's goal points in the desired goal, so
    success needs them within ``distance_threshold`` of where they started; before v2 success ignores
    them. ``anchor_drift()`` measures how far they moved in any version."""
    latest_version: str = LATEST_VERSION
    """The newest environment version that changed this task: what an env built without ``version`` is."""
    camera: CameraView = CameraView()
    """Camera used by ``render``."""
    grip_action: bool = True
    """Whether the action ends with a grip component (> 0 closes every gripper, <= 0 opens them); without
    one the grippers hold what they hold from the start. The first three components are always the
    velocity that every gripper moves at, in units of ``gripper.max_speed``."""

    def __init__(
        self,
        observed_points: int = 8,
        world_config: WorldConfig | None = None,
        render_mode: str | None = None,
        render_width: int = 640,
        render_height: int = 480,
        version: str | None = None,
    ) -> None:
        if render_mode not in (None, *self.metadata["render_modes"]):
            raise ValueError(f"render_mode: must be None or 'rgb_array', got {render_mode!r}")
        if world_config is not None and not isinstance(world_config, WorldConfig):
            raise TypeError(f"world_config: expected a WorldConfig, got {type(world_config).__name__}")
        version = version or self.latest_version
        self.version = version
        self.world_config = world_config or physics_preset(version)
        self.render_mode = render_mode
        self._render_size = (render_height, render_width)
        self.world = ClothWorld(self.world_config, self._scene_layout())
        self.observed_points = observed_points
        self.observed_nodes = observed_nodes(self.world.index, observed_points)
        self.anchor_nodes = np.array(
            [self.world.index.node_at(u, v) for u, v in self.anchor_points_uv], dtype=np.int64
        )
        self.goal_includes_anchors = goal_includes_anchors(version) and len(self.anchor_nodes) > 0
        """Whether the desired goal ends with the anchor points' start positions (v2 on, folding tasks)."""
        self.goal_nodes = self._goal_nodes()
        if self.goal_includes_anchors:
            self.goal_nodes = np.concatenate([self.goal_nodes, self.anchor_nodes])
        self.observation_layout = ObservationLayout(len(self.observed_nodes), self.world.layout.n_grippers)
        goal_dim = 3 * len(self.goal_nodes)
        self.observation_space = gym.spaces.Dict(
            {
                "observation": _vector_space(self.observation_layout.size),
                "achieved_goal": _vector_space(goal_dim),
                "desired_goal": _vector_space(goal_dim),
            }
        )
        self.action_space = gym.spaces.Box(-1.0, 1.0, shape=(self._action_dim(),), dtype=np.float32)
        self._goal = np.zeros(goal_dim)
        self._workspace: Workspace | None = None
        self._steps = 0
        self._start_node_positions = np.zeros((self.world_config.cloth.node_count, 3))
        self._last_obs: Observation | None = None
        self._renderer: WorldRenderer | None = None

    # ------------------------------------------------------------------ task hooks
    @abstractmethod
    def _scene_layout(self) -> SceneLayout: ...

    def _goal_nodes(self) -> np.ndarray:
        """Nodes of the task's goal points, in goal order (``achieved_goal`` adds the anchors from v2)."""
        return np.array([self.world.index.node_at(u, v) for u, v in self.goal_points_uv])

    @abstractmethod
    def _episode_start(self, rng: np.random.Generator) -> EpisodeStart: ...

    @abstractmethod
    def _sample_goal(self, rng: np.random.Generator) -> np.ndarray:
        """Goal points, shape (n_goal_points, 3), given the world just reset."""

    def _action_dim(self) -> int:
        return 3 + int(self.grip_action)

    def _gripper_commands(self, action: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Map a clipped action to (velocity (n_grippers, 3) in m/s, grip (n_grippers,) bool)."""
        n_grippers = self.world.layout.n_grippers
        velocity = np.repeat(action[None, :3] * self.world_config.gripper.max_speed, n_grippers, axis=0)
        if self.grip_action:
            return velocity, np.full(n_grippers, action[3] > 0.0)
        return velocity, np.ones(n_grippers, dtype=bool)

    # ------------------------------------------------------------------ gym API
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        start = self._episode_start(self.np_random)
        self.world.reset(start.cloth_offset, start.gripper_positions, self.np_random)
        self.world.set_grip(start.grip)
        self._workspace = start.workspace
        if start.workspace_marker is not None:
            self.world.set_workspace_marker(start.workspace_marker)
        goal = self._sample_goal(self.np_random)
        self.world.set_goal_markers(goal)
        self.world.forward()
        self._steps = 0
        self._start_node_positions = self.world.node_positions()
        if self.goal_includes_anchors:
            goal = np.concatenate([goal, self._start_node_positions[self.anchor_nodes]])
        self._goal = goal.ravel().astype(np.float64)
        obs = self._get_obs()
        self._last_obs = obs
        return obs, self._info(obs, unstable=False)

    def step(self, action: np.ndarray):
        if self._workspace is None:
            raise RuntimeError("call reset() before step()")
        action = self._validate_action(action)
        velocity, grip = self._gripper_commands(action)
        self.world.set_grip(grip)
        self.world.step(velocity, self._workspace)
        self._steps += 1
        reason = self.world.unstable_reason
        if reason is None:
            obs = self._get_obs()
            self._last_obs = obs
        else:
            # Invariant: no non-finite value ever reaches an observation; the last good one is repeated.
            warnings.warn(
                f"{type(self).__name__}: simulation diverged ({reason}); truncating the episode", stacklevel=2
            )
            obs = self._last_obs
        info = self._info(obs, unstable=reason is not None)
        reward = float(self.compute_reward(obs["achieved_goal"], obs["desired_goal"], info))
        truncated = self._steps >= self.horizon or reason is not None
        return obs, reward, False, truncated, info

    def compute_reward(self, achieved_goal, desired_goal, info=None) -> np.ndarray:
        """Sparse reward for goals of any leading batch shape: 0.0 if every point is within the threshold."""
        reached = np.all(goal_distance(achieved_goal, desired_goal) <= self.distance_threshold, axis=-1)
        return reached.astype(np.float64) - 1.0

    def render(self) -> np.ndarray | None:
        if self.render_mode != "rgb_array":
            return None
        if self._renderer is None:
            height, width = self._render_size
            self._renderer = WorldRenderer(self.world.model, self.camera, height=height, width=width)
        return self._renderer.render(self.world.data)

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    @property
    def start_node_positions(self) -> np.ndarray:
        """Positions of every cloth node at the start of the episode, shape (N, 3): the cloth frame."""
        return self._start_node_positions.copy()

    def anchor_drift(self) -> float | None:
        """The largest distance (m) in the table plane any anchor point has moved since reset; None for a
        task without anchor points. A success with a drift above ``distance_threshold`` reached the goals
        by moving the whole cloth, not by the task's fold."""
        if not len(self.anchor_nodes):
            return None
        nodes = self.anchor_nodes
        moved = self.world.node_positions(nodes) - self._start_node_positions[nodes]
        return float(np.linalg.norm(moved[:, :2], axis=1).max())

    @property
    def goal(self) -> np.ndarray:
        """The current episode's desired goal as points, shape (n_points, 3): the task's goal points in
        ``goal_points_uv`` order, then (from v2) the anchor points' start positions."""
        return self._goal.reshape(-1, 3).copy()

    @property
    def workspace(self) -> Workspace:
        """The box the grippers are confined to in the current episode."""
        if self._workspace is None:
            raise RuntimeError("the workspace is drawn at reset(); call reset() first")
        return self._workspace

    # ------------------------------------------------------------------ helpers
    def _validate_action(self, action: np.ndarray) -> np.ndarray:
        array = np.asarray(action, dtype=np.float64)
        if array.shape != self.action_space.shape:
            raise ValueError(f"action: expected shape {self.action_space.shape}, got {array.shape}")
        if not np.all(np.isfinite(array)):
            raise ValueError(f"action: must be finite, got {array}")
        return np.clip(array, -1.0, 1.0)

    def _get_obs(self) -> Observation:
        world = self.world
        observation = np.concatenate(
            [
                world.node_positions(self.observed_nodes).ravel(),
                world.node_velocities(self.observed_nodes).ravel(),
                world.gripper_positions().ravel(),
                world.gripper_velocities().ravel(),
                (world.grasped_nodes != NO_NODE).astype(np.float64),
            ]
        )
        return {
            "observation": observation,
            "achieved_goal": world.node_positions(self.goal_nodes).ravel(),
            "desired_goal": self._goal.copy(),
        }

    def _info(self, obs: Observation, unstable: bool) -> dict[str, Any]:
        success = self.compute_reward(obs["achieved_goal"], obs["desired_goal"]) == 0.0
        return {"is_success": bool(success), "sim_unstable": unstable}

    # ------------------------------------------------------------------ pickling
    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        state["_renderer"] = None  # GL contexts cannot be pickled; a copy renders with its own.
        return state
