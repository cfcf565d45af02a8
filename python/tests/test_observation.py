"""What a learner observes (the paper's Appendix C): its own features, the agents it
perceives (nearest first, masked slots), the boundary and obstacle offsets, in the world
or in its heading frame; ``max_agents``, ``boundary`` and ``obstacles`` shape it."""

from __future__ import annotations

import numpy as np
import pytest

import ipgsim
from ipgsim.envs import NavigationEnv


def _parts(env, obs):
    out = {}
    for name, off, shape in env._core.layout:
        n = int(np.prod(shape))
        out[name] = obs[off : off + n].reshape(shape).astype(np.float64)
    return out


def _until_seen(env, action=(0.6, 0.0), limit=40):
    """Steps until the learner perceives the other agent; returns that observation."""
    for _ in range(limit):
        obs, _, term, trunc, _ = env.step(list(action))
        assert not (term or trunc)
        if _parts(env, obs)["agents_mask"][0] == 1.0:
            return obs
    pytest.fail("the learner never perceived the other agent")


def test_layout_parts_and_sizes():
    env = NavigationEnv(scene="hallway_wide", others=["blind", "blind"], max_steps=30)
    names = [(n, s) for n, _, s in env._core.layout]
    assert names == [
        ("ego", [7]),
        ("agents", [2, 13]),
        ("agents_mask", [2]),
        ("boundary", [4]),
        ("obstacles", [2, 4]),
    ]
    offsets = [off for _, off, _ in env._core.layout]
    assert offsets == [0, 7, 33, 35, 39]
    assert env._core.obs_dim == 47


@pytest.mark.parametrize(
    "kw,dim,names",
    [
        ({"max_agents": 3}, 7 + 39 + 3 + 4 + 8, ["ego", "agents", "agents_mask", "boundary", "obstacles"]),
        ({"boundary": False}, 7 + 13 + 1 + 8, ["ego", "agents", "agents_mask", "obstacles"]),
        ({"obstacles": False}, 7 + 13 + 1 + 4, ["ego", "agents", "agents_mask", "boundary"]),
        ({"max_agents": 0, "boundary": False, "obstacles": False}, 7, ["ego", "agents", "agents_mask"]),
    ],
)
def test_options_shape_the_observation(kw, dim, names):
    env = NavigationEnv(scene="hallway_wide", others=["blind"], max_steps=30, **kw)
    assert env.observation_space.shape == (dim,)
    assert [n for n, _, _ in env._core.layout] == names
    obs, _ = env.reset(seed=0)
    assert obs.shape == (dim,)
    d = NavigationEnv(scene="hallway_wide", others=["blind"], max_steps=30, observation="dict", **kw)
    assert sorted(d.observation_space.spaces) == sorted(names)


def test_perceived_agent_features_and_mask(small_kwargs):
    env = NavigationEnv(**small_kwargs)
    env.reset(seed=0)
    obs = _until_seen(env)
    p = _parts(env, obs)
    ep = env.episode()
    me, other = ep["states"][0], ep["states"][1]
    a = p["agents"][0]
    np.testing.assert_allclose(a[:2], other[:2] - me[:2], atol=1e-5)
    dth = np.arctan2(np.sin(other[2] - me[2]), np.cos(other[2] - me[2]))
    assert a[2] == pytest.approx(dth, abs=1e-5)
    np.testing.assert_allclose(a[3:5], [np.cos(a[2]), np.sin(a[2])], atol=1e-5)
    assert a[5] == pytest.approx(other[3], abs=1e-5)
    assert a[11] == 0.0  # goals are at rest


def test_unperceived_slots_are_zero_with_mask_zero():
    env = NavigationEnv(scene="hallway_wide", others=["blind"], max_steps=30, max_agents=3)
    env.reset(seed=0)
    obs = _until_seen(env)
    p = _parts(env, obs)
    np.testing.assert_array_equal(p["agents_mask"], [1.0, 0.0, 0.0])
    assert np.any(p["agents"][0] != 0.0)
    np.testing.assert_array_equal(p["agents"][1:], 0.0)


def test_boundary_and_obstacle_offsets(small_kwargs):
    env = NavigationEnv(**small_kwargs)
    obs, _ = env.reset(seed=3)
    for _ in range(5):
        obs, *_ = env.step([0.5, 0.3])
    p = _parts(env, obs)
    x, y = env.episode()["states"][0][:2]
    xmin, ymin, xmax, ymax = ipgsim.Scene.load("hallway_wide").boundary
    np.testing.assert_allclose(p["boundary"], [x - xmin, x - xmax, y - ymin, y - ymax], atol=1e-5)
    # wall_north: centre (0, 1.85), size (2, 1.3): right, left, top, bottom edges.
    right, left, top, bottom = 1.0, -1.0, 1.85 + 0.65, 1.85 - 0.65
    np.testing.assert_allclose(p["obstacles"][0], [x - right, x - left, y - top, y - bottom], atol=1e-5)


def test_ego_frame_rotates_offsets_into_the_heading():
    kw = dict(scene="hallway_wide", others=["blind"], max_steps=30)
    world = NavigationEnv(frame="world", **kw)
    ego = NavigationEnv(frame="ego", **kw)
    world.reset(seed=0)
    ego.reset(seed=0)
    for _ in range(6):
        ow, *_ = world.step([0.6, 0.4])  # turn so that the heading is not along an axis
        oe, *_ = ego.step([0.6, 0.4])
    ow = _until_seen(world, action=(0.3, 0.0))
    # Same actions as the world-frame env got in _until_seen.
    while True:
        oe, *_ = ego.step([0.3, 0.0])
        if ego.episode()["steps"] == world.episode()["steps"]:
            break
    theta = world.episode()["states"][0][2]
    assert abs(np.sin(theta)) > 0.1
    c, s = np.cos(theta), np.sin(theta)
    rot = np.array([[c, s], [-s, c]])
    pw, pe = _parts(world, ow), _parts(ego, oe)
    np.testing.assert_allclose(pe["ego"][:2], rot @ pw["ego"][:2], atol=1e-4)
    np.testing.assert_allclose(pe["ego"][2:], pw["ego"][2:], atol=1e-6)
    np.testing.assert_allclose(pe["agents"][0][:2], rot @ pw["agents"][0][:2], atol=1e-4)
    np.testing.assert_allclose(pe["agents"][0][6:8], rot @ pw["agents"][0][6:8], atol=1e-4)
    # Boundary and obstacle offsets stay along the world axes.
    np.testing.assert_array_equal(pe["boundary"], pw["boundary"])
    np.testing.assert_array_equal(pe["obstacles"], pw["obstacles"])


def test_a_simulation_observes_as_the_environment_does():
    """``Simulation.observation`` encodes what the environment's learner observes."""
    import gymnasium as gym

    env = gym.make("ipgsim/Navigation-v0", scene="t_intersection", others=["blind", "blind"])
    obs, _ = env.reset(seed=11)
    scene = ipgsim.Scene.load("t_intersection").sample(11, mix=["external", "blind", "blind"], agents=3)
    sim = scene.simulation()
    np.testing.assert_array_equal(sim.observation(0), obs)
    for _ in range(5):
        obs, *_ = env.step(np.array([0.5, 0.1], dtype=np.float32))
        sim.set_control(0, 0.5, np.float32(0.1).item())
        sim.step()
    np.testing.assert_array_equal(sim.observation(0), obs)
    ego = sim.observation(0, frame="ego", max_agents=1, obstacles=False)
    assert ego.shape == (7 + 13 + 1 + 4,)
    with pytest.raises(ValueError, match="frame"):
        sim.observation(0, frame="sideways")
