"""Universal (goal-conditioned) actor and critic MLPs over normalised observations and goals."""

from __future__ import annotations

import torch
from torch import nn


def mlp(
    in_size: int, hidden_layers: int, hidden_units: int, out_size: int, layer_norm: bool = False
) -> nn.Sequential:
    """hidden_layers ReLU layers of hidden_units (with layer_norm, a LayerNorm before each ReLU), then a
    linear output layer."""
    layers: list[nn.Module] = []
    size = in_size
    for _ in range(hidden_layers):
        layers += [
            nn.Linear(size, hidden_units),
            *([nn.LayerNorm(hidden_units)] if layer_norm else []),
            nn.ReLU(),
        ]
        size = hidden_units
    layers.append(nn.Linear(size, out_size))
    return nn.Sequential(*layers)


class Actor(nn.Module):
    """pi(o, g) = max_u * tanh(MLP([o, g])), with o and g already normalised."""

    def __init__(
        self,
        obs_dim: int,
        goal_dim: int,
        action_dim: int,
        hidden_layers: int,
        hidden_units: int,
        max_u: float,
    ) -> None:
        super().__init__()
        self.max_u = max_u
        self.net = mlp(obs_dim + goal_dim, hidden_layers, hidden_units, action_dim)

    def forward(self, obs: torch.Tensor, goal: torch.Tensor) -> torch.Tensor:
        return self.max_u * torch.tanh(self.net(torch.cat([obs, goal], dim=-1)))


class Critic(nn.Module):
    """Q(o, g, a) = MLP([o, g, a / max_u]) -> (B,), with o and g already normalised (layer_norm: see
    DDPGConfig.critic_layer_norm)."""

    def __init__(
        self,
        obs_dim: int,
        goal_dim: int,
        action_dim: int,
        hidden_layers: int,
        hidden_units: int,
        max_u: float,
        layer_norm: bool = False,
    ) -> None:
        super().__init__()
        self.max_u = max_u
        self.net = mlp(obs_dim + goal_dim + action_dim, hidden_layers, hidden_units, 1, layer_norm)

    def forward(self, obs: torch.Tensor, goal: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        return self.net(torch.cat([obs, goal, action / self.max_u], dim=-1)).squeeze(-1)
