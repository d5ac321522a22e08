"""specc's weight as a PyTorch loss: ``specc.torch.weight(spec, states)`` is a
``torch.autograd.Function`` whose backward pass is specc's exact gradient.

States of shape ``(T, n)`` give a scalar; any leading batch dimensions ``(..., T, n)``
give one weight each, computed on all cores. Tensors on another device than the CPU
are copied to it and the results copied back, with a warning (specc runs on the CPU).

>>> import torch, specc, specc.torch
>>> [spec] = specc.compile("state x\\nspec s = F (x > 1)")
>>> x = torch.zeros(5, 1, dtype=torch.float64, requires_grad=True)
>>> w = specc.torch.weight(spec, x)
>>> w.backward()
>>> x.grad.shape
torch.Size([5, 1])
"""

from __future__ import annotations

import warnings
from typing import Optional

import numpy as np
import torch

from specc._specc import Spec

__all__ = ["weight"]


def _as_numpy(states: torch.Tensor) -> np.ndarray:
    if states.device.type != "cpu":
        warnings.warn(
            f"specc computes on the CPU: states on {states.device} are copied there and back",
            RuntimeWarning,
            stacklevel=4,
        )
    return np.ascontiguousarray(states.detach().to("cpu", torch.float64).numpy())


class _Weight(torch.autograd.Function):
    @staticmethod
    def forward(ctx, states, spec, semiring, tau, margin, threads):  # type: ignore[override]
        x = _as_numpy(states)
        lead, tail = x.shape[:-2], x.shape[-2:]
        # One trajectory stays 2-D: specc then runs it on this thread, without a pool.
        batch = x if not lead else x.reshape((-1,) + tail)
        w, grad = spec.weight_and_grad(batch, semiring=semiring, tau=tau, margin=margin, threads=threads)
        ctx.save_for_backward(torch.from_numpy(grad.reshape(x.shape)).to(states.device, states.dtype))
        return torch.as_tensor(np.asarray(w).reshape(lead), dtype=states.dtype, device=states.device)

    @staticmethod
    def backward(ctx, upstream):  # type: ignore[override]
        (grad,) = ctx.saved_tensors
        # Non-finite weights (no accepting run) have zero gradients; keep them zero.
        seed = torch.nan_to_num(upstream, nan=0.0, posinf=0.0, neginf=0.0)
        return seed[..., None, None] * grad, None, None, None, None, None


def weight(
    spec: Spec,
    states: torch.Tensor,
    semiring: str = "max-plus",
    tau: float = 0.05,
    margin: float = 0.0,
    threads: Optional[int] = None,
) -> torch.Tensor:
    """The automaton weight of ``states`` ``(..., T, n)``, differentiable in ``states``.

    Same arguments as ``Spec.weight``; the result has the leading shape ``...`` (a
    0-dimensional tensor for one trajectory) and the dtype of ``states`` when it is a
    floating type; integer or boolean states give torch's default float dtype (a
    weight of -0.5 never reads 0).
    """
    if not isinstance(states, torch.Tensor):
        raise TypeError(f"states must be a torch.Tensor, got {type(states).__name__}")
    if states.dim() < 2:
        raise ValueError(f"states must have shape (..., T, n); got {tuple(states.shape)}")
    if not states.is_floating_point():
        states = states.to(torch.get_default_dtype())
    return _Weight.apply(states, spec, semiring, tau, margin, threads)
