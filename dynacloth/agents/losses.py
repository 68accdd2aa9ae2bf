"""The DDPG(+demos) loss terms, one function each."""

from __future__ import annotations

import torch


def td_target(
    reward: torch.Tensor, next_q: torch.Tensor, discount: float | torch.Tensor, clip_return: float
) -> torch.Tensor:
    """r + discount * Q'(o', g, pi'(o', g)), clipped to [-clip_return, 0] and cut from the graph;
    discount is gamma, or per row gamma ** m for n-step rows (r then sums m discounted rewards).

    No done mask: episodes only end by the time limit, so o' is never terminal.
    """
    return torch.clamp(reward + discount * next_q, -clip_return, 0.0).detach()


def smoothed_target_action(
    action: torch.Tensor, noise_std: float, noise_clip: float, max_u: float
) -> torch.Tensor:
    """TD3's target-policy smoothing: action + clip(N(0, (noise_std max_u)²), +- noise_clip max_u),
    clipped to [-max_u, max_u]. The noise comes from torch's global generator, which checkpoints keep."""
    noise = torch.randn(action.shape, device=action.device, dtype=action.dtype)
    noise = torch.clamp(noise * noise_std * max_u, -noise_clip * max_u, noise_clip * max_u)
    return torch.clamp(action + noise, -max_u, max_u)


def critic_loss(q: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    """Mean squared TD error over the whole batch, demonstration rows included."""
    return torch.mean(torch.square(target - q))


def q_objective(q_pi: torch.Tensor) -> torch.Tensor:
    """-mean Q(o, g, pi(o, g)): minimising it ascends the critic."""
    return -torch.mean(q_pi)


def action_penalty(pi: torch.Tensor, max_u: float, penalised: torch.Tensor | None = None) -> torch.Tensor:
    """mean((pi / max_u)²) over rows and action dimensions; with ``penalised`` (one 0/1 weight per action
    dimension), a dimension weighted 0 counts as 0 in that mean, so the others keep their weight."""
    square = torch.square(pi / max_u)
    return torch.mean(square if penalised is None else square * penalised)


def q_filter_mask(q_demo_action: torch.Tensor, q_policy_action: torch.Tensor) -> torch.Tensor:
    """1[Q(o, a_demo) > Q(o, pi(o))] per demo row, as a float tensor without gradient."""
    return (q_demo_action > q_policy_action).detach().to(q_demo_action.dtype)


def bc_loss(pi_demo: torch.Tensor, demo_action: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
    """SUM over demo rows (and action dimensions) of mask * (pi(o) - a_demo)²; a sum, not a mean."""
    return torch.sum(mask.unsqueeze(-1) * torch.square(pi_demo - demo_action))


def actor_loss(
    q_pi: torch.Tensor,
    pi: torch.Tensor,
    bc: torch.Tensor,
    max_u: float,
    action_l2: float,
    q_weight: float,
    bc_weight: float,
    penalised: torch.Tensor | None = None,
) -> torch.Tensor:
    """lambda1 * (-mean Q + action_l2 * mean((pi / max_u)²)) + lambda2 * L_BC."""
    penalty = action_penalty(pi, max_u, penalised)
    return q_weight * (q_objective(q_pi) + action_l2 * penalty) + bc_weight * bc
