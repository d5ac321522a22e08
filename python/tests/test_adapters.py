"""The PyTorch and JAX adapters: gradients through them equal specc's and finite
differences. Each test needs its framework; CI installs both."""

import numpy as np
import pytest

import specc
from conftest import trajectories


def finite_differences(f, x, h=1e-6):
    out = np.zeros_like(x)
    for index in np.ndindex(x.shape):
        up, down = x.copy(), x.copy()
        up[index] += h
        down[index] -= h
        out[index] = (f(up) - f(down)) / (2 * h)
    return out


def test_torch_gradcheck(phi1):
    torch = pytest.importorskip("torch")
    import specc.torch

    states = torch.tensor(trajectories(phi1, 3, 20, seed=21), dtype=torch.float64, requires_grad=True)
    assert np.isfinite(phi1.weight(states.detach().numpy())).all()
    smooth = lambda x: specc.torch.weight(phi1, x, semiring="soft-max-plus", tau=0.3)
    assert torch.autograd.gradcheck(smooth, (states,), eps=1e-6, atol=1e-5, rtol=1e-4)
    w = specc.torch.weight(phi1, states)
    assert w.shape == (3,) and w.dtype == torch.float64
    w.sum().backward()
    _, grad = phi1.weight_and_grad(states.detach().numpy())
    np.testing.assert_array_equal(states.grad.numpy(), grad)


def test_torch_planning_loop_improves_the_weight(phi1):
    torch = pytest.importorskip("torch")
    import specc.torch

    # Single integrator x_{t+1} = x_t + u_t written in torch; specc's weight is the loss.
    u = torch.zeros(40, 2, dtype=torch.float64, requires_grad=True)
    x0 = torch.tensor([[0.0, 0.0]], dtype=torch.float64)
    optimiser = torch.optim.Adam([u], lr=0.05)
    first = None
    for _ in range(60):
        states = x0 + torch.cumsum(u.clamp(-0.2, 0.2), dim=0)
        loss = -specc.torch.weight(phi1, states, semiring="soft-max-plus", tau=0.1)
        first = loss.item() if first is None else first
        optimiser.zero_grad()
        loss.backward()
        optimiser.step()
    assert loss.item() < first


def test_jax_grad_jit_and_vmap(phi1):
    jax = pytest.importorskip("jax")
    jax.config.update("jax_enable_x64", True)
    import jax.numpy as jnp
    import specc.jax

    batch = trajectories(phi1, 4, 20, seed=31)
    assert np.isfinite(phi1.weight(batch)).all(), "every walk has an accepting path to climb"
    f = lambda x: specc.jax.weight(phi1, x, semiring="soft-max-plus", tau=0.3)
    x = jnp.asarray(batch[0])
    assert float(jax.jit(f)(x)) == phi1.weight(batch[0], semiring="soft-max-plus", tau=0.3)
    g = jax.grad(f)(x)
    numeric = finite_differences(lambda y: phi1.weight(y, semiring="soft-max-plus", tau=0.3), batch[0])
    np.testing.assert_allclose(np.asarray(g), numeric, rtol=1e-5, atol=1e-6)
    vg = jax.jit(jax.vmap(jax.grad(f)))(jnp.asarray(batch))
    _, exact = phi1.weight_and_grad(batch, semiring="soft-max-plus", tau=0.3)
    np.testing.assert_allclose(np.asarray(vg), exact, rtol=1e-12, atol=1e-12)
    vw = jax.vmap(f)(jnp.asarray(batch))
    np.testing.assert_array_equal(np.asarray(vw), phi1.weight(batch, semiring="soft-max-plus", tau=0.3))


def test_integer_states_give_float_weights():
    """An int32 trajectory's weight of -1.5 reads -1.5 in both adapters, not -1."""
    [s] = specc.compile("state x\nspec s = F x > 1.5\n")
    expected = s.weight(np.zeros((3, 1)))
    assert expected == pytest.approx(-1.5)
    torch = pytest.importorskip("torch")
    from specc import torch as specc_torch
    w = specc_torch.weight(s, torch.zeros((3, 1), dtype=torch.int32))
    assert w.is_floating_point() and w.item() == pytest.approx(-1.5)
    jnp = pytest.importorskip("jax.numpy")
    from specc import jax as specc_jax
    wj = specc_jax.weight(s, jnp.zeros((3, 1), dtype=jnp.int32))
    assert jnp.issubdtype(wj.dtype, jnp.floating) and float(wj) == pytest.approx(-1.5)
