"""``ipgsim/Navigation-v0`` is a conforming Gymnasium environment: Gymnasium's own checker
passes (flat and dict observations, normalised actions, rgb_array rendering), the
vector entry point is the batched environment, and spaces say what the environment
returns."""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import ipgsim  # noqa: F401  (registers ipgsim/Navigation-v0)
from ipgsim.envs import ENV_ID, NavigationEnv, NavigationVectorEnv


@pytest.fixture(autouse=True)
def _quiet_checker_warnings():
    # The checker warns about unbounded Box observations and unnormalised action
    # ranges: advice, not failures.
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        yield


def test_registered():
    assert ENV_ID == "ipgsim/Navigation-v0"
    assert ENV_ID in gym.registry
    spec = gym.registry[ENV_ID]
    assert spec.vector_entry_point == "ipgsim.envs.vector:NavigationVectorEnv"


@pytest.mark.parametrize(
    "extra",
    [
        {"observation": "flat"},
        {"observation": "dict"},
        {"normalize_actions": True},
        {"observation": "dict", "normalize_actions": True, "frame": "ego"},
        {"render_mode": "rgb_array"},
    ],
    ids=["flat", "dict", "normalized", "dict-normalized-ego", "rgb_array"],
)
def test_gymnasium_check_env(small_kwargs, extra):
    env = gym.make(ENV_ID, **small_kwargs, **extra)
    assert isinstance(env.unwrapped, NavigationEnv)
    # Raises on any violation (including reused observation buffers in gymnasium 1.x).
    check_env(env.unwrapped)
    env.close()


def test_check_env_with_an_orca_agent():
    env = gym.make(ENV_ID, scene="hallway_standard", others=["orca"], max_steps=40)
    check_env(env.unwrapped)


def test_make_vec_vector_entry_point_is_the_batched_env(small_kwargs):
    venv = gym.make_vec(ENV_ID, num_envs=4, vectorization_mode="vector_entry_point", **small_kwargs)
    assert isinstance(venv.unwrapped, NavigationVectorEnv)
    assert venv.num_envs == 4
    single = NavigationEnv(**small_kwargs)
    assert venv.single_observation_space == single.observation_space
    assert venv.single_action_space == single.action_space
    obs, info = venv.reset(seed=0)
    assert obs.shape == (4, *single.observation_space.shape)
    assert obs.dtype == np.float32
    assert venv.observation_space.contains(obs)
    obs, rew, term, trunc, info = venv.step(venv.action_space.sample())
    assert obs.shape == (4, *single.observation_space.shape)
    assert rew.shape == term.shape == trunc.shape == (4,)
    assert term.dtype == trunc.dtype == np.bool_
    venv.close()


def test_spaces_describe_observations_and_actions(small_kwargs):
    env = NavigationEnv(**small_kwargs)
    core = env._core
    # One learner and one other agent in a two-obstacle hallway: ego 7, one agent slot of
    # 13 features and its mask, the boundary's 4 and 2 obstacles x 4.
    assert env.observation_space.shape == (7 + 13 + 1 + 4 + 2 * 4,)
    assert env.observation_space.dtype == np.float32
    low, high = env.action_space.low, env.action_space.high
    limits = ipgsim.Scene.load("hallway_wide").sample(0, mix=["external", "blind"]).agents[0]["limits"]
    np.testing.assert_allclose(high, [limits["a_max"], limits["w_max"]], rtol=1e-6)
    np.testing.assert_allclose(low, -high)
    assert core.dynamics == "unicycle"
    obs, _ = env.reset(seed=1)
    assert env.observation_space.contains(obs)
    for _ in range(10):
        obs, r, term, trunc, info = env.step(env.action_space.sample())
        assert env.observation_space.contains(obs)
        assert isinstance(r, float) and isinstance(term, bool) and isinstance(trunc, bool)
        if term or trunc:
            break


def test_normalized_action_space_is_unit_box(small_kwargs):
    env = NavigationEnv(normalize_actions=True, **small_kwargs)
    np.testing.assert_array_equal(env.action_space.low, [-1.0, -1.0])
    np.testing.assert_array_equal(env.action_space.high, [1.0, 1.0])


def test_normalized_actions_scale_to_the_limits(small_kwargs):
    """An action ``u`` in ``[-1, 1]`` is ``u * limit`` in physical units; beyond 1 it is
    clamped, as a physical action beyond the limit is."""
    phys = NavigationEnv(**small_kwargs)
    norm = NavigationEnv(normalize_actions=True, **small_kwargs)
    hi = phys.action_space.high.astype(np.float64)
    a_max = float(phys._core.action_bounds[1][0])
    w_max = float(phys._core.action_bounds[1][1])
    o1, _ = phys.reset(seed=7)
    o2, _ = norm.reset(seed=7)
    np.testing.assert_array_equal(o1, o2)
    rng = np.random.default_rng(0)
    for _ in range(15):
        u = rng.uniform(-1.5, 1.5, size=2)
        o1, r1, t1, tr1, _ = phys.step(np.clip(u, -1, 1) * [a_max, w_max])
        o2, r2, t2, tr2, _ = norm.step(u)
        np.testing.assert_array_equal(o1, o2)
        assert (r1, t1, tr1) == (r2, t2, tr2)
        if t1 or tr1:
            break
    assert hi[0] == pytest.approx(a_max)


def test_dict_observation_is_the_flat_row_split(small_kwargs):
    flat = NavigationEnv(observation="flat", **small_kwargs)
    dct = NavigationEnv(observation="dict", **small_kwargs)
    layout = flat._core.layout
    assert [name for name, _, _ in layout][:3] == ["ego", "agents", "agents_mask"]
    assert set(dct.observation_space.spaces) == {name for name, _, _ in layout}
    of, _ = flat.reset(seed=4)
    od, _ = dct.reset(seed=4)
    rng = np.random.default_rng(1)
    for step in range(12):
        for name, off, shape in layout:
            n = int(np.prod(shape))
            np.testing.assert_array_equal(od[name], of[off : off + n].reshape(shape))
            assert od[name].dtype == np.float32
        assert dct.observation_space.contains(od)
        a = rng.uniform(-1, 1, size=2)
        of, *_ = flat.step(a)
        od, *_ = dct.step(a)


def test_observation_ego_features(small_kwargs):
    """The ego part: goal offset, heading difference with its cosine and sine, speed and
    distance to the goal, as the episode's state says."""
    env = NavigationEnv(**small_kwargs)
    obs, _ = env.reset(seed=2)
    for _ in range(5):
        obs, *_ = env.step([0.5, 0.2])
    ep = env.episode()
    x, y, theta, v = ep["states"][0]
    gx, gy = ep["goals"][0]
    ego = obs[:7].astype(np.float64)
    np.testing.assert_allclose(ego[:2], [gx - x, gy - y], rtol=1e-5, atol=1e-5)
    np.testing.assert_allclose([np.cos(ego[2]), np.sin(ego[2])], ego[3:5], atol=1e-5)
    assert ego[5] == pytest.approx(v, abs=1e-5)
    assert ego[6] == pytest.approx(np.hypot(gx - x, gy - y), rel=1e-5)


def test_reset_info_and_seed_contract(small_kwargs):
    env = NavigationEnv(**small_kwargs)
    obs, info = env.reset(seed=11)
    assert info["episode_seed"] == 11
    assert env.episode()["seed"] == 11
    # Unseeded resets draw fresh episodes from a stream; their seeds are reported.
    _, info2 = env.reset()
    assert isinstance(info2["episode_seed"], int) and info2["episode_seed"] != 11


def test_episode_end_requires_reset(small_kwargs):
    env = NavigationEnv(**{**small_kwargs, "max_steps": 5})
    env.reset(seed=0)
    for k in range(5):
        _, _, term, trunc, info = env.step([0.0, 0.0])
    assert trunc and not term
    assert info["outcome"] == "timeout" and info["is_success"] is False
    assert info["episode"]["steps"] == 5
    with pytest.raises(gym.error.ResetNeeded):
        env.step([0.0, 0.0])
    env.reset()
    env.step([0.0, 0.0])


def test_max_steps_truncates_at_that_step(small_kwargs):
    env = NavigationEnv(**{**small_kwargs, "max_steps": 17})
    assert env.max_steps == 17
    assert env.dt == pytest.approx(0.1)
    env.reset(seed=3)
    steps = 0
    while True:
        steps += 1
        _, _, term, trunc, _ = env.step([0.0, 0.0])
        if term or trunc:
            break
    assert steps == 17 and trunc


def test_sample_false_runs_the_scene_as_it_is(tmp_path):
    """``sample=False``: every episode is the scene's own, its external agent the learner."""
    from pathlib import Path

    src = Path(__file__).resolve().parents[2] / "scenarios" / "hallway_wide.yaml"
    text = src.read_text()
    old = "    profile: blind\n    start: {position: [-5.5"
    assert old in text
    p = tmp_path / "with_external.yaml"
    p.write_text(text.replace(old, "    profile: external\n    start: {position: [-5.5", 1))
    env = NavigationEnv(scene=str(p), sample=False, max_steps=20)
    o1, _ = env.reset(seed=3)
    ep = env.episode()
    assert ep["planners"] == ["external", "blind"] and ep["learners"] == [0]
    np.testing.assert_array_equal(ep["states"][0], [-5.5, 0.0, 0.0, 0.0])
    o2, _ = env.reset(seed=4)
    np.testing.assert_array_equal(o1, o2)  # the same configuration whatever the seed
    check_env(env)


def test_sample_false_needs_an_external_agent():
    with pytest.raises(ipgsim.SceneError, match="external"):
        NavigationEnv(scene="hallway_wide", sample=False)


def test_make_vec_arguments_reach_the_vector_env(small_kwargs):
    kw = {k: v for k, v in small_kwargs.items() if k != "max_steps"}
    venv = gym.make_vec(
        ENV_ID,
        num_envs=2,
        vectorization_mode="vector_entry_point",
        max_episode_steps=5,
        autoreset_mode=gym.vector.AutoresetMode.SAME_STEP,
        **kw,
    )
    assert venv.unwrapped.metadata["autoreset_mode"] == gym.vector.AutoresetMode.SAME_STEP
    venv.reset(seed=0)
    for _ in range(5):
        _, _, term, trunc, info = venv.step(np.zeros((2, 2)))
    # max_episode_steps is the environments' own step limit: the episode ends in Rust,
    # with its outcome.
    assert trunc.all() and not term.any()
    assert list(info["outcome"]) == ["timeout", "timeout"]
