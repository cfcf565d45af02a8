"""Environment steps per second from Python, and the Python layer's share of a step.

    python python/benchmarks/env_speed.py [--others ipg,ipg] [--envs 16] [--seconds 10]

Steps ``NavigationVectorEnv`` (and, with ``--envs 1``, also the single ``NavigationEnv``)
on the T-intersection with random actions, and times the Rust call (``BatchCore.step``)
(and ``BatchCore.reset``) apart from the whole ``step`` (and ``reset``): the difference is what Python adds.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import ipgsim  # noqa: F401  (registers the environments)
from ipgsim.envs import NavigationEnv, NavigationVectorEnv


class TimedCore:
    """Wraps a ``BatchCore`` and adds up the seconds spent in its ``step`` and ``reset``."""

    def __init__(self, core):
        self._core = core
        self.seconds = 0.0

    def __getattr__(self, name):
        return getattr(self._core, name)

    def step(self, *args):
        t = time.perf_counter()
        self._core.step(*args)
        self.seconds += time.perf_counter() - t

    def reset(self, *args, **kwargs):
        t = time.perf_counter()
        out = self._core.reset(*args, **kwargs)
        self.seconds += time.perf_counter() - t
        return out


def measure(env, actions, seconds: float, single: bool):
    core = TimedCore(env._core)
    env._core = core
    env.reset(seed=0)
    steps, n = 0, 1 if single else env.num_envs
    start = time.perf_counter()
    k = 0
    while time.perf_counter() - start < seconds:
        out = env.step(actions[k % len(actions)])
        k += 1
        steps += n
        if single and (out[2] or out[3]):
            env.reset()
    total = time.perf_counter() - start
    return steps / total, (total - core.seconds) / core.seconds


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--scene", default="t_intersection")
    p.add_argument("--others", default="ipg,ipg")
    p.add_argument("--envs", type=int, default=16)
    p.add_argument("--seconds", type=float, default=10.0)
    p.add_argument("--threads", type=int, default=None)
    a = p.parse_args()
    others = [o for o in a.others.split(",") if o]
    rng = np.random.default_rng(0)
    low, high = np.array([-1.0, -1.5708]), np.array([1.0, 1.5708])
    if a.envs == 1:
        env = NavigationEnv(scene=a.scene, others=others)
        acts = [rng.uniform(low, high) for _ in range(1000)]
        rate, overhead = measure(env, acts, a.seconds, single=True)
        print(f"NavigationEnv, {a.scene}, others={a.others}: {rate:.0f} steps/s, Python adds {100 * overhead:.1f}% to the Rust step")
    env = NavigationVectorEnv(a.envs, scene=a.scene, others=others, threads=a.threads)
    acts = [rng.uniform(low, high, size=(a.envs, 2)) for _ in range(1000)]
    rate, overhead = measure(env, acts, a.seconds, single=False)
    print(f"NavigationVectorEnv x{a.envs}, {a.scene}, others={a.others}: {rate:.0f} env steps/s, Python adds {100 * overhead:.1f}% to the Rust step")


if __name__ == "__main__":
    main()
