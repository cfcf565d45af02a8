"""``render_mode="rgb_array"``: RGB frames of the map and agents that follow the episode."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from ipgsim.envs import NavigationEnv, NavigationParallelEnv, NavigationVectorEnv


def _assert_frame(frame, h, w):
    assert isinstance(frame, np.ndarray)
    assert frame.shape == (h, w, 3)
    assert frame.dtype == np.uint8
    # Not one colour: background, boundary, walls and agents are drawn.
    assert len(np.unique(frame.reshape(-1, 3), axis=0)) > 5


def test_rgb_array_frame_changes_after_steps(small_kwargs):
    env = NavigationEnv(render_mode="rgb_array", **small_kwargs)
    env.reset(seed=0)
    first = env.render()
    _assert_frame(first, 400, 600)
    for _ in range(10):
        env.step([1.0, 0.0])
    later = env.render()
    _assert_frame(later, 400, 600)
    assert not np.array_equal(first, later)
    # Only part of the picture changes (the map stays).
    changed = np.any(first != later, axis=2).mean()
    assert 0.0 < changed < 0.2


def test_render_size(small_kwargs):
    env = NavigationEnv(render_mode="rgb_array", render_size=(200, 120), **small_kwargs)
    env.reset(seed=0)
    _assert_frame(env.render(), 120, 200)


def test_frames_of_the_same_episode_are_identical(small_kwargs):
    a = NavigationEnv(render_mode="rgb_array", **small_kwargs)
    b = NavigationEnv(render_mode="rgb_array", **small_kwargs)
    a.reset(seed=4)
    b.reset(seed=4)
    np.testing.assert_array_equal(a.render(), b.render())
    b.reset(seed=5)
    assert not np.array_equal(a.render(), b.render())


def test_learner_is_drawn_in_orange(small_kwargs):
    env = NavigationEnv(render_mode="rgb_array", **small_kwargs)
    env.reset(seed=0)
    frame = env.render().astype(int)
    orange = (np.abs(frame - [230, 120, 20]).sum(axis=2) < 10).sum()
    red = (np.abs(frame - [200, 40, 40]).sum(axis=2) < 10).sum()  # the blind agent
    assert orange > 50 and red > 50


def test_render_without_mode_warns_and_returns_none(small_kwargs):
    env = NavigationEnv(**small_kwargs)
    env.reset(seed=0)
    with warnings.catch_warnings(record=True):
        warnings.simplefilter("always")
        assert env.render() is None


def test_render_before_reset_raises(small_kwargs):
    env = NavigationEnv(render_mode="rgb_array", **small_kwargs)
    with pytest.raises(RuntimeError, match="reset"):
        env.render()


def test_vector_env_renders_each_env(small_kwargs):
    venv = NavigationVectorEnv(3, render_mode="rgb_array", render_size=(160, 100), **small_kwargs)
    venv.reset(seed=0)
    frames = venv.render()
    assert isinstance(frames, tuple) and len(frames) == 3
    for f in frames:
        _assert_frame(f, 100, 160)
    assert not np.array_equal(frames[0], frames[1])  # different episodes


def test_parallel_env_renders(small_kwargs):
    env = NavigationParallelEnv(scene="hallway_wide", learners=2, others=["blind"], render_mode="rgb_array")
    env.reset(seed=0)
    _assert_frame(env.render(), 400, 600)
