"""Bad input raises a clear exception of the documented type, and a refused step changes
nothing."""

from __future__ import annotations

import pickle
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import ipgsim
from ipgsim import _ipgsim
from ipgsim.envs import NavigationEnv, NavigationParallelEnv, NavigationVectorEnv

REPO_SCENES = Path(__file__).resolve().parents[2] / "scenarios"


def test_scene_error_is_a_value_error():
    assert issubclass(ipgsim.SceneError, ValueError)
    assert issubclass(ipgsim.EvalError, RuntimeError)


# --- scenes and profiles -------------------------------------------------------------


def test_unknown_scene_raises_scene_error_listing_builtins():
    with pytest.raises(ipgsim.SceneError, match="no_such_scene") as e:
        ipgsim.Scene.load("no_such_scene")
    assert "hallway_wide" in str(e.value)  # the built-in scenes are listed


def test_unknown_scene_in_env_raises_scene_error():
    with pytest.raises(ipgsim.SceneError, match="no_such_scene"):
        NavigationEnv(scene="no_such_scene", others=["blind"])
    with pytest.raises(ipgsim.SceneError, match="no_such_scene"):
        NavigationVectorEnv(2, scene="no_such_scene", others=["blind"])
    with pytest.raises(ipgsim.SceneError, match="no_such_scene"):
        NavigationParallelEnv(scene="no_such_scene", others=["blind"])


def test_unknown_profile_in_others_raises_scene_error_naming_it():
    with pytest.raises(ipgsim.SceneError, match="nosuchprofile") as e:
        NavigationEnv(scene="hallway_wide", others=["blind", "nosuchprofile"])
    assert "blind" in str(e.value)  # the built-in profiles are offered


def test_unknown_profile_in_sample_raises_scene_error():
    with pytest.raises(ipgsim.SceneError, match="nope"):
        ipgsim.sample("hallway_standard", 0, mix=["nope"])
    with pytest.raises(ipgsim.SceneError, match="nope"):
        ipgsim.Scene.load("hallway_standard").sample(0, mix=["nope"])


def test_learner_profile_must_be_external():
    with pytest.raises(ipgsim.SceneError, match="external"):
        NavigationEnv(scene="hallway_wide", others=["blind"], learner="blind")


def test_unknown_ablation_raises_scene_error_naming_it():
    with pytest.raises(ipgsim.SceneError, match="no_such_strategy"):
        NavigationEnv(scene="hallway_wide", others=["ipg"], ablate=["no_such_strategy"])


def _write_with_mistake(tmp_path: Path, old: str, new: str, name: str) -> Path:
    text = (REPO_SCENES / "hallway_wide.yaml").read_text()
    assert old in text
    p = tmp_path / name
    p.write_text(text.replace(old, new, 1))
    return p


def _line_col_of(path: Path, needle: str) -> tuple:
    for n, line in enumerate(path.read_text().splitlines(), start=1):
        if needle in line:
            return n, line.index(needle) + 1
    raise AssertionError(needle)


def test_misspelled_scene_field_is_located(tmp_path):
    p = _write_with_mistake(tmp_path, "max_steps: 400", "max_stepz: 400", "typo_scene.yaml")
    line, col = _line_col_of(p, "max_stepz")
    with pytest.raises(ipgsim.SceneError) as e:
        ipgsim.Scene.load(str(p))
    msg = str(e.value)
    assert f"typo_scene.yaml:{line}:{col}" in msg
    assert "max_stepz" in msg and "max_steps" in msg  # the field and what is allowed


def test_bad_value_in_scene_is_located(tmp_path):
    p = _write_with_mistake(
        tmp_path, "start: {position: [-5.5, 0.0]}", "start: {position: [-5.5, fast]}", "bad_value.yaml"
    )
    line, _ = _line_col_of(p, "fast")
    with pytest.raises(ipgsim.SceneError) as e:
        ipgsim.Scene.load(str(p))
    msg = str(e.value)
    assert f"bad_value.yaml:{line}:" in msg
    assert "agents[0]" in msg


def test_mistake_in_scene_file_reaches_the_env(tmp_path):
    p = _write_with_mistake(tmp_path, "max_steps: 400", "max_stepz: 400", "env_scene.yaml")
    line, col = _line_col_of(p, "max_stepz")
    with pytest.raises(ipgsim.SceneError, match=rf"env_scene\.yaml:{line}:{col}"):
        NavigationEnv(scene=str(p), others=["blind"])


def test_from_yaml_names_its_origin():
    text = (REPO_SCENES / "hallway_wide.yaml").read_text().replace("dt: 0.1", "dtt: 0.1")
    with pytest.raises(ipgsim.SceneError, match=r"mine\.yaml:\d+:\d+: dtt"):
        ipgsim.Scene.from_yaml(text, origin="mine.yaml")


# --- environment configuration -------------------------------------------------------


def test_bad_reward_field_name_raises_value_error_naming_it():
    with pytest.raises(ValueError, match="goal_wieght") as e:
        NavigationEnv(scene="hallway_wide", others=["blind"], reward={"goal_wieght": 1.0})
    assert "goal_weight" in str(e.value)  # what is allowed


def test_nan_reward_parameter_names_it():
    with pytest.raises(ValueError, match="goal_weight"):
        NavigationEnv(scene="hallway_wide", others=["blind"], reward={"goal_weight": float("nan")})


def test_wrongly_typed_reward_parameter_names_it():
    with pytest.raises(ValueError, match="goal_weight"):
        NavigationEnv(scene="hallway_wide", others=["blind"], reward={"goal_weight": "1"})


def test_bad_options_raise_value_error():
    with pytest.raises(ValueError, match="frame"):
        NavigationEnv(scene="hallway_wide", others=["blind"], frame="sideways")
    with pytest.raises(ValueError, match="observation"):
        NavigationEnv(scene="hallway_wide", others=["blind"], observation="pixels")
    with pytest.raises(ValueError, match="render_mode"):
        NavigationEnv(scene="hallway_wide", others=["blind"], render_mode="ascii")
    with pytest.raises(ValueError, match="one learner"):
        NavigationEnv(scene="hallway_wide", others=["blind"], learners=2)
    with pytest.raises(ValueError, match="num_envs"):
        NavigationVectorEnv(0, scene="hallway_wide", others=["blind"])
    with pytest.raises(ValueError, match="autoreset"):
        _ipgsim.BatchCore('{"scene": "hallway_wide", "others": ["blind"]}', 1, "sometimes")
    with pytest.raises(ValueError, match="unknown field"):
        _ipgsim.BatchCore('{"scene": "hallway_wide", "colour": "red"}', 1)


def test_max_steps_zero_is_refused():
    with pytest.raises(ValueError, match="at least 1"):
        NavigationEnv(scene="hallway_wide", others=["blind"], max_steps=0)


def test_max_steps_zero_names_the_parameter():
    with pytest.raises(ValueError, match="max_steps"):
        NavigationEnv(scene="hallway_wide", others=["blind"], max_steps=0)


# --- actions -------------------------------------------------------------------------


def test_step_before_reset_raises():
    with pytest.raises(gym.error.ResetNeeded, match="reset"):
        NavigationEnv(scene="hallway_wide", others=["blind"]).step([0.0, 0.0])
    with pytest.raises(gym.error.ResetNeeded, match="reset"):
        NavigationVectorEnv(2, scene="hallway_wide", others=["blind"]).step(np.zeros((2, 2)))
    with pytest.raises(RuntimeError, match="reset"):
        NavigationParallelEnv(scene="hallway_wide", others=["blind"]).step({})
    core = _ipgsim.BatchCore('{"scene": "hallway_wide", "others": ["blind"]}', 1)
    z = _core_buffers(core)
    with pytest.raises(RuntimeError, match="reset"):
        core.step(np.zeros((1, 1, 2)), *z)


@pytest.mark.parametrize("bad", [[0.0, 0.0, 0.0], np.zeros((2, 2)), [1.0], 3.0, "ab", None])
def test_wrong_action_shape_raises_value_error(small_kwargs, bad):
    env = NavigationEnv(**small_kwargs)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="bad action"):
        env.step(bad)


def test_wrong_vector_action_shape_raises_value_error(small_kwargs):
    venv = NavigationVectorEnv(3, **small_kwargs)
    venv.reset(seed=0)
    with pytest.raises(ValueError, match=r"\(3, 1, 2\)"):
        venv.step(np.zeros((2, 2)))


def _core_buffers(core):
    n, l, d = core.num_envs, core.learners, core.obs_dim
    return (
        np.zeros((n, l, d), np.float32),
        np.zeros((n, l)),
        np.zeros((n, l), bool),
        np.zeros((n, l), bool),
        np.zeros((n, l, len(core.terms))),
        np.zeros((n, l, d), np.float32),
        np.zeros(n, bool),
    )


def test_core_refuses_wrong_shapes_and_dtypes():
    core = _ipgsim.BatchCore('{"scene": "hallway_wide", "others": ["blind"]}', 2)
    obs = np.zeros((2, 1, core.obs_dim), np.float32)
    with pytest.raises(ValueError, match="obs"):
        core.reset(np.zeros((1, 1, core.obs_dim), np.float32), seed=0)
    core.reset(obs, seed=0)
    bufs = _core_buffers(core)
    with pytest.raises(ValueError, match="bad action"):
        core.step(np.zeros((2, 1, 3)), *bufs)
    with pytest.raises(ValueError, match="reward"):
        core.step(np.zeros((2, 1, 2)), bufs[0], np.zeros(3), *bufs[2:])
    with pytest.raises(TypeError):
        core.step(np.zeros((2, 1, 2), np.float32), *bufs)  # actions must be float64


def test_nan_action_is_refused_and_changes_nothing(small_kwargs):
    """A NaN action raises ValueError; afterwards the env steps as one that never got it."""
    hit = NavigationEnv(**small_kwargs)
    clean = NavigationEnv(**small_kwargs)
    hit.reset(seed=12)
    clean.reset(seed=12)
    rng = np.random.default_rng(0)
    for t in range(20):
        a = rng.uniform(-1, 1, size=2)
        if t in (3, 10):
            for bad in ([np.nan, 0.0], [0.0, np.inf], [-np.inf, np.nan]):
                with pytest.raises(ValueError, match="NaN|infinite|finite"):
                    hit.step(bad)
        o1, r1, te1, tr1, i1 = hit.step(a)
        o2, r2, te2, tr2, i2 = clean.step(a)
        np.testing.assert_array_equal(o1, o2)
        assert (r1, te1, tr1) == (r2, te2, tr2)
        assert i1["reward_terms"] == i2["reward_terms"]
        if te1 or tr1:
            break


def test_nan_action_in_vector_env_changes_nothing(small_kwargs):
    hit = NavigationVectorEnv(2, **small_kwargs)
    clean = NavigationVectorEnv(2, **small_kwargs)
    hit.reset(seed=3)
    clean.reset(seed=3)
    for t in range(8):
        a = np.full((2, 2), 0.4)
        if t == 2:
            with pytest.raises(ValueError, match="NaN"):
                hit.step(np.array([[0.0, 0.0], [np.nan, 0.0]]))
        o1, r1, *_ = hit.step(a)
        o2, r2, *_ = clean.step(a)
        np.testing.assert_array_equal(o1, o2)
        np.testing.assert_array_equal(r1, r2)


def test_nan_action_refused_by_the_rust_core():
    """The core checks too (callers other than the Python envs)."""
    cfg = '{"scene": "hallway_wide", "others": ["blind"], "max_steps": 30}'
    hit = _ipgsim.BatchCore(cfg, 2)
    clean = _ipgsim.BatchCore(cfg, 2)
    b_hit, b_clean = _core_buffers(hit), _core_buffers(clean)
    hit.reset(b_hit[0], seed=1)
    clean.reset(b_clean[0], seed=1)
    bad = np.zeros((2, 1, 2))
    bad[1, 0, 1] = np.nan
    with pytest.raises(ValueError, match="environment 1"):
        hit.step(bad, *b_hit)
    assert [hit.episode(i)["steps"] for i in range(2)] == [0, 0]
    a = np.full((2, 1, 2), 0.3)
    hit.step(a, *b_hit)
    clean.step(a, *b_clean)
    for x, y in zip(b_hit, b_clean):
        np.testing.assert_array_equal(x, y)


def test_parallel_env_action_errors():
    env = NavigationParallelEnv(scene="hallway_wide", learners=2, others=["blind"], max_steps=30)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="learner_1"):
        env.step({"learner_0": [0.0, 0.0]})
    with pytest.raises(ValueError, match="unknown agents"):
        env.step({"learner_0": [0.0, 0.0], "learner_1": [0.0, 0.0], "ghost": [0.0, 0.0]})
    with pytest.raises(ValueError, match="NaN"):
        env.step({"learner_0": [0.0, np.nan], "learner_1": [0.0, 0.0]})
    assert env.episode()["steps"] == 0
    env.step({"learner_0": [0.0, 0.0], "learner_1": [0.0, 0.0]})
    assert env.episode()["steps"] == 1


def test_negative_seed_is_refused(small_kwargs):
    with pytest.raises((ValueError, gym.error.Error)):
        NavigationEnv(**small_kwargs).reset(seed=-1)
    with pytest.raises(ValueError, match="seed"):
        NavigationParallelEnv(scene="hallway_wide", others=["blind"]).reset(seed=-1)


def test_simulation_index_errors():
    sim = ipgsim.Scene.load("hallway_wide").simulation()
    with pytest.raises(IndexError, match="no agent 5"):
        sim.outcome(5)
    with pytest.raises(IndexError):
        sim.observed(2)
    with pytest.raises(IndexError):
        sim.last_plan(9)


def test_evaluate_refuses_an_empty_seed_range(tmp_path):
    with pytest.raises(ValueError, match="empty"):
        ipgsim.evaluate("hallway_wide", tmp_path, mixes=["blind"], seeds=(4, 4))
    with pytest.raises(TypeError, match="mixes"):
        ipgsim.evaluate("hallway_wide", tmp_path, mixes=[3], seeds=(0, 1))


def test_evaluate_accepts_a_range_of_seeds(tmp_path):
    r = ipgsim.evaluate("hallway_wide", tmp_path, mixes=["blind"], agents=2, seeds=range(0, 2), solo=False)
    assert r["ran"] == 2


def test_scene_error_pickles():
    err = ipgsim.SceneError("x.yaml:1:1: boom")
    back = pickle.loads(pickle.dumps(err))
    assert type(back) is ipgsim.SceneError and str(back) == str(err)
