"""DDPG with universal actor/critic, target networks, running normalisers and an optional
behaviour-cloning term on demonstration rows (Nair et al. 2018; Jangir et al. 2020)."""

from __future__ import annotations

import copy
import math
from typing import Any, NamedTuple

import numpy as np
import torch

from dynacloth.agents import losses
from dynacloth.agents.config import DDPGConfig
from dynacloth.agents.networks import Actor, Critic
from dynacloth.agents.normaliser import RunningNormaliser
from dynacloth.agents.precision import network_autocast, resolve_precision
from dynacloth.replay.her import TransitionBatch


class EnvDims(NamedTuple):
    """Sizes of the flat observation, goal and action vectors."""

    obs: int
    goal: int
    action: int
    grip_dim: int | None = None
    """Index of the action's binary grip command (closed when > 0), if it has one."""


class UpdateStats(NamedTuple):
    """Diagnostics of one gradient step."""

    critic_loss: float
    actor_loss: float
    bc_loss: float
    """Q-filtered behaviour-cloning sum; NaN when the batch has no demo rows."""
    q_filter_pass_rate: float
    """Share of demo rows whose action the critic prefers to the policy's; NaN without demo rows."""
    mean_q: float
    """Mean Q(o, g, pi(o, g)) over the batch."""


def resolve_device(name: str) -> torch.device:
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    if name == "cuda" and not torch.cuda.is_available():
        raise ValueError("DDPGConfig.device is 'cuda' but torch sees no CUDA device")
    return torch.device(name)


class DDPGAgent:
    """Owns the networks, normalisers and optimisers; knows nothing of envs or replay storage."""

    def __init__(self, config: DDPGConfig, dims: EnvDims) -> None:
        self.config = config
        self.dims = dims
        self.device = resolve_device(config.device)
        self.precision = resolve_precision(config.precision, self.device)
        """The format the updates' matrix products ran in: ``bf16`` or ``fp32``."""
        sizes = (dims.obs, dims.goal, dims.action, config.hidden_layers, config.hidden_units, config.max_u)
        self.actor = Actor(*sizes).to(self.device)
        self.critic = Critic(*sizes, layer_norm=config.critic_layer_norm).to(self.device)
        self.actor_target = copy.deepcopy(self.actor)
        self.critic_target = copy.deepcopy(self.critic)
        for network in (self.actor_target, self.critic_target):
            network.requires_grad_(False)
        norm = (config.norm_eps, config.norm_clip, config.clip_obs)
        self.obs_norm = RunningNormaliser(dims.obs, *norm).to(self.device)
        self.goal_norm = RunningNormaliser(dims.goal, *norm).to(self.device)
        fused = {"fused": True} if config.fused_adam else {}
        self.actor_optimiser = torch.optim.Adam(self.actor.parameters(), lr=config.actor_lr, **fused)
        self.critic_optimiser = torch.optim.Adam(self.critic.parameters(), lr=config.critic_lr, **fused)
        self.clip_return = 1.0 / (1.0 - config.gamma) if config.clip_return else math.inf
        self._penalised_actions: torch.Tensor | None = None
        """None: the action penalty covers every action dimension; else a 0/1 weight per dimension."""
        if not config.penalise_grip and dims.grip_dim is not None:
            self._penalised_actions = torch.ones(dims.action, device=self.device)
            self._penalised_actions[dims.grip_dim] = 0.0

    def _tensor(self, array: np.ndarray) -> torch.Tensor:
        array = np.asarray(array, dtype=np.float32)
        if any(stride < 0 for stride in array.strides):  # torch takes no reversed views
            array = array.copy()
        return torch.as_tensor(array, device=self.device)

    def _inputs(self, obs: np.ndarray, goal: np.ndarray) -> tuple[torch.Tensor, torch.Tensor]:
        return self.obs_norm(self._tensor(obs)), self.goal_norm(self._tensor(goal))

    @torch.no_grad()
    def act(self, obs: np.ndarray, goal: np.ndarray) -> np.ndarray:
        """Deterministic policy actions (B, action_dim) for raw observations and goals."""
        return self.actor(*self._inputs(obs, goal)).cpu().numpy()

    def act_row_by_row(self, obs: np.ndarray, goal: np.ndarray) -> np.ndarray:
        """act() on each row alone: row i's action is the same whatever the other rows are, which a batched
        matrix product does not promise (the batch's width changes its float rounding)."""
        return np.concatenate([self.act(obs[i : i + 1], goal[i : i + 1]) for i in range(len(obs))])

    def explore(self, obs: np.ndarray, goal: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """Policy action + N(0, (noise_eps * max_u)²), clipped, replaced by a uniform one w.p. random_eps."""
        c = self.config
        action = self.act(obs, goal)
        action = action + c.noise_eps * c.max_u * rng.standard_normal(action.shape).astype(np.float32)
        action = np.clip(action, -c.max_u, c.max_u)
        random_action = rng.uniform(-c.max_u, c.max_u, size=action.shape).astype(np.float32)
        use_random = rng.random(action.shape[0]) < c.random_eps
        return np.where(use_random[:, None], random_action, action).astype(np.float32)

    @torch.no_grad()
    def q_value(self, obs: np.ndarray, goal: np.ndarray, action: np.ndarray) -> np.ndarray:
        """Q(o, g, a) for raw inputs, (B,)."""
        return self.critic(*self._inputs(obs, goal), self._tensor(action)).cpu().numpy()

    def update_normalisers(self, obs: np.ndarray, goal: np.ndarray) -> None:
        self.obs_norm.update(obs)
        self.goal_norm.update(goal)

    def train_step(self, batch: TransitionBatch, n_demo: int) -> UpdateStats:
        """One critic step then one actor step on batch, whose last n_demo rows are demonstrations.

        Network outputs are cast to float32 as they leave the autocast region, so the TD target, the
        losses and the Q-filter comparison are float32 whatever the precision."""
        c = self.config
        obs, goal = self._inputs(batch.obs, batch.goal)
        next_obs = self.obs_norm(self._tensor(batch.next_obs))
        action = self._tensor(batch.action)
        autocast = network_autocast(self.precision, self.device)

        with torch.no_grad(), autocast:
            next_action = self.actor_target(next_obs, goal)
            if c.target_policy_noise > 0.0:
                next_action = losses.smoothed_target_action(
                    next_action.float(), c.target_policy_noise, c.target_noise_clip, c.max_u
                )
            next_q = self.critic_target(next_obs, goal, next_action).float()
        discount: float | torch.Tensor = c.gamma
        if batch.steps is not None:
            discount = torch.pow(c.gamma, self._tensor(batch.steps))
        target = losses.td_target(self._tensor(batch.reward), next_q, discount, self.clip_return)
        with autocast:
            q = self.critic(obs, goal, action).float()
        critic_loss = losses.critic_loss(q, target)
        self.critic_optimiser.zero_grad()
        critic_loss.backward()
        self.critic_optimiser.step()

        # The critic is frozen while the actor's loss flows through it.
        self.critic.requires_grad_(False)
        with autocast:
            pi = self.actor(obs, goal).float()
            q_pi = self.critic(obs, goal, pi).float()
            if n_demo > 0:
                demo = slice(len(batch.reward) - n_demo, None)
                q_demo = self.critic(obs[demo], goal[demo], action[demo]).float()
        if n_demo > 0:
            passed = losses.q_filter_mask(q_demo, q_pi[demo])
            bc = losses.bc_loss(pi[demo], action[demo], passed if c.q_filter else torch.ones_like(passed))
        else:
            passed = bc = torch.zeros((), device=self.device)
        actor_loss = losses.actor_loss(
            q_pi, pi, bc, c.max_u, c.action_l2, c.q_weight, c.bc_weight, self._penalised_actions
        )
        self.actor_optimiser.zero_grad()
        actor_loss.backward()
        self.actor_optimiser.step()
        self.critic.requires_grad_(True)

        return UpdateStats(
            critic_loss=critic_loss.item(),
            actor_loss=actor_loss.item(),
            bc_loss=bc.item() if n_demo > 0 else math.nan,
            q_filter_pass_rate=passed.mean().item() if n_demo > 0 else math.nan,
            mean_q=q_pi.mean().item(),
        )

    @torch.no_grad()
    def update_targets(self) -> None:
        """target <- polyak * target + (1 - polyak) * online; polyak is the weight on the *target*."""
        for online, target in ((self.actor, self.actor_target), (self.critic, self.critic_target)):
            for p, p_target in zip(online.parameters(), target.parameters(), strict=True):
                p_target.mul_(self.config.polyak).add_(p, alpha=1.0 - self.config.polyak)

    def policy_state_dict(self) -> dict[str, Any]:
        """What acting needs: the actor and both normalisers."""
        return {
            "actor": self.actor.state_dict(),
            "obs_norm": self.obs_norm.state_dict(),
            "goal_norm": self.goal_norm.state_dict(),
        }

    def load_policy_state_dict(self, state: dict[str, Any]) -> None:
        self.actor.load_state_dict(state["actor"])
        self.obs_norm.load_state_dict(state["obs_norm"])
        self.goal_norm.load_state_dict(state["goal_norm"])

    def state_dict(self) -> dict[str, Any]:
        """Everything that training changes: networks, targets, normalisers and optimisers."""
        return {
            **self.policy_state_dict(),
            "critic": self.critic.state_dict(),
            "actor_target": self.actor_target.state_dict(),
            "critic_target": self.critic_target.state_dict(),
            "actor_optimiser": self.actor_optimiser.state_dict(),
            "critic_optimiser": self.critic_optimiser.state_dict(),
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.load_policy_state_dict(state)
        self.critic.load_state_dict(state["critic"])
        self.actor_target.load_state_dict(state["actor_target"])
        self.critic_target.load_state_dict(state["critic_target"])
        self.actor_optimiser.load_state_dict(state["actor_optimiser"])
        self.critic_optimiser.load_state_dict(state["critic_optimiser"])
