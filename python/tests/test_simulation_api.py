"""``ipgsim.Scene`` and ``ipgsim.Simulation``: what a scene holds, stepping, states,
outcomes, events, metrics, external control, perception and plans."""

from __future__ import annotations

import math

import numpy as np
import pytest

import ipgsim


def test_builtins_are_listed_and_load():
    scenes = ipgsim.builtin_scenes()
    profiles = ipgsim.builtin_profiles()
    assert {"hallway_wide", "hallway_standard", "ipg_hallway", "t_intersection"} <= set(scenes)
    assert {"ipg", "orca", "blind", "external"} <= set(profiles)
    for name in ("hallway_wide", "orca_circle", "ipg_t_intersection"):
        s = ipgsim.Scene.load(name)
        assert s.name == name and s.source == f"builtin:{name}"


def test_scene_contents(hallway_wide):
    s = hallway_wide
    assert repr(s) == 'Scene("hallway_wide", 2 agents, 2 obstacles)'
    assert s.description and "corridor" in s.description
    assert s.dt == pytest.approx(0.1)
    assert s.max_steps == 400
    assert s.seed == 0
    assert s.boundary == (-7.0, -2.5, 7.0, 2.5)
    assert s.zones == {"west": (-7.0, -2.5, -3.5, 2.5), "east": (3.5, -2.5, 7.0, 2.5)}
    names = [o.get("name") for o in s.obstacles]
    assert names == ["wall_north", "wall_south"]
    north = s.obstacles[0]
    assert north["shape"] == "rectangle"
    assert north["center"] == [0.0, 1.85] and north["size"] == [2.0, 1.3] and north["angle"] == 0.0
    left, right = s.agents
    assert left["name"] == "left" and right["name"] == "right"
    assert left["planner"] == "blind" and left["profile"] == "blind"
    assert left["dynamics"] == "unicycle"
    assert left["start"] == (-5.5, 0.0, 0.0, 0.0)
    assert left["goal"] == (5.5, 0.0)
    assert right["start"][2] == pytest.approx(math.pi)  # facing its goal
    assert left["radius"] > 0 and left["goal_tolerance"] > 0
    assert set(left["limits"]) == {"v_min", "v_max", "a_max", "w_max"}


def test_steps_override():
    assert ipgsim.Scene.load("hallway_wide", steps=12).max_steps == 12


def test_simulation_step_and_states(hallway_wide):
    sim = hallway_wide.simulation()
    assert len(sim) == 2
    assert sim.names == ["left", "right"]
    assert sim.planners == ["blind", "blind"]
    assert (sim.steps, sim.time, sim.done, sim.end_reason) == (0, 0.0, False, None)
    st = sim.states
    assert st.shape == (2, 4) and st.dtype == np.float64
    np.testing.assert_array_equal(st[0], [-5.5, 0.0, 0.0, 0.0])
    assert sim.step() == 1
    assert sim.step(4) == 4
    assert sim.steps == 5 and sim.time == pytest.approx(0.5)
    st = sim.states
    assert st[0, 0] > -5.5 and st[1, 0] < 5.5  # both moved toward each other
    v = sim.velocities
    assert v.shape == (2, 2) and v.dtype == np.float64
    np.testing.assert_allclose(v[:, 0], st[:, 3] * np.cos(st[:, 2]))
    np.testing.assert_array_equal(sim.radii, [a["radius"] for a in hallway_wide.agents])
    np.testing.assert_array_equal(sim.goals, [[5.5, 0.0], [-5.5, 0.0]])
    assert sim.status == ["active", "active"]
    # A fresh simulation is a fresh episode.
    np.testing.assert_array_equal(hallway_wide.simulation().states[0], [-5.5, 0.0, 0.0, 0.0])


def test_run_ends_with_outcomes_events_and_metrics(hallway_wide):
    """Two blind agents head-on on the centre line collide (the scene says so)."""
    sim = hallway_wide.simulation()
    reason = sim.run()
    assert reason == "collision" == sim.end_reason
    assert sim.done
    assert sim.step(10) == 0  # an ended episode takes no more steps
    assert sim.outcomes() == ["collided", "collided"]
    assert sim.outcome(0) == "collided"
    events = sim.events
    assert isinstance(events, list) and events
    assert all(isinstance(e, dict) for e in events)
    hit = [e for e in events if e["kind"] == "agent_collision"]
    assert hit and hit[0]["agents"] == [0, 1]
    assert hit[0]["step"] == sim.steps
    assert len(hit[0]["position"]) == 2
    m = sim.metrics
    assert len(m) == 2
    assert m[0]["collided_step"] == sim.steps and m[0]["reached_step"] is None
    assert m[0]["min_agent_clearance"] < 0  # they overlap
    assert m[0]["path_length"] > 4.0
    assert m[0]["planner_errors"] == 0
    assert "ended: collision" in repr(sim)


def test_run_until_max_steps():
    sim = ipgsim.Scene.load("orca_hallway", steps=15).simulation()
    assert sim.run() == "max_steps"
    assert sim.steps == 15
    assert sim.outcomes() == ["timeout", "timeout"]


def test_simulation_constructor_equals_scene_simulation(hallway_wide):
    a = ipgsim.Simulation(hallway_wide)
    b = hallway_wide.simulation()
    a.step(7)
    b.step(7)
    np.testing.assert_array_equal(a.states, b.states)


@pytest.fixture
def external_scene() -> ipgsim.Scene:
    s = ipgsim.Scene.load("hallway_standard").sample(3, mix=["external", "blind"])
    assert [a["planner"] for a in s.agents] == ["external", "blind"]
    return s


def test_sampled_scene(external_scene):
    s = external_scene
    assert s.seed == 3
    assert s.source == "builtin:hallway_standard#seed3"
    assert [a["profile"] for a in s.agents] == ["external", "blind"]
    # Starts and goals are drawn from the zones.
    zones = list(s.zones.values())
    for a in s.agents:
        x, y = a["start"][:2]
        assert any(z[0] <= x <= z[2] and z[1] <= y <= z[3] for z in zones)


def test_set_control_moves_an_external_agent(external_scene):
    driven = external_scene.simulation()
    idle = external_scene.simulation()
    start = driven.states[0].copy()
    for _ in range(10):
        driven.set_control(0, 1.0, 0.3)  # accelerate and turn left
        driven.step()
        idle.step()
    moved, still = driven.states[0], idle.states[0]
    # Without a control the external agent stays put; with one it drives and turns.
    np.testing.assert_allclose(still[:2], start[:2])
    assert np.hypot(*(moved[:2] - start[:2])) > 0.3
    assert moved[3] > 0.5
    assert moved[2] > start[2] + 0.2
    # The blind agent ignores everyone: it drives the same in both.
    np.testing.assert_array_equal(driven.states[1], idle.states[1])


def test_set_control_refuses_non_external_and_nan(external_scene):
    sim = external_scene.simulation()
    with pytest.raises(ValueError, match="external"):
        sim.set_control(1, 1.0, 0.0)
    with pytest.raises(ValueError, match="finite"):
        sim.set_control(0, float("nan"), 0.0)
    with pytest.raises(IndexError):
        sim.set_control(5, 0.0, 0.0)


def test_observed_sees_a_near_agent_not_a_far_one(hallway_wide):
    sim = hallway_wide.simulation()
    # The agents start 11 m apart and perceive within 10 m.
    ids, states = sim.observed(0)
    assert ids == [] and states.shape == (0, 4)
    sim.step(20)
    ids, states = sim.observed(0)
    assert ids == [1]
    assert states.shape == (1, 4) and states.dtype == np.float64
    np.testing.assert_allclose(states[0], sim.states[1])


def test_last_plan_of_a_blind_agent(hallway_wide):
    sim = hallway_wide.simulation()
    assert sim.last_plan(0) is None  # before the first step
    sim.step()
    p = sim.last_plan(0)
    assert set(p) == {"control", "trajectory", "predictions", "diagnostics", "status"}
    assert "unicycle" in p["control"]
    assert p["trajectory"].ndim == 2 and p["trajectory"].shape[1] == 4


def test_last_plan_of_an_ipg_agent_has_trajectory_and_predictions():
    """IPG is the point here: once it perceives the other agent, its plan is a game
    solution with a predicted trajectory for that agent."""
    sim = ipgsim.Scene.load("ipg_hallway", steps=40).simulation()
    assert sim.planners == ["ipg", "ipg"]
    plan = None
    for _ in range(25):
        sim.step()
        p = sim.last_plan(0)
        if p["predictions"]:
            plan = p
            break
    assert plan is not None, "the IPG agent never planned with a neighbour"
    traj = plan["trajectory"]
    assert traj.ndim == 2 and traj.shape[0] > 2 and traj.shape[1] == 4
    assert list(plan["predictions"]) == [1]
    pred = plan["predictions"][1]
    assert pred.shape == traj.shape
    assert np.all(np.isfinite(traj)) and np.all(np.isfinite(pred))
    # The predicted trajectory of the other agent starts near where that agent is (it was
    # planned from the snapshot before the last step).
    assert np.hypot(*(pred[0, :2] - sim.states[1, :2])) < 0.5
    d = plan["diagnostics"]
    assert d["neighbours"] == 1.0 and d["iterations"] >= 1
    assert isinstance(plan["status"], str)
