"""``ipgsim.envs.sb3.NavigationSB3VecEnv`` follows Stable-Baselines3's conventions
(same-step autoreset, ``terminal_observation``, ``TimeLimit.truncated``, ``episode``) on
the same environments as ``NavigationVectorEnv``. Skipped without stable-baselines3."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from gymnasium.vector import AutoresetMode  # noqa: E402

from ipgsim.envs import NavigationVectorEnv  # noqa: E402
from ipgsim.envs.sb3 import NavigationSB3VecEnv  # noqa: E402

N = 3


def test_sb3_matches_same_step_vector_env(small_kwargs):
    kw = {**small_kwargs, "max_steps": 15}
    sb3 = NavigationSB3VecEnv(N, **kw)
    ref = NavigationVectorEnv(N, autoreset_mode=AutoresetMode.SAME_STEP, **kw)
    assert sb3.observation_space == ref.single_observation_space
    assert sb3.action_space == ref.single_action_space
    assert sb3.seed(40) == [40, 41, 42]
    obs = sb3.reset()
    robs, _ = ref.reset(seed=40)
    np.testing.assert_array_equal(obs, robs)
    rng = np.random.default_rng(0)
    returns = np.zeros(N)
    lengths = np.zeros(N, dtype=int)
    ends = 0
    for _ in range(40):
        a = rng.uniform(-1, 1, size=(N, 2)).astype(np.float32)
        obs, rew, dones, infos = sb3.step(a)
        robs, rrew, rterm, rtrunc, rinfo = ref.step(a)
        np.testing.assert_array_equal(obs, robs)
        np.testing.assert_array_equal(rew, rrew.astype(np.float32))
        np.testing.assert_array_equal(dones, rterm | rtrunc)
        returns += rrew
        lengths += 1
        for i in range(N):
            if dones[i]:
                ends += 1
                info = infos[i]
                np.testing.assert_array_equal(info["terminal_observation"], rinfo["final_obs"][i])
                assert info["TimeLimit.truncated"] == bool(rtrunc[i] and not rterm[i])
                assert info["outcome"] == rinfo["outcome"][i]
                assert info["is_success"] == (info["outcome"] == "reached")
                assert info["episode"]["l"] == lengths[i]
                assert info["episode"]["r"] == pytest.approx(returns[i])
                returns[i] = 0.0
                lengths[i] = 0
            else:
                assert infos[i] == {}
    assert ends >= N


def test_sb3_seed_reproduces_a_run(small_kwargs):
    def run():
        env = NavigationSB3VecEnv(2, **small_kwargs)
        env.seed(3)
        rows = [env.reset()]
        for _ in range(10):
            rows.append(env.step(np.full((2, 2), 0.5, dtype=np.float32))[0])
        return np.stack(rows)

    np.testing.assert_array_equal(run(), run())


def test_sb3_images_and_attributes(small_kwargs):
    env = NavigationSB3VecEnv(2, render_size=(120, 80), **small_kwargs)
    env.reset()
    images = env.get_images()
    assert len(images) == 2 and images[0].shape == (80, 120, 3)
    assert env.get_attr("render_mode") == ["rgb_array", "rgb_array"]
    assert env.env_is_wrapped(object) == [False, False]
    assert len(env.env_method("episode")) == 2
    with pytest.raises(AttributeError):
        env.get_attr("nothing")
