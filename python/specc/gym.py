"""Gymnasium wrappers that make a spec's automaton the task of an RL environment (a
"reward machine"): the observation gains the automaton's weight vector (or its state),
the reward is a potential-based shaping of the max-plus weight plus a bonus on
acceptance, and an episode ends when the spec is satisfied or can no longer be.

    import gymnasium, specc, specc.gym
    [spec] = specc.compile("examples/phi1.spec")
    env = specc.gym.AutomatonReward(MyRobotEnv(), spec, state_of=lambda obs: obs[:2])

The potential. For the max-plus weight vector q (q[s] <= 0: how far the trajectory so
far is from a run that ends in automaton state s, 0 when it reads exactly such a run)
and d(s) the fewest transitions from s to acceptance (``Spec.steps_to_accept``),

    Phi(q) = max over s with d(s) defined of  q[s] - transition_cost * d(s),

0 on acceptance, lower the farther the robot is from the next region and the more
regions remain; Phi = 0 at every terminal step. The reward of a step is

    accept_bonus * [accepted] + gamma * Phi(q') - Phi(q).

Why it keeps optimal policies: Phi is a function of the wrapped environment's state
(the inner state and q, both in the observation), so this is Ng, Harada and Russell's
(1999) shaping F = gamma Phi(s') - Phi(s): over any episode the shaping sums to
-Phi(s_0) plus a discounted Phi at the end (0 at a terminal step), the same for every
policy from s_0, so the shaped and the unshaped tasks (``accept_bonus`` on acceptance)
rank policies alike. Use the learner's own discount as ``gamma``.

The automaton's run reads each observation's state once, after ``reset`` too: the
spec is judged on x_0, x_1, ... as ``Spec.accepts`` judges a trajectory.
"""

from __future__ import annotations

from typing import Any, Callable, Optional

import numpy as np

try:
    import gymnasium
    from gymnasium import spaces
    from gymnasium.vector import AutoresetMode, VectorWrapper
except ImportError as e:  # pragma: no cover - the message is the point
    raise ImportError("specc.gym wraps Gymnasium environments: pip install gymnasium") from e

from specc._specc import Spec

__all__ = ["AutomatonReward", "AutomatonRewardVector"]

LEFT = -1  # the run has left the automaton: no accepting path is left


class _Task:
    """What both wrappers share: the spec, its distances and the potential."""

    def __init__(self, spec: Spec, state_of, gamma, accept_bonus, transition_cost, floor, observe, margin):
        if not isinstance(spec, Spec):
            raise TypeError(f"spec must be a specc.Spec, not {type(spec).__name__}")
        if observe not in ("weights", "state"):
            raise ValueError(f"observe is 'weights' (the max-plus weight vector) or 'state' (the run's state), not {observe!r}")
        for name, value in [("gamma", gamma), ("accept_bonus", accept_bonus), ("transition_cost", transition_cost)]:
            if not np.isfinite(value) or value < 0:
                raise ValueError(f"{name} must be a finite number >= 0, not {value!r}")
        if not gamma <= 1:
            raise ValueError(f"gamma is a discount in [0, 1], not {gamma!r}")
        if not (floor < 0):
            raise ValueError(f"floor must be below 0 (weights are at most 0), not {floor!r}")
        self.spec, self.state_of = spec, state_of
        self.gamma, self.accept_bonus, self.floor, self.observe, self.margin = gamma, accept_bonus, floor, observe, margin
        steps = spec.steps_to_accept()
        self.live = np.array([d is not None for d in steps])
        self.accepting = np.array([d == 0 for d in steps])
        self.accepting_at = np.flatnonzero(self.accepting)
        # +inf for a state that cannot reach acceptance: q - cost is then -inf there,
        # so a plain max leaves it out (q is never +inf).
        self.cost = np.array([transition_cost * d if d is not None else np.inf for d in steps])
        # Python lists for the one-robot path: indexing them beats a numpy call.
        self.live_list, self.accepting_list = self.live.tolist(), self.accepting.tolist()
        self.n, self.states = len(spec.state), spec.num_states

    def automaton_space(self):
        if self.observe == "state":
            return spaces.Discrete(self.states + 1)  # the last: the run has left
        return spaces.Box(self.floor, 0.0, (self.states,), np.float64)

    def x(self, obs: Any, batch: Optional[int]) -> np.ndarray:
        x = self.state_of(obs) if self.state_of is not None else obs
        if not (isinstance(x, np.ndarray) and x.dtype == np.float64):
            x = np.asarray(x, dtype=np.float64)
        want = (self.n,) if batch is None else (batch, self.n)
        if x.shape != want:
            source = "state_of(obs)" if self.state_of is not None else "the observation (no state_of given)"
            raise ValueError(
                f"{source} has shape {x.shape}; the spec's state is {self.spec.state}, so it must have shape {want}"
            )
        return x

    def potential(self, q: np.ndarray) -> np.ndarray:
        return np.maximum((q - self.cost).max(axis=-1), self.floor)

    def weight(self, q: np.ndarray) -> np.ndarray:
        """q^T beta in max-plus: the weight of the trajectory so far."""
        if len(self.accepting_at) == 0:
            return np.full(q.shape[:-1], -np.inf)[()]
        return q[..., self.accepting_at].max(axis=-1)

    def shown(self, q: np.ndarray, run: Any) -> Any:
        if self.observe == "state":
            if isinstance(run, int):
                return np.int64(self.states if run < 0 else run)
            return np.where(run < 0, self.states, run).astype(np.int64)
        # Weights are at most 0: only the floor needs applying.
        return np.maximum(q, self.floor)

    def first(self, x: np.ndarray, batch: Optional[int]):
        q0 = self.spec.start(margin=self.margin)
        if batch is None:
            return self.spec.track(q0, 0, x, margin=self.margin)
        return self.spec.track(np.tile(q0, (batch, 1)), np.zeros(batch, dtype=np.int64), x, margin=self.margin)

    def verdict(self, run: Any):
        if isinstance(run, int):
            return (run >= 0 and self.accepting_list[run]), (run < 0 or not self.live_list[run])
        run = np.asarray(run)
        accepted = (run >= 0) & self.accepting[np.maximum(run, 0)]
        left = (run < 0) | ~self.live[np.maximum(run, 0)]
        return accepted, left


class AutomatonReward(gymnasium.Wrapper):
    """One environment with the spec as its task (see the module's text for the reward).

    ``state_of(obs)`` gives the spec's state (``spec.state``, in order) from an
    observation; without it the observation itself must be that state. The observation
    becomes ``{"observation": obs, "automaton": ...}``: the max-plus weight vector
    clipped to ``[floor, 0]`` (``observe="weights"``; -inf, a state the run cannot be
    in, reads as ``floor``) or the run's state, ``num_states`` once it has left the
    automaton (``observe="state"``). ``terminated`` on acceptance, when no accepting
    path is left, or when the inner environment terminates; ``info`` gains
    ``accepted``, ``left`` (no accepting path left), ``automaton_state``, ``weight``
    (the trajectory's max-plus weight so far), ``potential`` and ``env_reward``.
    """

    def __init__(
        self,
        env: gymnasium.Env,
        spec: Spec,
        state_of: Optional[Callable[[Any], Any]] = None,
        *,
        gamma: float = 0.99,
        accept_bonus: float = 1.0,
        transition_cost: float = 1.0,
        floor: float = -100.0,
        observe: str = "weights",
        margin: float = 0.0,
    ):
        super().__init__(env)
        self.task = _Task(spec, state_of, gamma, accept_bonus, transition_cost, floor, observe, margin)
        self.observation_space = spaces.Dict({"observation": env.observation_space, "automaton": self.task.automaton_space()})
        self._q: Optional[np.ndarray] = None
        self._run = 0
        self._potential = 0.0

    def _observe(self, obs: Any) -> dict:
        return {"observation": obs, "automaton": self.task.shown(self._q, self._run)}

    def reset(self, *, seed: Optional[int] = None, options: Optional[dict] = None):
        obs, info = self.env.reset(seed=seed, options=options)
        self._q, self._run = self.task.first(self.task.x(obs, None), None)
        self._potential = float(self.task.potential(self._q))
        return self._observe(obs), self._info(info, env_reward=0.0, potential=self._potential)

    def _info(self, info: dict, env_reward: float, potential: float) -> dict:
        accepted, left = self.task.verdict(self._run)
        info = dict(info)
        info.update(
            accepted=accepted,
            left=left,
            automaton_state=self._run,
            weight=float(self.task.weight(self._q)),
            potential=potential,
            env_reward=float(env_reward),
        )
        return info

    def step(self, action: Any):
        if self._q is None:
            raise RuntimeError("step() before reset(): the automaton's run starts at reset")
        obs, env_reward, terminated, truncated, info = self.env.step(action)
        before = self._potential
        x = self.task.x(obs, None)
        self._q, self._run = self.task.spec.track(self._q, self._run, x, margin=self.task.margin)
        accepted, left = self.task.verdict(self._run)
        terminated = bool(terminated or accepted or left)
        self._potential = 0.0 if terminated else float(self.task.potential(self._q))
        reward = self.task.accept_bonus * float(accepted) + self.task.gamma * self._potential - before
        return self._observe(obs), reward, terminated, truncated, self._info(info, env_reward, self._potential)


class AutomatonRewardVector(VectorWrapper):
    """``AutomatonReward`` for a vector environment: every sub-environment's weight
    vector and run step in one native call per step.

    The inner environment must not reset itself (``autoreset_mode=DISABLED``: the
    spec ends episodes it does not know of); this wrapper resets each finished
    sub-environment in the same step (``AutoresetMode.SAME_STEP``): the returned
    observation is the new episode's, the last one is in ``info["final_obs"]`` (rows
    where ``info["_final_obs"]``); ``info`` describes the step taken, a copy of it is
    in ``info["final_info"]``. ``state_of(obs)`` maps the batched
    observation to states ``(num_envs, n)``. ``info`` holds ``accepted``, ``left``,
    ``automaton_state``, ``weight``, ``potential`` and ``env_reward`` as arrays.
    """

    def __init__(
        self,
        env: gymnasium.vector.VectorEnv,
        spec: Spec,
        state_of: Optional[Callable[[Any], Any]] = None,
        *,
        gamma: float = 0.99,
        accept_bonus: float = 1.0,
        transition_cost: float = 1.0,
        floor: float = -100.0,
        observe: str = "weights",
        margin: float = 0.0,
    ):
        mode = env.metadata.get("autoreset_mode")
        if mode != AutoresetMode.DISABLED:
            raise ValueError(
                f"the vector environment resets itself (autoreset_mode={mode}); make it with "
                "autoreset_mode=gymnasium.vector.AutoresetMode.DISABLED, e.g. "
                "SyncVectorEnv(fns, autoreset_mode=AutoresetMode.DISABLED): the spec ends episodes it does not know of"
            )
        super().__init__(env)
        self.task = _Task(spec, state_of, gamma, accept_bonus, transition_cost, floor, observe, margin)
        single = spaces.Dict({"observation": env.single_observation_space, "automaton": self.task.automaton_space()})
        self.single_observation_space = single
        self.observation_space = gymnasium.vector.utils.batch_space(single, env.num_envs)
        self.metadata = {**env.metadata, "autoreset_mode": AutoresetMode.SAME_STEP}
        self._q: Optional[np.ndarray] = None
        self._run: Optional[np.ndarray] = None
        self._potential: Optional[np.ndarray] = None

    def _observe(self, obs: Any) -> dict:
        return {"observation": obs, "automaton": self.task.shown(self._q, self._run)}

    def _info(self, info: dict, env_reward: np.ndarray, potential: np.ndarray) -> dict:
        accepted, left = self.task.verdict(self._run)
        info = dict(info)
        info.update(
            accepted=accepted,
            left=left,
            automaton_state=np.asarray(self._run).copy(),
            weight=self.task.weight(self._q),
            potential=potential,
            env_reward=np.asarray(env_reward, dtype=np.float64),
        )
        return info

    def reset(self, *, seed: Any = None, options: Optional[dict] = None):
        obs, info = self.env.reset(seed=seed, options=options)
        self._q, self._run = self.task.first(self.task.x(obs, self.num_envs), self.num_envs)
        self._potential = self.task.potential(self._q)
        return self._observe(obs), self._info(info, np.zeros(self.num_envs), self._potential)

    def step(self, actions: Any):
        if self._q is None:
            raise RuntimeError("step() before reset(): the automaton's runs start at reset")
        obs, env_reward, terminated, truncated, info = self.env.step(actions)
        before = self._potential
        x = self.task.x(obs, self.num_envs)
        self._q, self._run = self.task.spec.track(self._q, self._run, x, margin=self.task.margin)
        accepted, left = self.task.verdict(self._run)
        terminated = np.asarray(terminated, dtype=bool) | accepted | left
        truncated = np.asarray(truncated, dtype=bool)
        after = np.where(terminated, 0.0, self.task.potential(self._q))
        reward = self.task.accept_bonus * accepted + self.task.gamma * after - before
        info = self._info(info, env_reward, after)
        done = terminated | truncated
        if done.any():
            observed = self._observe(obs)
            info["final_obs"] = observed
            info["final_info"] = {k: v for k, v in info.items() if k != "final_obs"}
            info["_final_obs"] = done
            new_obs, new_info = self.env.reset(options={"reset_mask": done})
            q0, run0 = self.task.first(self.task.x(new_obs, self.num_envs), self.num_envs)
            self._q = np.where(done[:, None], q0, self._q)
            self._run = np.where(done, run0, self._run)
            after = np.where(done, self.task.potential(self._q), after)
            obs = new_obs
        self._potential = after
        return self._observe(obs), reward, terminated, truncated, info
