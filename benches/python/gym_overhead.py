"""What specc.gym's wrappers add per environment step: a point robot (the tests'
environment) stepped bare and wrapped, one environment and a vector of 16, on the
tests' spec (`F (red & F green) & G !blue`) and on phi2 (examples/phi2.spec's
automaton over the first two state components of a 5-component observation).

    pip install ./python gymnasium
    python benches/python/gym_overhead.py [--steps 20000]

Bare and wrapped are timed round-robin in one run; the robot stands still, so no
episode ends and every step is the same work. Not a test: the numbers are times.
"""

import argparse
import pathlib
import time

import gymnasium
import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, SyncVectorEnv

import specc
import specc.gym

TASK = """
state x, y
pred red   = x in [0.5, 1.0] & y in [-0.25, 0.25]
pred green = x in [0.5, 1.0] & y in [0.75, 1.25]
pred blue  = dist((x, y), (0.0, 1.0)) <= 0.3
spec task = F (red & F green) & G !blue
"""


class Robot(gymnasium.Env):
    def __init__(self, n: int = 2):
        self.observation_space = spaces.Box(-10.0, 10.0, (n,), np.float64)
        self.action_space = spaces.Box(-1.0, 1.0, (2,), np.float64)
        self.p = np.zeros(n)
        self.p[:2] = [-1.0, -1.0]

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        return self.p.copy(), {}

    def step(self, action):
        return self.p.copy(), 0.0, False, False, {}


def per_step(env, steps: int, batch: int) -> float:
    env.reset(seed=0)
    action = np.zeros((batch, 2)) if batch > 1 else np.zeros(2)
    began = time.perf_counter()
    for _ in range(steps):
        env.step(action)
    return (time.perf_counter() - began) / steps * 1e6


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--steps", type=int, default=20000)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    [task] = specc.compile(TASK)
    [phi2] = specc.compile(pathlib.Path(__file__).resolve().parents[2] / "examples" / "phi2.spec")
    vector = lambda n: SyncVectorEnv([lambda: Robot(n)] * 16, autoreset_mode=AutoresetMode.DISABLED)  # noqa: E731
    cases = {
        ("task", "bare", 1): lambda: Robot(2),
        ("task", "wrapped", 1): lambda: specc.gym.AutomatonReward(Robot(2), task),
        ("task", "bare", 16): lambda: vector(2),
        ("task", "wrapped", 16): lambda: specc.gym.AutomatonRewardVector(vector(2), task),
        ("phi2", "bare", 1): lambda: Robot(5),
        ("phi2", "wrapped", 1): lambda: specc.gym.AutomatonReward(Robot(5), phi2),
        ("phi2", "bare", 16): lambda: vector(5),
        ("phi2", "wrapped", 16): lambda: specc.gym.AutomatonRewardVector(vector(5), phi2),
    }
    times = {k: [] for k in cases}
    for _ in range(args.repeat):
        for key, make in cases.items():
            batch = key[2]
            times[key].append(per_step(make(), args.steps // batch, batch))
    print(f"\nspec states: task {task.num_states}, phi2 {phi2.num_states}\n")
    print("| spec | envs | bare us/step | wrapped us/step | added us/step | added per env |")
    print("| --- | ---: | ---: | ---: | ---: | ---: |")
    for spec in ("task", "phi2"):
        for batch in (1, 16):
            bare, wrapped = (min(times[(spec, w, batch)]) for w in ("bare", "wrapped"))
            print(f"| {spec} | {batch} | {bare:.1f} | {wrapped:.1f} | {wrapped - bare:.1f} | {(wrapped - bare) / batch:.1f} |")


if __name__ == "__main__":
    main()
