"""N worlds of one cloth task in one batched MuJoCo Warp call: the ``backend="warp"`` vector env.

``gym.make_vec("dynacloth/DiagonalFold-v1", num_envs=N, vectorization_mode="vector_entry_point",
backend="warp", device="cuda")``. Observations, rewards and flags are torch tensors on the device (views
of Warp's arrays where they can be; ``numpy=True`` gives NumPy arrays instead), float64 as the CPU
backend's spaces say.

What an episode does is the CPU backend's: a CPU copy of the task (the *template*) draws every reset,
goal and workspace with world i's own generator (world i reset with seed s + i starts exactly as
``gym.make`` reset with s + i), and its state is loaded into world i. Stepping is batched: grasps,
gripper motion, the divergence checks (a diverged world is truncated with ``info["sim_unstable"]`` and
repeats its last observation), the sparse reward and the next-step autoreset.
"""

from __future__ import annotations

import warnings
from typing import Any

import gymnasium as gym
import numpy as np
import torch
from gymnasium.envs.registration import load_env_creator
from gymnasium.vector import AutoresetMode
from gymnasium.vector.utils import batch_space

from dynacloth.envs.base import ClothGoalEnv
from dynacloth.sim.warp_world import WarpCapacity, WarpClothWorlds, WorldStart
from dynacloth.sim.world import NO_NODE

Batch = dict[str, torch.Tensor]


class WarpClothVectorEnv(gym.vector.VectorEnv):
    """``num_envs`` worlds of one registered dynacloth task on a MuJoCo Warp ``device``."""

    def __init__(
        self,
        env_id: str,
        num_envs: int,
        device: str = "cuda",
        numpy: bool = False,
        capacity: WarpCapacity | None = None,
        max_episode_steps: int | None = None,
        autoreset_mode: str | AutoresetMode = AutoresetMode.NEXT_STEP,
        **env_kwargs: Any,
    ) -> None:
        if num_envs < 1:
            raise ValueError(f"num_envs: must be >= 1, got {num_envs}")
        supported = (AutoresetMode.NEXT_STEP, AutoresetMode.DISABLED)
        if autoreset_mode not in supported + tuple(mode.value for mode in supported):
            raise ValueError(
                f"autoreset_mode: the warp backend supports {', '.join(m.value for m in supported)}, "
                f"got {autoreset_mode!r}"
            )
        mode = AutoresetMode(autoreset_mode)
        spec = gym.spec(env_id)
        creator = spec.entry_point if callable(spec.entry_point) else load_env_creator(spec.entry_point)
        template = creator(**{**spec.kwargs, **env_kwargs})
        if not isinstance(template, ClothGoalEnv):
            raise TypeError(f"{env_id} is not a dynacloth cloth task")
        self.template = template
        self.num_envs = num_envs
        self.horizon = max_episode_steps or template.horizon
        self.numpy = numpy
        self.metadata = {**template.metadata, "autoreset_mode": mode}
        self.render_mode = None
        self.single_observation_space = template.observation_space
        self.single_action_space = template.action_space
        self.observation_space = batch_space(template.observation_space, num_envs)
        self.action_space = batch_space(template.action_space, num_envs)
        world = template.world
        self.worlds = WarpClothWorlds(
            world.model,
            world.index,
            template.world_config,
            world.layout.n_grippers,
            num_envs,
            device,
            capacity,
        )
        dev = self.worlds.qpos.device
        self.device = dev
        self._rngs: list[np.random.Generator | None] = [None] * num_envs
        self._steps = torch.zeros(num_envs, dtype=torch.long, device=dev)
        self._autoreset = torch.zeros(num_envs, dtype=torch.bool, device=dev)
        self._observed = torch.as_tensor(template.observed_nodes, device=dev)
        self._goal_nodes = torch.as_tensor(template.goal_nodes, device=dev)
        self._obs: Batch = {
            key: torch.zeros((num_envs, *space.shape), dtype=torch.float64, device=dev)
            for key, space in template.observation_space.items()
        }

    # ------------------------------------------------------------------ gym API
    def reset(self, *, seed: int | list[int | None] | None = None, options: dict[str, Any] | None = None):
        """Reset every world (or those in ``options["reset_mask"]``); an int seed seeds world i with
        seed + i, a list gives each world its own."""
        if isinstance(seed, int | np.integer):
            seeds: list[int | None] = [int(seed) + i for i in range(self.num_envs)]
        elif seed is None:
            seeds = [None] * self.num_envs
        else:
            seeds = list(seed)
            if len(seeds) != self.num_envs:
                raise ValueError(f"seed: expected {self.num_envs} seeds, got {len(seeds)}")
        mask = np.ones(self.num_envs, dtype=bool)
        if options and "reset_mask" in options:
            mask = np.asarray(options["reset_mask"], dtype=bool)
            if mask.shape != (self.num_envs,):
                raise ValueError(
                    f"options['reset_mask']: expected shape ({self.num_envs},), got {mask.shape}"
                )
        worlds = np.flatnonzero(mask)
        self._reset_worlds(worlds, [seeds[i] for i in worlds])
        self._autoreset[torch.as_tensor(worlds, device=self.device)] = False
        success = self._success(self._obs)
        unstable = torch.zeros_like(success)
        return self._out(self._observations()), self._out(self._infos(success, unstable))

    def step(self, actions: Any):
        actions = self._validate(actions)
        if self.metadata["autoreset_mode"] == AutoresetMode.DISABLED and bool(self._autoreset.any()):
            done = torch.nonzero(self._autoreset).flatten().tolist()
            raise RuntimeError(
                f"worlds {done} have finished their episodes: reset them (autoreset is disabled)"
            )
        pending = self._autoreset.clone()
        template, worlds = self.template, self.worlds
        n_grippers = worlds.n_grippers
        velocity = actions[:, None, :3].expand(-1, n_grippers, -1) * template.world_config.gripper.max_speed
        velocity = torch.where(pending[:, None, None], 0.0, velocity)
        if template.grip_action:
            grip = (actions[:, 3:4] > 0.0).expand(-1, n_grippers)
        else:
            grip = torch.ones((self.num_envs, n_grippers), dtype=torch.bool, device=self.device)
        worlds.set_grip(grip, worlds=~pending)
        worlds.step(velocity)
        self._steps += 1
        unstable, reasons = worlds.unstable()
        unstable &= ~pending
        if bool(unstable.any()):
            bad = torch.nonzero(unstable).flatten().tolist()
            detail = "; ".join(f"world {i}: {reasons[i]}" for i in bad)
            warnings.warn(f"simulation diverged ({detail}); truncating those episodes", stacklevel=2)
        fresh = self._observe()
        keep = unstable[:, None]
        self._obs = {key: torch.where(keep, self._obs[key], value) for key, value in fresh.items()}
        success = self._success(self._obs)
        rewards = success.to(torch.float64) - 1.0
        truncations = (self._steps >= self.horizon) | unstable
        if bool(pending.any()):
            self._reset_worlds(torch.nonzero(pending).flatten().cpu().numpy(), None)
            success = torch.where(pending, self._success(self._obs), success)
            rewards = torch.where(pending, 0.0, rewards)
            truncations &= ~pending
        terminations = torch.zeros_like(truncations)
        self._autoreset = truncations.clone()
        infos = self._infos(success, unstable)
        return (
            self._out(self._observations()),
            self._out(rewards),
            self._out(terminations),
            self._out(truncations),
            self._out(infos),
        )

    def compute_reward(self, achieved_goal: Any, desired_goal: Any, info: Any = None) -> Any:
        """The task's sparse reward on goals of any leading batch shape: torch in, torch out."""
        if not isinstance(achieved_goal, torch.Tensor):
            return self.template.compute_reward(achieved_goal, desired_goal, info)
        diff = (achieved_goal - desired_goal).reshape(*achieved_goal.shape[:-1], -1, 3)
        reached = torch.all(
            torch.linalg.vector_norm(diff, dim=-1) <= self.template.distance_threshold, dim=-1
        )
        return reached.to(torch.float64) - 1.0

    def close_extras(self, **kwargs: Any) -> None:
        self.template.close()

    # ------------------------------------------------------------------ helpers
    def _validate(self, actions: Any) -> torch.Tensor:
        tensor = torch.as_tensor(actions, device=self.device).to(torch.float64)
        expected = self.action_space.shape
        if tuple(tensor.shape) != expected:
            raise ValueError(
                f"actions: expected shape {expected} (num_envs, action), got {tuple(tensor.shape)}"
            )
        finite = torch.isfinite(tensor).all(dim=1)
        if not bool(finite.all()):
            bad = torch.nonzero(~finite).flatten().tolist()
            raise ValueError(f"actions: must be finite; worlds {bad} are not")
        return tensor.clamp(-1.0, 1.0)

    def _reset_worlds(self, worlds: np.ndarray, seeds: list[int | None] | None) -> None:
        """Reset ``worlds`` on the CPU template, each with its own generator, and load them."""
        template, starts, observations = self.template, [], []
        for k, world in enumerate(worlds):
            seed = None if seeds is None else seeds[k]
            if seed is None:  # go on with the world's own generator, or give it a fresh one
                rng = self._rngs[world]
                template.np_random = rng if rng is not None else gym.utils.seeding.np_random(None)[0]
            obs, _ = template.reset(seed=seed)
            self._rngs[world] = template.np_random
            starts.append(WorldStart.of(template.world, template.workspace))
            observations.append(obs)
        self.worlds.load_states(worlds, starts)
        rows = torch.as_tensor(worlds, device=self.device)
        for key in self._obs:
            self._obs[key][rows] = torch.as_tensor(
                np.stack([o[key] for o in observations]), device=self.device
            )
        self._steps[rows] = 0

    def _observe(self) -> Batch:
        worlds = self.worlds
        held = (worlds.grasped != NO_NODE).to(torch.float64)
        observation = torch.cat(
            [
                worlds.node_positions(self._observed).flatten(1),
                worlds.node_velocities(self._observed).flatten(1),
                worlds.gripper_positions().flatten(1),
                worlds.gripper_velocities().flatten(1),
                held,
            ],
            dim=1,
        )
        achieved = worlds.node_positions(self._goal_nodes).flatten(1)
        return {
            "observation": observation,
            "achieved_goal": achieved,
            "desired_goal": self._obs["desired_goal"].clone(),
        }

    def _observations(self) -> Batch:
        """A copy of the current observations: later resets write into the env's own."""
        return {key: value.clone() for key, value in self._obs.items()}

    def _success(self, obs: Batch) -> torch.Tensor:
        return self.compute_reward(obs["achieved_goal"], obs["desired_goal"]) == 0.0

    def _infos(self, success: torch.Tensor, unstable: torch.Tensor) -> dict[str, torch.Tensor]:
        every = torch.ones_like(success)
        return {"is_success": success, "_is_success": every, "sim_unstable": unstable, "_sim_unstable": every}

    def _out(self, value: Any) -> Any:
        """Torch tensors as they are, or NumPy arrays if the env was made with ``numpy=True``."""
        if isinstance(value, dict):
            return {key: self._out(item) for key, item in value.items()}
        if self.numpy and isinstance(value, torch.Tensor):
            return value.detach().cpu().numpy()
        return value
