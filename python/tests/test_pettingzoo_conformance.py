"""``NavigationParallelEnv`` is a conforming PettingZoo parallel environment, and each of
its learners is stepped as the single environment's learner."""

from __future__ import annotations

import numpy as np
import pytest
from pettingzoo.test import parallel_api_test, parallel_seed_test

from ipgsim.envs import NavigationEnv, NavigationParallelEnv

KW = dict(scene="hallway_wide", learners=2, others=["blind"], max_steps=50)


@pytest.mark.parametrize("observation", ["flat", "dict"])
def test_parallel_api_test(observation):
    env = NavigationParallelEnv(**KW, observation=observation)
    parallel_api_test(env, num_cycles=200)


def test_parallel_seed_test():
    parallel_seed_test(lambda: NavigationParallelEnv(**KW))


def test_parallel_seed_test_dict_observations():
    parallel_seed_test(lambda: NavigationParallelEnv(**KW, observation="dict"))


def test_agents_and_spaces():
    env = NavigationParallelEnv(**KW)
    assert env.possible_agents == ["learner_0", "learner_1"]
    assert env.agents == []
    obs, infos = env.reset(seed=0)
    assert env.agents == env.possible_agents
    assert set(obs) == set(infos) == set(env.agents)
    for a in env.agents:
        assert env.observation_space(a).contains(obs[a])
        assert infos[a]["episode_seed"] == 0
    ep = env.episode()
    assert ep["learners"] == [0, 1]
    assert ep["planners"] == ["external", "external", "blind"]


def test_learners_leave_when_done_and_step_after_end_raises():
    env = NavigationParallelEnv(**{**KW, "max_steps": 8})
    env.reset(seed=3)
    steps = 0
    while env.agents:
        live = list(env.agents)
        obs, rew, term, trunc, infos = env.step({a: np.zeros(2) for a in live})
        steps += 1
        assert set(obs) == set(rew) == set(term) == set(trunc) == set(infos) == set(live)
        for a in live:
            if term[a] or trunc[a]:
                assert a not in env.agents
    assert steps <= 8
    with pytest.raises(RuntimeError, match="reset"):
        env.step({})


def test_one_learner_is_the_single_env():
    """With one learner, the parallel environment is the Gymnasium one, bit for bit."""
    kw = dict(scene="hallway_wide", others=["blind"], max_steps=30)
    par = NavigationParallelEnv(learners=1, **kw)
    single = NavigationEnv(**kw)
    po, _ = par.reset(seed=6)
    so, _ = single.reset(seed=6)
    np.testing.assert_array_equal(po["learner_0"], so)
    rng = np.random.default_rng(2)
    while par.agents:
        a = rng.uniform(-1, 1, size=2)
        po, pr, pt, ptr, pinfo = par.step({"learner_0": a})
        so, sr, st, strunc, sinfo = single.step(a)
        np.testing.assert_array_equal(po["learner_0"], so)
        assert (pr["learner_0"], pt["learner_0"], ptr["learner_0"]) == (sr, st, strunc)
        assert pinfo["learner_0"]["reward_terms"] == sinfo["reward_terms"]
        assert pinfo["learner_0"]["distance"] == sinfo["distance"]
    assert pinfo["learner_0"]["outcome"] == sinfo["outcome"]


def _drive_to_goals(env, controller, seed):
    """Steps with every live learner driven to its goal; returns each learner's last step
    ``(step, terminated, truncated, info)``."""
    env.reset(seed=seed)
    last = {}
    step = 0
    while env.agents:
        ep = env.episode()
        acts = {a: controller(ep, env.possible_agents.index(a)) for a in env.agents}
        obs, rew, term, trunc, infos = env.step(acts)
        step += 1
        for a in acts:
            if term[a] or trunc[a]:
                last[a] = (step, term[a], trunc[a], infos[a])
    return last


def test_first_learner_out_leaves_the_other_running(goal_controller):
    """Seed 3: both learners reach their goals, learner_0 several steps before learner_1,
    which goes on alone (only live learners need actions)."""
    env = NavigationParallelEnv(scene="hallway_wide", learners=2, others=[], max_steps=150)
    last = _drive_to_goals(env, goal_controller, 3)
    assert set(last) == {"learner_0", "learner_1"}
    assert last["learner_0"][0] < last["learner_1"][0]
    assert last["learner_0"][1] and last["learner_1"][1]  # terminated: reached
    assert last["learner_1"][3]["outcome"] == "reached"
    assert last["learner_1"][3]["episode"]["learners"] == ["reached", "reached"]


def test_every_learner_gets_its_outcome(goal_controller):
    env = NavigationParallelEnv(scene="hallway_wide", learners=2, others=[], max_steps=150)
    last = _drive_to_goals(env, goal_controller, 3)
    assert last["learner_0"][3].get("outcome") == "reached"


def test_env_is_freed_after_use():
    import gc
    import weakref

    env = NavigationParallelEnv(**KW)
    env.observation_space("learner_0")
    env.action_space("learner_0")
    ref = weakref.ref(env)
    del env
    gc.collect()
    assert ref() is None
