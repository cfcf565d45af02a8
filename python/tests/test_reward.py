"""The learner's reward (the paper's Appendix C): the goal term telescopes, the terms in
``info["reward_terms"]`` make up the reward, reaching the goal and colliding end the
episode with their bonus and penalty."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ipgsim.envs import NavigationEnv

PURE_GOAL = {
    "hierarchy_floor": None,
    "survival_floor": None,
    "energy_weight": 0.0,
    "goal_reward": 0.0,
    "collision_penalty": 0.0,
}


def _start_distance(env) -> float:
    ep = env.episode()
    i = ep["learners"][0]
    x, y = ep["states"][i][:2]
    gx, gy = ep["goals"][i]
    return math.hypot(gx - x, gy - y)


@pytest.mark.parametrize("seed", [0, 4])
def test_pure_goal_reward_telescopes(seed):
    """With only the goal term, the return is d0^2 - d_T^2."""
    env = NavigationEnv(scene="hallway_wide", others=["blind"], max_steps=40, reward=PURE_GOAL)
    env.reset(seed=seed)
    d0 = _start_distance(env)
    rng = np.random.default_rng(seed)
    total = 0.0
    prev = d0
    for _ in range(40):
        _, r, term, trunc, info = env.step(rng.uniform(-1, 1, size=2) * [1.0, 1.5])
        d = info["distance"]
        # Each step's reward is the decrease of the squared distance.
        assert r == pytest.approx(prev**2 - d**2, rel=1e-9, abs=1e-12)
        assert info["reward_terms"]["goal"] == pytest.approx(r, rel=1e-12, abs=1e-15)
        prev = d
        total += r
        if term or trunc:
            break
    assert total == pytest.approx(d0**2 - prev**2, rel=1e-9, abs=1e-9)
    assert info["episode"]["returns"][0] == pytest.approx(total, rel=1e-12)
    assert total != 0.0


def test_pure_goal_reward_telescopes_toward_the_goal(goal_controller):
    """Driving to the goal, the return is close to d0^2 (the goal tolerance remains)."""
    env = NavigationEnv(scene="hallway_wide", others=[], max_steps=150, reward=PURE_GOAL)
    env.reset(seed=0)
    d0 = _start_distance(env)
    total = 0.0
    while True:
        _, r, term, trunc, info = env.step(goal_controller(env.episode()))
        total += r
        if term or trunc:
            break
    assert info["outcome"] == "reached"
    assert total == pytest.approx(d0**2 - info["distance"] ** 2, rel=1e-9)
    assert info["distance"] < 0.25


def test_reward_terms_make_up_the_reward():
    """Default reward: shaped = max(goal + energy-weighted, floors); reward = shaped +
    terminal + collision; energy is -(|a| + |w|) of the applied (clamped) control."""
    env = NavigationEnv(scene="hallway_standard", others=["blind"], max_steps=60)
    env.reset(seed=2)
    a_max, w_max = env._core.action_bounds[1]
    rng = np.random.default_rng(1)
    prev = _start_distance(env)
    floors_hit = 0
    for _ in range(60):
        a = rng.uniform(-1.5, 1.5, size=2) * [a_max, w_max]
        _, r, term, trunc, info = env.step(a)
        t = info["reward_terms"]
        assert set(t) == {"goal", "energy", "shaped", "terminal", "collision"}
        assert r == pytest.approx(t["shaped"] + t["terminal"] + t["collision"], abs=1e-12)
        applied = np.clip(a, [-a_max, -w_max], [a_max, w_max])
        assert t["energy"] == pytest.approx(-(abs(applied[0]) + abs(applied[1])), rel=1e-12)
        d = info["distance"]
        assert t["goal"] == pytest.approx(prev**2 - d**2, rel=1e-9, abs=1e-12)
        prev = d
        expected = t["goal"] + t["energy"]  # goal_weight 1, energy_weight 1
        if t["goal"] > 0:
            expected = max(expected, 0.01)  # hierarchy floor
        if t["collision"] == 0.0:
            expected = max(expected, 0.01)  # survival floor
        assert t["shaped"] == pytest.approx(expected, abs=1e-12)
        floors_hit += t["shaped"] != t["goal"] + t["energy"]
        if term or trunc:
            break
    assert floors_hit > 0


def test_weights_scale_the_terms():
    kw = dict(scene="hallway_wide", others=["blind"], max_steps=20)
    base = NavigationEnv(**kw, reward={**PURE_GOAL, "goal_weight": 1.0})
    scaled = NavigationEnv(**kw, reward={**PURE_GOAL, "goal_weight": 3.0, "energy_weight": 0.5})
    base.reset(seed=1)
    scaled.reset(seed=1)
    for k in range(15):
        a = [0.8, 0.1 * k]
        _, r1, *_, i1 = base.step(a)
        _, r2, *_, i2 = scaled.step(a)
        assert i1["reward_terms"]["goal"] == i2["reward_terms"]["goal"]
        assert r2 == pytest.approx(3.0 * r1 + 0.5 * i2["reward_terms"]["energy"], rel=1e-9, abs=1e-12)


def test_reaching_the_goal_terminates_with_the_goal_reward(goal_controller):
    env = NavigationEnv(scene="hallway_wide", others=["blind"], max_steps=200, reward={"goal_reward": 7.5})
    env.reset(seed=0)  # the learner reaches its goal before the blind agent bothers it
    for step in range(200):
        _, r, term, trunc, info = env.step(goal_controller(env.episode()))
        if term or trunc:
            break
        assert info["reward_terms"]["terminal"] == 0.0
    assert term and not trunc
    assert info["outcome"] == "reached" and info["is_success"] is True
    assert info["reward_terms"]["terminal"] == 7.5
    assert info["reward_terms"]["collision"] == 0.0
    assert r == pytest.approx(info["reward_terms"]["shaped"] + 7.5)
    # Reached means within the goal tolerance (0.2 m for the external profile).
    assert info["distance"] <= 0.2 + 1e-9
    assert info["episode"]["learners"] == ["reached"]
    assert info["episode"]["agents"][0]["outcome"] == "reached"


def test_collision_terminates_with_the_penalty(goal_controller):
    """Seed 1: driving straight for its goal, the learner meets the blind agent head-on."""
    env = NavigationEnv(scene="hallway_wide", others=["blind"], max_steps=200, reward={"collision_penalty": 4.0})
    env.reset(seed=1)
    for step in range(200):
        _, r, term, trunc, info = env.step(goal_controller(env.episode()))
        if term or trunc:
            break
        assert info["reward_terms"]["collision"] == 0.0
    assert term and not trunc
    assert info["outcome"] == "collided" and info["is_success"] is False
    assert info["reward_terms"]["collision"] == -4.0
    assert info["reward_terms"]["terminal"] == 0.0
    assert r == pytest.approx(info["reward_terms"]["shaped"] - 4.0)
    # No survival floor on the step of a collision (only the hierarchy rule).
    t = info["reward_terms"]
    raw = t["goal"] + t["energy"]
    assert t["shaped"] == pytest.approx(max(raw, 0.01) if t["goal"] > 0 else raw)


def test_collision_with_a_wall_terminates(goal_controller):
    """Driving full speed north into the boundary is a collision too."""
    env = NavigationEnv(scene="hallway_wide", others=[], max_steps=120)
    env.reset(seed=0)
    for step in range(120):
        ep = env.episode()
        x, y, theta, v = ep["states"][0]
        err = (math.pi / 2 - theta + math.pi) % (2 * math.pi) - math.pi
        _, r, term, trunc, info = env.step([1.0, 3.0 * err])
        if term or trunc:
            break
    assert term and info["outcome"] == "collided"
    assert info["reward_terms"]["collision"] == -5.0  # the default penalty
    assert env.episode()["done"]
    assert env.episode()["states"][0][1] > 2.0  # it got to the north boundary (y = 2.5)


def test_timeout_truncates_without_bonus_or_penalty(small_kwargs):
    env = NavigationEnv(**{**small_kwargs, "max_steps": 6})
    env.reset(seed=0)
    for _ in range(6):
        _, r, term, trunc, info = env.step([0.0, 0.0])
    assert trunc and not term and info["outcome"] == "timeout"
    assert info["reward_terms"]["terminal"] == 0.0 and info["reward_terms"]["collision"] == 0.0
    # Standing still: no goal progress, no energy, so the survival floor is the reward.
    assert r == pytest.approx(0.01)
    assert info["episode"]["returns"][0] == pytest.approx(6 * 0.01)
