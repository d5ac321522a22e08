"""Plan phi1 (reach RED, GREEN and GOAL, never touch BLUE) with dynamics written in
PyTorch and specc's automaton weight as the loss: the drop-in objective for a learning
pipeline. Single integrator x_{t+1} = x_t + dt u_t, |u| <= 1, from (-1, -1), H = 50.

    python examples/python/plan_torch.py            # prints progress and the plan's verdict
"""

import pathlib
import time

import numpy as np
import torch

import specc
import specc.torch

HERE = pathlib.Path(__file__).resolve().parent
[phi1] = specc.compile(HERE.parent / "phi1.spec")

dt, horizon = 0.1, 50
x0 = torch.tensor([[-1.0, -1.0]], dtype=torch.float64)
# Unconstrained parameters squashed into the control bounds.
raw = torch.zeros(horizon, 2, dtype=torch.float64, requires_grad=True)
optimiser = torch.optim.Adam([raw], lr=0.05)


def rollout(raw: torch.Tensor) -> torch.Tensor:
    u = torch.tanh(raw)
    return torch.cat([x0, x0 + dt * torch.cumsum(u, dim=0)])


start = time.perf_counter()
for iteration in range(3000):
    states = rollout(raw)
    # Soft-max-plus spreads the gradient over every accepting path, so the zero start
    # is no plateau; max-plus decides acceptance.
    loss = -specc.torch.weight(phi1, states, semiring="soft-max-plus", tau=0.05)
    if phi1.accepts(states.detach().numpy()):
        break
    optimiser.zero_grad()
    loss.backward()
    optimiser.step()
    if iteration % 200 == 0:
        print(f"iteration {iteration:4d}  soft-max-plus weight {-loss.item():9.4f}")

states = rollout(raw).detach().numpy()
print(
    f"after {iteration} iterations ({time.perf_counter() - start:.2f} s): "
    f"{'accepted' if phi1.accepts(states) else 'rejected'}, max-plus weight {phi1.weight(states):.4f}, "
    f"robustness {phi1.robustness(states):.4f}"
)
np.savetxt("plan_torch.csv", states, delimiter=",", header="x,y", comments="")
