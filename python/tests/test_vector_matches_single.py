"""``NavigationVectorEnv`` reset with seed ``s`` is ``N`` single ``NavigationEnv``s reset
with seeds ``s + i`` and stepped one by one with the same actions, bit for bit, through
episode ends and automatic resets (Gymnasium's NEXT_STEP and SAME_STEP conventions)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

from ipgsim.envs import NavigationEnv, NavigationVectorEnv

N = 4
STEPS = 100


def _equal_obs(a, b, kind):
    if kind == "flat":
        return np.array_equal(a, b)
    return set(a) == set(b) and all(np.array_equal(a[k], b[k]) for k in a)


def _row(vobs, i, kind):
    return vobs[i] if kind == "flat" else {k: v[i] for k, v in vobs.items()}


@pytest.mark.parametrize("kind", ["flat", "dict"])
def test_next_step_autoreset_matches_single_envs(small_kwargs, kind):
    kw = {**small_kwargs, "max_steps": 25, "observation": kind}
    venv = NavigationVectorEnv(N, **kw)
    assert venv.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    envs = [NavigationEnv(**kw) for _ in range(N)]
    vobs, vinfo = venv.reset(seed=100)
    np.testing.assert_array_equal(vinfo["episode_seed"], [100 + i for i in range(N)])
    for i, e in enumerate(envs):
        o, info = e.reset(seed=100 + i)
        assert info["episode_seed"] == 100 + i
        assert _equal_obs(o, _row(vobs, i, kind), kind)
    rng = np.random.default_rng(5)
    pending = [False] * N
    ends = autoresets = 0
    outcomes = set()
    for step in range(STEPS):
        actions = rng.uniform(-1.0, 1.0, size=(N, 2)) * [1.0, 1.5]
        vobs, vrew, vterm, vtrunc, vinfo = venv.step(actions)
        for i, e in enumerate(envs):
            if pending[i]:
                # NEXT_STEP: this step only starts the next episode; its action is ignored.
                o, info = e.reset()
                r, term, trunc = 0.0, False, False
                pending[i] = False
                autoresets += 1
            else:
                o, r, term, trunc, info = e.step(actions[i])
                if term or trunc:
                    pending[i] = True
                    ends += 1
                    outcomes.add(info["outcome"])
                    # The ending step's episode facts are in the vector infos too.
                    assert vinfo["_outcome"][i]
                    assert vinfo["outcome"][i] == info["outcome"]
                    assert vinfo["is_success"][i] == info["is_success"]
                    # Gymnasium batches dict infos key by key.
                    assert vinfo["episode"]["_seed"][i]
                    assert vinfo["episode"]["seed"][i] == info["episode"]["seed"]
                    assert vinfo["episode"]["steps"][i] == info["episode"]["steps"]
                    assert list(vinfo["episode"]["returns"][i]) == info["episode"]["returns"]
                else:
                    assert "_outcome" not in vinfo or not vinfo["_outcome"][i]
                assert vinfo["distance"][i] == info["distance"]
                for name, value in info["reward_terms"].items():
                    assert vinfo["reward_terms"][name][i] == value
            assert _equal_obs(o, _row(vobs, i, kind), kind), f"obs differ at step {step}, env {i}"
            assert vrew[i] == r, f"reward differs at step {step}, env {i}"
            assert vterm[i] == term and vtrunc[i] == trunc, f"flags differ at step {step}, env {i}"
    # Enough steps that every environment ended and was reset more than once.
    assert ends >= 2 * N
    assert autoresets >= 2 * N
    assert "timeout" in outcomes


@pytest.mark.parametrize("kind", ["flat", "dict"])
def test_same_step_autoreset_final_obs(small_kwargs, kind):
    kw = {**small_kwargs, "max_steps": 20, "observation": kind}
    venv = NavigationVectorEnv(N, autoreset_mode=AutoresetMode.SAME_STEP, **kw)
    envs = [NavigationEnv(**kw) for _ in range(N)]
    venv.reset(seed=7)
    for i, e in enumerate(envs):
        e.reset(seed=7 + i)
    rng = np.random.default_rng(9)
    ends = 0
    for step in range(60):
        actions = rng.uniform(-1.0, 1.0, size=(N, 2))
        vobs, vrew, vterm, vtrunc, vinfo = venv.step(actions)
        for i, e in enumerate(envs):
            o, r, term, trunc, info = e.step(actions[i])
            if term or trunc:
                ends += 1
                # SAME_STEP: the returned observation is already the next episode's first;
                # the last one of the ended episode is in infos["final_obs"].
                assert vinfo["_final_obs"][i]
                assert _equal_obs(vinfo["final_obs"][i], o, kind)
                assert vinfo["outcome"][i] == info["outcome"]
                o, _ = e.reset()
            elif "_final_obs" in vinfo:
                assert not vinfo["_final_obs"][i]
                assert vinfo["final_obs"][i] is None
            assert _equal_obs(o, _row(vobs, i, kind), kind), f"obs differ at step {step}, env {i}"
            assert vrew[i] == r and vterm[i] == term and vtrunc[i] == trunc
    assert ends >= 2 * N


def test_disabled_autoreset_refuses_to_step_an_ended_env(small_kwargs):
    venv = NavigationVectorEnv(2, autoreset_mode=AutoresetMode.DISABLED, **{**small_kwargs, "max_steps": 4})
    venv.reset(seed=0)
    for _ in range(4):
        _, _, term, trunc, _ = venv.step(np.zeros((2, 2)))
    assert trunc.all()
    with pytest.raises(RuntimeError, match="reset"):
        venv.step(np.zeros((2, 2)))
    venv.reset()
    venv.step(np.zeros((2, 2)))


def test_disabled_autoreset_failed_step_moves_nothing(small_kwargs):
    venv = NavigationVectorEnv(
        2, autoreset_mode=AutoresetMode.DISABLED, threads=1, **{**small_kwargs, "max_steps": 4}
    )
    venv.reset(seed=0)
    for _ in range(4):
        venv.step(np.zeros((2, 2)))
    venv.reset(options={"reset_mask": np.array([True, False])})
    assert venv.episode(0)["steps"] == 0
    with pytest.raises(RuntimeError):
        venv.step(np.ones((2, 2)))
    # The step was refused, so environment 0 must not have moved.
    assert venv.episode(0)["steps"] == 0


def test_reset_mask_resets_only_masked_envs(small_kwargs):
    venv = NavigationVectorEnv(3, **small_kwargs)
    obs0, _ = venv.reset(seed=20)
    for _ in range(5):
        obs, *_ = venv.step(np.full((3, 2), 0.5))
    before = obs.copy()
    steps_before = [venv.episode(i)["steps"] for i in range(3)]
    obs2, info = venv.reset(options={"reset_mask": np.array([False, True, False])})
    np.testing.assert_array_equal(info["_episode_seed"], [False, True, False])
    assert [venv.episode(i)["steps"] for i in range(3)] == [steps_before[0], 0, steps_before[2]]
    np.testing.assert_array_equal(obs2[0], before[0])
    np.testing.assert_array_equal(obs2[2], before[2])
    # Environment 1's new episode continues its seeded stream, as a single env does.
    single = NavigationEnv(**small_kwargs)
    single.reset(seed=21)
    o, _ = single.reset()
    np.testing.assert_array_equal(obs2[1], o)


def test_reset_with_a_list_of_seeds(small_kwargs):
    venv = NavigationVectorEnv(2, **small_kwargs)
    obs, info = venv.reset(seed=[5, 9])
    np.testing.assert_array_equal(info["episode_seed"], [5, 9])
    single = NavigationEnv(**small_kwargs)
    np.testing.assert_array_equal(obs[1], single.reset(seed=9)[0])


def test_copy_false_returns_the_internal_buffer(small_kwargs):
    venv = NavigationVectorEnv(2, copy=False, **small_kwargs)
    obs, _ = venv.reset(seed=0)
    first = obs.copy()
    obs_after, *_ = venv.step(np.full((2, 2), 1.0))
    # The buffer is overwritten in place by the next step.
    assert np.shares_memory(obs, obs_after)
    assert not np.array_equal(obs, first)
    venv2 = NavigationVectorEnv(2, copy=True, **small_kwargs)
    o1, _ = venv2.reset(seed=0)
    o2, *_ = venv2.step(np.full((2, 2), 1.0))
    assert not np.shares_memory(o1, o2)
    np.testing.assert_array_equal(o1, first)


def test_autoreset_step_info_distance_is_not_a_fake_zero(small_kwargs):
    venv = NavigationVectorEnv(2, **{**small_kwargs, "max_steps": 3})
    venv.reset(seed=0)
    for _ in range(3):
        venv.step(np.zeros((2, 2)))
    obs, rew, term, trunc, info = venv.step(np.zeros((2, 2)))  # the autoreset step
    assert rew.tolist() == [0.0, 0.0] and not term.any() and not trunc.any()
    for i in range(2):
        assert (not info["_distance"][i]) or info["distance"][i] == pytest.approx(obs[i][6], rel=1e-6)
