"""specc's weight inside JAX: ``specc.jax.weight(spec, states)`` is a ``jax.custom_vjp``
whose forward and backward passes are one host callback into specc (weight and exact
gradient together). It works under ``jax.jit``, ``jax.grad`` and ``jax.vmap``; a batch
under ``vmap`` reaches specc as one call, spread over all cores.

States ``(..., T, n)`` give weights of shape ``...``, in the dtype of ``states`` when
it is a floating type (float32 unless ``jax_enable_x64`` is on; specc computes in
float64 either way); integer or boolean states give JAX's default float type, so a
weight of -0.5 never reads 0.

>>> import jax, jax.numpy as jnp, specc, specc.jax
>>> [spec] = specc.compile("state x\\nspec s = F (x > 1)")
>>> g = jax.grad(lambda x: specc.jax.weight(spec, x))(jnp.zeros((5, 1)))
>>> g.shape
(5, 1)
"""

from __future__ import annotations

import functools
from typing import Callable

import jax
import jax.numpy as jnp
import numpy as np

from specc._specc import Spec

__all__ = ["weight"]


@functools.lru_cache(maxsize=256)
def _weight_function(spec: Spec, semiring: str, tau: float, margin: float) -> Callable[[jax.Array], jax.Array]:
    def host(states: np.ndarray) -> "tuple[np.ndarray, np.ndarray]":
        x = np.asarray(states)
        batch = np.ascontiguousarray(x, dtype=np.float64)
        # One trajectory stays 2-D: specc then runs it on this thread, without a pool.
        batch = batch if batch.ndim == 2 else batch.reshape((-1,) + x.shape[-2:])
        w, grad = spec.weight_and_grad(batch, semiring=semiring, tau=tau, margin=margin)
        return np.asarray(w, dtype=x.dtype).reshape(x.shape[:-2]), grad.astype(x.dtype).reshape(x.shape)

    def both(states: jax.Array) -> "tuple[jax.Array, jax.Array]":
        shapes = (jax.ShapeDtypeStruct(states.shape[:-2], states.dtype), jax.ShapeDtypeStruct(states.shape, states.dtype))
        # expand_dims: under vmap the callback sees the batch as a leading axis, which
        # `host` handles like any other leading axis, in one call.
        return jax.pure_callback(host, shapes, states, vmap_method="expand_dims")

    @jax.custom_vjp
    def weigh(states: jax.Array) -> jax.Array:
        return both(states)[0]

    def forward(states: jax.Array) -> "tuple[jax.Array, jax.Array]":
        w, grad = both(states)
        return w, grad

    def backward(grad: jax.Array, upstream: jax.Array) -> "tuple[jax.Array]":
        # A weight of -inf (no accepting run) has a zero gradient: keep it zero.
        seed = jnp.where(jnp.isfinite(upstream), upstream, 0.0)
        return (seed[..., None, None] * grad,)

    weigh.defvjp(forward, backward)
    return weigh


def weight(spec: Spec, states: jax.Array, semiring: str = "max-plus", tau: float = 0.05, margin: float = 0.0) -> jax.Array:
    """The automaton weight of ``states`` ``(..., T, n)``, differentiable in ``states``.

    Same arguments as ``Spec.weight``; checks of shape and values happen in specc, so
    under ``jit`` a bad trajectory raises when the computation runs.
    """
    if jnp.ndim(states) < 2:
        raise ValueError(f"states must have shape (..., T, n); got {jnp.shape(states)}")
    states = jnp.asarray(states)
    if not jnp.issubdtype(states.dtype, jnp.floating):
        states = states.astype(jnp.result_type(float))
    return _weight_function(spec, str(semiring), float(tau), float(margin))(states)
