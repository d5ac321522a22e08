"""specc.gym: the wrappers pass Gymnasium's checker, reward and end episodes as the
spec says, keep to the shaping's promise, and name a wrong state."""

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium")
from gymnasium import spaces  # noqa: E402
from gymnasium.utils.env_checker import check_env  # noqa: E402
from gymnasium.vector import AutoresetMode, SyncVectorEnv  # noqa: E402

import specc  # noqa: E402
import specc.gym  # noqa: E402

TASK = """
state x, y
pred red   = x in [0.5, 1.0] & y in [-0.25, 0.25]
pred green = x in [0.5, 1.0] & y in [0.75, 1.25]
pred blue  = dist((x, y), (0.0, 1.0)) <= 0.3
spec task = F (red & F green) & G !blue
"""
RED, GREEN, BLUE = np.array([0.75, 0.0]), np.array([0.75, 1.0]), np.array([0.0, 1.0])


class PointRobot(gymnasium.Env):
    """A point in the plane moved by its velocity (|u| <= 1, dt = 0.1), observed as
    (x, y, time left); 100 steps at most."""

    metadata = {"render_modes": []}

    def __init__(self):
        self.observation_space = spaces.Box(-10.0, 10.0, (3,), np.float64)
        self.action_space = spaces.Box(-1.0, 1.0, (2,), np.float64)
        self.p = np.zeros(2)
        self.t = 0

    def _obs(self):
        return np.array([self.p[0], self.p[1], (100 - self.t) / 100.0])

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.p, self.t = np.zeros(2), 0
        return self._obs(), {}

    def step(self, action):
        self.p = np.clip(self.p + 0.1 * np.clip(action, -1, 1), -9.0, 9.0)
        self.t += 1
        return self._obs(), -0.01, False, self.t >= 100, {}


@pytest.fixture(scope="module")
def task():
    [spec] = specc.compile(TASK)
    return spec


def wrap(spec, **kw):
    return specc.gym.AutomatonReward(PointRobot(), spec, state_of=lambda obs: obs[:2], **kw)


def towards(p, goal):
    d = goal - p
    return d / max(np.linalg.norm(d), 0.1) if np.linalg.norm(d) > 1e-9 else np.zeros(2)


def run(env, policy, seed=0):
    obs, info = env.reset(seed=seed)
    rewards, infos, states = [], [info], [obs["observation"][:2]]
    while True:
        obs, r, terminated, truncated, info = env.step(policy(obs["observation"][:2], info))
        rewards.append(r)
        infos.append(info)
        states.append(obs["observation"][:2])
        if terminated or truncated:
            return np.array(rewards), infos, terminated, truncated, np.array(states)


def scripted(p, info):
    """Red first, then green, around the blue disk: satisfies the task."""
    seen_red = info["automaton_state"] != 0
    return towards(p, GREEN if seen_red else RED)


def test_the_wrappers_pass_gymnasiums_checker(task):
    check_env(wrap(task), skip_render_check=True)
    check_env(wrap(task, observe="state"), skip_render_check=True)


def test_a_policy_that_satisfies_the_spec(task):
    rewards, infos, terminated, truncated, states = run(wrap(task), scripted)
    assert terminated and not truncated and infos[-1]["accepted"] and not infos[-1]["left"]
    assert task.accepts(states), "the wrapper's verdict is the spec's on the same states"
    assert all(not i["accepted"] for i in infos[:-1]), "it ends at the first acceptance"
    assert rewards[-1] > 0.5, "the bonus on acceptance"
    # The shaping telescopes: the return is the bonus minus Phi(s_0), up to the
    # discount's part on the way (gamma = 1 makes it exact).
    rewards1, infos1, *_ = run(wrap(task, gamma=1.0), scripted)
    assert rewards1.sum() == pytest.approx(1.0 - infos1[0]["potential"], abs=1e-9)
    assert infos1[0]["potential"] < infos1[len(infos1) // 2]["potential"] < 0.0, "progress raises the potential"
    assert infos[-1]["weight"] == 0.0 and infos[0]["weight"] < 0.0


def test_a_policy_that_touches_blue_is_ended(task):
    rewards, infos, terminated, truncated, states = run(wrap(task), lambda p, info: towards(p, BLUE))
    assert terminated and infos[-1]["left"] and not infos[-1]["accepted"]
    assert infos[-1]["automaton_state"] == -1 and not task.accepts(states)
    assert infos[-1]["potential"] == 0.0, "terminal steps have potential 0"
    # With gamma = 1 every episode's return is its bonus minus Phi(s_0): no reward for dying.
    rewards1, infos1, *_ = run(wrap(task, gamma=1.0), lambda p, info: towards(p, BLUE))
    assert rewards1.sum() == pytest.approx(-infos1[0]["potential"], abs=1e-9)


def test_a_policy_that_dawdles_is_truncated_by_the_env(task):
    rewards, infos, terminated, truncated, _ = run(wrap(task), lambda p, info: np.array([0.0, -0.2]))
    assert truncated and not terminated and len(rewards) == 100
    assert infos[-1]["env_reward"] == -0.01 and not infos[-1]["accepted"]


def test_observations_hold_the_weight_vector_or_the_state(task):
    env = wrap(task)
    obs, info = env.reset()
    assert obs["automaton"].shape == (task.num_states,) and obs["automaton"].max() == 0.0
    assert env.observation_space.contains(obs)
    by_state = wrap(task, observe="state")
    obs, info = by_state.reset()
    assert obs["automaton"] == info["automaton_state"] == 0


def test_the_vector_form_equals_the_single_one(task):
    n = 3
    venv = SyncVectorEnv([PointRobot] * n, autoreset_mode=AutoresetMode.DISABLED)
    wrapped = specc.gym.AutomatonRewardVector(venv, task, state_of=lambda obs: obs[:, :2])
    assert wrapped.metadata["autoreset_mode"] == AutoresetMode.SAME_STEP
    single = wrap(task)
    obs, info = wrapped.reset(seed=0)
    one, one_info = single.reset(seed=0)
    policies = [scripted, lambda p, i: towards(p, BLUE), lambda p, i: np.array([0.0, -0.2])]
    ended = np.zeros(n, dtype=bool)
    finals = {}
    for _ in range(120):
        infos = [{"automaton_state": info["automaton_state"][k]} for k in range(n)]
        actions = np.stack([policies[k](obs["observation"][k, :2], infos[k]) for k in range(n)])
        obs, reward, terminated, truncated, info = wrapped.step(actions)
        if not ended[0]:
            one, r, t, tr, one_info = single.step(actions[0])
            assert reward[0] == pytest.approx(r, abs=1e-12)
            np.testing.assert_array_equal(info["final_obs"]["automaton"][0] if (t or tr) else obs["automaton"][0], one["automaton"])
        for k in np.flatnonzero(terminated | truncated):
            finals.setdefault(k, (bool(info["final_info"]["accepted"][k]), bool(info["final_info"]["left"][k]), bool(truncated[k])))
        ended |= terminated | truncated
        if ended.all():
            break
    assert finals == {0: (True, False, False), 1: (False, True, False), 2: (False, False, True)}
    # A finished sub-environment starts again at once (same step): its run is back at 0.
    assert obs["automaton"].max(axis=1).tolist() == [0.0] * n


def test_wrong_states_and_settings_are_named(task):
    env = specc.gym.AutomatonReward(PointRobot(), task)  # the observation has 3 values, the state 2
    with pytest.raises(ValueError, match=r"the observation \(no state_of given\) has shape \(3,\); the spec's state is \['x', 'y'\]"):
        env.reset()
    env = specc.gym.AutomatonReward(PointRobot(), task, state_of=lambda obs: obs[:1])
    with pytest.raises(ValueError, match=r"state_of\(obs\) has shape \(1,\)"):
        env.reset()
    with pytest.raises(RuntimeError, match="before reset"):
        wrap(task).step(np.zeros(2))
    with pytest.raises(ValueError, match="gamma"):
        wrap(task, gamma=1.5)
    with pytest.raises(ValueError, match="observe"):
        wrap(task, observe="everything")
    with pytest.raises(TypeError, match="specc.Spec"):
        specc.gym.AutomatonReward(PointRobot(), "F red")
    venv = SyncVectorEnv([PointRobot] * 2)
    with pytest.raises(ValueError, match="autoreset_mode=.*DISABLED"):
        specc.gym.AutomatonRewardVector(venv, task)
    nan_env = wrap(task)
    nan_env.reset()
    nan_env.unwrapped.p = np.array([np.nan, 0.0])
    with pytest.raises(ValueError, match="finite"):
        nan_env.step(np.zeros(2))


def test_track_steps_weights_and_runs_as_step_and_accepts_do(task):
    rng = np.random.default_rng(1)
    xs = rng.uniform(-0.5, 1.5, (40, 2))
    q, run = task.start(), 0
    for t, x in enumerate(xs):
        q_step = task.step(q, x)
        q, run = task.track(q, run, x)
        np.testing.assert_array_equal(q, q_step)
        accepted = run >= 0 and task.steps_to_accept()[run] == 0
        assert accepted == task.accepts(xs[: t + 1]), t
    batch_q, batch_run = task.track(np.tile(task.start(), (2, 1)), np.array([0, -1]), xs[:2])
    assert batch_run[1] == -1 and batch_q.shape == (2, task.num_states)
    with pytest.raises(ValueError, match="run"):
        task.track(task.start(), task.num_states, xs[0])
