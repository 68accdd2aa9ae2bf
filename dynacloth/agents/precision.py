"""Which floating-point format the networks' forward and backward passes run in.

Only the matrix products of the actor and critic ever run in bfloat16 (under ``torch.autocast``); weights,
optimiser state, normalisers, TD targets, losses and the Q-filter's comparison stay in float32.
"""

from __future__ import annotations

import contextlib

import torch

PRECISIONS: tuple[str, ...] = ("auto", "bf16", "fp32")


def bf16_is_fast(device: torch.device) -> bool:
    """True where bfloat16 matrix products run in hardware: a CUDA device that supports them, or a CPU
    with AVX-512 BF16 or AMX and a oneDNN build of torch. Elsewhere torch emulates bfloat16, slower
    than float32."""
    if device.type == "cuda":
        return torch.cuda.is_available() and torch.cuda.is_bf16_supported()
    if device.type != "cpu" or not torch.backends.mkldnn.is_available():
        return False
    # torch.cpu's feature probes are private; a torch without them is treated as lacking the feature.
    probes = ("_is_avx512_bf16_supported", "_is_amx_tile_supported")
    return any(bool(getattr(torch.cpu, probe, lambda: False)()) for probe in probes)


def resolve_precision(name: str, device: torch.device) -> str:
    """``bf16`` or ``fp32`` for DDPGConfig.precision on device: ``auto`` is bf16 where it is fast.

    Raises ValueError for ``bf16`` on a device where it would only be emulated."""
    if name not in PRECISIONS:
        raise ValueError(f"precision must be one of {list(PRECISIONS)}, got {name!r}")
    fast = bf16_is_fast(device)
    if name == "bf16" and not fast:
        raise ValueError(
            f"precision 'bf16' was asked for, but this {device.type} has no native bfloat16 "
            "(AVX-512 BF16 / AMX on CPU); use 'auto' or 'fp32'"
        )
    if name == "auto":
        return "bf16" if fast else "fp32"
    return name


def network_autocast(precision: str, device: torch.device) -> contextlib.AbstractContextManager[None]:
    """The context the networks' forward passes run in: bf16 autocast, or nothing for fp32."""
    if precision == "bf16":
        return torch.autocast(device_type=device.type, dtype=torch.bfloat16)
    return contextlib.nullcontext()
