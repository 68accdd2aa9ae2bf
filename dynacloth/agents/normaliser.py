"""Running mean/std normaliser whose statistics live in buffers, so checkpoints carry them."""

from __future__ import annotations

import numpy as np
import torch
from torch import nn


class RunningNormaliser(nn.Module):
    """x -> clip((clip(x, ±clip_raw) - mean) / std, ±clip), std = sqrt(max(eps², E[x²] - E[x]²)).

    Sums are accumulated in float64 over every row ever seen; mean and std are refreshed after each
    update and only change through update(), never through the forward pass.
    """

    sum: torch.Tensor
    sumsq: torch.Tensor
    count: torch.Tensor
    mean: torch.Tensor
    std: torch.Tensor

    def __init__(self, size: int, eps: float, clip: float, clip_raw: float) -> None:
        super().__init__()
        self.eps = eps
        self.clip = clip
        self.clip_raw = clip_raw
        self.register_buffer("sum", torch.zeros(size, dtype=torch.float64))
        self.register_buffer("sumsq", torch.zeros(size, dtype=torch.float64))
        self.register_buffer("count", torch.zeros((), dtype=torch.float64))
        self.register_buffer("mean", torch.zeros(size))
        self.register_buffer("std", torch.ones(size))

    def update(self, values: np.ndarray) -> None:
        """Add rows of values (any leading shape, last axis = size) to the statistics."""
        rows = np.clip(np.asarray(values, dtype=np.float64), -self.clip_raw, self.clip_raw)
        rows = rows.reshape(-1, self.sum.shape[0])
        self.sum += torch.from_numpy(rows.sum(axis=0)).to(self.sum.device)
        self.sumsq += torch.from_numpy(np.square(rows).sum(axis=0)).to(self.sum.device)
        self.count += rows.shape[0]
        mean = self.sum / self.count
        variance = torch.clamp(self.sumsq / self.count - mean.square(), min=self.eps**2)
        self.mean.copy_(mean.to(self.mean.dtype))
        self.std.copy_(variance.sqrt().to(self.std.dtype))

    def forward(self, values: torch.Tensor) -> torch.Tensor:
        raw = torch.clamp(values, -self.clip_raw, self.clip_raw)
        return torch.clamp((raw - self.mean) / self.std, -self.clip, self.clip)
