"""Results do not depend on the thread count; the same seed gives the same episode;
different seeds give different episodes."""

from __future__ import annotations

import numpy as np
import pytest

import ipgsim
from ipgsim.envs import NavigationEnv, NavigationParallelEnv, NavigationVectorEnv


def _rollout(venv, seed, steps, actions_seed=3):
    """Every array a vector env returns over ``steps`` steps (and the reset)."""
    rng = np.random.default_rng(actions_seed)
    obs, info = venv.reset(seed=seed)
    out = {"obs": [obs], "rew": [], "term": [], "trunc": [], "dist": [], "terms": []}
    for _ in range(steps):
        a = rng.uniform(-1.0, 1.0, size=(venv.num_envs, 2))
        obs, r, te, tr, info = venv.step(a)
        out["obs"].append(obs)
        out["rew"].append(r)
        out["term"].append(te)
        out["trunc"].append(tr)
        out["dist"].append(info["distance"])
        out["terms"].append(np.stack([info["reward_terms"][k] for k in sorted(info["reward_terms"])]))
    return {k: np.stack(v) for k, v in out.items()}


def _assert_same(a, b):
    assert a.keys() == b.keys()
    for k in a:
        # Bit for bit, not approximately (NaN-free arrays, so array_equal is exact).
        np.testing.assert_array_equal(a[k], b[k], err_msg=k)


@pytest.mark.parametrize(
    "scene,others,n,steps",
    [
        ("hallway_standard", ["orca"], 8, 40),
        ("t_intersection", ["blind", "orca"], 6, 40),
    ],
)
def test_thread_count_does_not_change_results(scene, others, n, steps):
    kw = dict(scene=scene, others=others, max_steps=30)
    one = _rollout(NavigationVectorEnv(n, threads=1, **kw), 42, steps)
    two = _rollout(NavigationVectorEnv(n, threads=2, **kw), 42, steps)
    _assert_same(one, two)
    # Some episodes ended within the run (so autoresets are covered too).
    assert (one["term"] | one["trunc"]).any()


def test_thread_count_does_not_change_results_with_ipg():
    """IPG is the point here: its imagined games must solve the same on any thread."""
    kw = dict(scene="hallway_standard", others=["ipg"], max_steps=25)
    one = _rollout(NavigationVectorEnv(3, threads=1, **kw), 5, 30)
    two = _rollout(NavigationVectorEnv(3, threads=2, **kw), 5, 30)
    _assert_same(one, two)


def test_same_seed_same_episode(small_kwargs):
    env = NavigationEnv(**small_kwargs)
    runs = []
    for _ in range(2):
        obs, _ = env.reset(seed=123)
        rows, rewards = [obs], []
        rng = np.random.default_rng(0)
        for _ in range(25):
            obs, r, term, trunc, _ = env.step(rng.uniform(-1, 1, size=2))
            rows.append(obs)
            rewards.append(r)
            if term or trunc:
                break
        runs.append((np.stack(rows), np.array(rewards), env.episode()["states"].copy()))
    for a, b in zip(*runs):
        np.testing.assert_array_equal(a, b)
    # A fresh environment agrees with the reused one.
    fresh = NavigationEnv(**small_kwargs)
    np.testing.assert_array_equal(fresh.reset(seed=123)[0], runs[0][0][0])


def test_unseeded_resets_continue_a_seeded_stream(small_kwargs):
    a = NavigationEnv(**small_kwargs)
    b = NavigationEnv(**small_kwargs)
    a.reset(seed=8)
    b.reset(seed=8)
    for _ in range(3):
        oa, ia = a.reset()
        ob, ib = b.reset()
        assert ia["episode_seed"] == ib["episode_seed"]
        np.testing.assert_array_equal(oa, ob)


def test_different_seeds_differ(small_kwargs):
    env = NavigationEnv(**small_kwargs)
    first = {}
    for s in range(6):
        obs, _ = env.reset(seed=s)
        first[s] = obs
        ep = env.episode()
        assert ep["seed"] == s
    distinct = {first[s].tobytes() for s in first}
    assert len(distinct) == len(first)


def test_vector_env_seed_offsets_differ(small_kwargs):
    venv = NavigationVectorEnv(4, **small_kwargs)
    obs, _ = venv.reset(seed=0)
    assert len({row.tobytes() for row in obs}) == 4


def test_parallel_env_same_seed_same_episode():
    kw = dict(scene="hallway_wide", learners=2, others=["blind"], max_steps=30)
    envs = [NavigationParallelEnv(**kw), NavigationParallelEnv(**kw)]
    obs = [e.reset(seed=17)[0] for e in envs]
    for k in obs[0]:
        np.testing.assert_array_equal(obs[0][k], obs[1][k])
    for t in range(10):
        if not envs[0].agents:
            break
        acts = {a: np.array([0.3, 0.1 * t]) for a in envs[0].agents}
        r0 = envs[0].step(acts)
        r1 = envs[1].step(acts)
        for k in r0[0]:
            np.testing.assert_array_equal(r0[0][k], r1[0][k])
        assert r0[1] == r1[1] and r0[2] == r1[2] and r0[3] == r1[3]


def test_simulation_is_deterministic():
    scene = ipgsim.Scene.load("orca_hallway", steps=60)
    a = scene.simulation()
    b = scene.simulation()
    a.run()
    b.run()
    np.testing.assert_array_equal(a.states, b.states)
    assert a.events == b.events
    assert a.metrics == b.metrics
