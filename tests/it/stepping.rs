//! The world step: collisions and their policies, goals, perception, planner
//! failures, external control.

use crate::common;
use ipgsim::planner::{
    BuildContext, ConfigError, Observation, Plan, Planner, PlannerConfig, PlannerError,
};
use ipgsim::sim::{AgentStatus, EndReason, EventKind, Outcome};
use ipgsim::{AgentId, Control, Scene};
use serde::{Deserialize, Serialize};

const HEAD_ON: &str = "  - {name: a, profile: blind, start: {position: [-5, 0]}, goal: {position: [5, 0]}}\n  - {name: b, profile: blind, start: {position: [5, 0]}, goal: {position: [-5, 0]}}\n";

#[test]
fn two_blind_agents_head_on_in_the_standard_hallway_collide() {
    let scene = Scene::load("scenarios/hallway_standard.yaml").unwrap();
    let mut sim = scene.simulation().unwrap();
    assert_eq!(sim.run(|_| {}), EndReason::Collision);
    let hits: Vec<_> = sim
        .events()
        .iter()
        .filter(|e| e.kind == EventKind::AgentCollision)
        .collect();
    assert_eq!(hits.len(), 1, "{:?}", sim.events());
    assert_eq!(hits[0].agents, vec![AgentId(0), AgentId(1)]);
    // They meet in the corridor, near its middle.
    assert!(hits[0].position[0].abs() < 0.5, "{:?}", hits[0].position);
    assert_eq!(sim.outcome(AgentId(0)), Outcome::Collided);
    assert_eq!(sim.outcome(AgentId(1)), Outcome::Collided);
}

#[test]
fn a_lone_blind_agent_routes_around_the_t_corner_and_stops_at_its_goal() {
    let text =
        std::fs::read_to_string(common::root().join("scenarios/t_intersection.yaml")).unwrap();
    // Keep only the first agent.
    let one = text.split("  - name: westward").next().unwrap();
    let scene = common::scene(one).unwrap();
    let mut sim = scene.simulation().unwrap();
    assert_eq!(sim.run(|_| {}), EndReason::AllDone);
    assert_eq!(sim.outcome(AgentId(0)), Outcome::Reached);
    let m = sim.metrics()[0];
    assert!(
        m.min_obstacle_clearance > 0.0,
        "kept clear of the walls: {m:?}"
    );
    let s = sim.world().states[0];
    assert!((s.position() - scene.agents[0].spec.goal.position()).norm() <= 0.2);
    assert_eq!(s.v, 0.0, "stopped at the goal");
    // Roughly the 5 + 5 m route, at most 1.2 m/s.
    assert!(m.path_length > 9.0 && m.path_length < 11.0, "{m:?}");
}

#[test]
fn on_collision_continue_records_contact_once_and_goes_on() {
    let yaml = common::open_scene("on_collision: continue", HEAD_ON);
    let scene = common::scene(&yaml).unwrap();
    let mut sim = scene.simulation().unwrap();
    let end = sim.run(|_| {});
    let hits = sim
        .events()
        .iter()
        .filter(|e| e.kind == EventKind::AgentCollision)
        .count();
    assert_eq!(
        hits,
        1,
        "one event per contact, not per step: {:?}",
        sim.events()
    );
    // Blind agents drive through each other and still arrive; both count as collided.
    assert_eq!(end, EndReason::AllDone);
    assert_eq!(sim.outcome(AgentId(0)), Outcome::Collided);
    assert!(sim.metrics()[0].reached_step.is_some());
}

/// A contact that continues is not new, whichever contacts end or begin around it: c and d
/// meet and stay touching; meanwhile a and b (earlier in contact order) meet and pass
/// through each other, so their contact begins and ends while c-d goes on.
#[test]
fn continuing_contacts_are_recorded_once_while_others_end_and_begin() {
    use std::f64::consts::PI;
    let agent = |name: &str, x: f64, y: f64, heading: f64| {
        format!(
            "  - {{name: {name}, profile: external, start: {{position: [{x}, {y}], heading: {heading}}}, goal: {{position: [9, 9]}}}}\n"
        )
    };
    let agents = [
        agent("a", -1.0, 0.0, 0.0),
        agent("b", 1.0, 0.0, PI),
        agent("c", -0.5, 5.0, 0.0),
        agent("d", 0.5, 5.0, PI),
    ]
    .concat();
    let yaml = common::open_scene("on_collision: continue", &agents);
    let mut sim = common::scene(&yaml).unwrap().simulation().unwrap();
    let accelerate = |a| Control::Unicycle { a, w: 0.0 };
    let gap = |sim: &ipgsim::Simulation, i: usize, j: usize| {
        let s = &sim.world().states;
        (s[i].position() - s[j].position()).norm() - 0.7
    };
    let mut c_d_stopping = false;
    let mut a_b_touched = false;
    for k in 0..40 {
        // a and b speed up to 1 m/s, then coast through each other.
        for i in 0..2 {
            sim.set_control(AgentId(i), accelerate(if k < 10 { 1.0 } else { 0.0 }))
                .unwrap();
        }
        // c and d creep together, then brake (no command) while overlapping.
        c_d_stopping |= gap(&sim, 2, 3) < -0.08;
        if !c_d_stopping {
            for i in 2..4 {
                sim.set_control(AgentId(i), accelerate(if k < 3 { 1.0 } else { 0.0 }))
                    .unwrap();
            }
        }
        sim.step();
        a_b_touched |= gap(&sim, 0, 1) < 0.0;
    }
    assert!(
        a_b_touched && gap(&sim, 0, 1) > 0.0,
        "a and b met and parted"
    );
    assert!(gap(&sim, 2, 3) < 0.0, "c and d still touch");
    let pairs: Vec<(usize, usize)> = sim
        .events()
        .iter()
        .filter(|e| e.kind == EventKind::AgentCollision)
        .map(|e| (e.agents[0].0, e.agents[1].0))
        .collect();
    assert_eq!(
        pairs,
        [(2, 3), (0, 1)],
        "each contact once, when it began: {:?}",
        sim.events()
    );
}

#[test]
fn on_collision_freeze_stops_the_agents_involved() {
    let yaml = common::open_scene(
        "on_collision: freeze",
        &format!(
            "{HEAD_ON}  - {{name: c, profile: blind, start: {{position: [0, 5]}}, goal: {{position: [0, 8]}}}}\n"
        ),
    );
    let scene = common::scene(&yaml).unwrap();
    let mut sim = scene.simulation().unwrap();
    sim.run(|_| {});
    let w = sim.world();
    assert_eq!(w.status[0], AgentStatus::Frozen);
    assert_eq!(w.status[1], AgentStatus::Frozen);
    assert_eq!(
        w.status[2],
        AgentStatus::Reached,
        "the uninvolved agent goes on"
    );
    assert_eq!(w.states[0].v, 0.0);
    let gap = (w.states[0].position() - w.states[1].position()).norm();
    assert!(gap < 0.7, "frozen where they touched: {gap}");
}

#[test]
fn on_goal_remove_takes_the_agent_out() {
    let yaml = common::open_scene(
        "on_goal: remove",
        "  - {profile: blind, start: {position: [0, 0]}, goal: {position: [2, 0]}}\n  - {profile: blind, start: {position: [0, 3]}, goal: {position: [6, 3]}}\n",
    );
    let scene = common::scene(&yaml).unwrap();
    let mut sim = scene.simulation().unwrap();
    while sim.world().status[0] != AgentStatus::Removed {
        assert!(sim.step(), "agent 0 should finish first");
    }
    assert_eq!(sim.world().status[1], AgentStatus::Active);
    assert!(
        sim.observed_agents(AgentId(1)).unwrap().is_empty(),
        "removed agents are not seen"
    );
    assert_eq!(sim.run(|_| {}), EndReason::AllDone);
}

/// `on_goal: continue` (RVO2's examples): an agent at its goal keeps moving and counts as a
/// moving agent; its arrival is recorded once; the episode ends when everybody is at their
/// goal at the same step.
#[test]
fn on_goal_continue_keeps_the_agent_going_until_all_are_at_their_goals() {
    let yaml = common::open_scene(
        "on_goal: continue",
        "  - {name: learner, profile: external, start: {position: [0, 0], heading: 0}, goal: {position: [2, 0]}}\n  - {name: b, profile: blind, start: {position: [-8, 5]}, goal: {position: [8, 5]}}\n",
    );
    let mut sim = common::scene(&yaml).unwrap().simulation().unwrap();
    let arrivals = |sim: &ipgsim::Simulation| {
        sim.events()
            .iter()
            .filter(|e| e.kind == EventKind::GoalReached && e.agents == [AgentId(0)])
            .count()
    };
    let drive = |sim: &mut ipgsim::Simulation, a: f64| {
        sim.set_control(AgentId(0), Control::Unicycle { a, w: 0.0 })
            .unwrap();
        assert!(sim.step(), "the episode goes on while the learner is away");
    };
    // Through the goal at 1 m/s, on to x = 3, and stop there.
    for _ in 0..10 {
        drive(&mut sim, 1.0);
    }
    while sim.world().states[0].x < 3.0 {
        drive(&mut sim, 0.0);
    }
    for _ in 0..10 {
        drive(&mut sim, -1.0);
    }
    let first = sim.metrics()[0]
        .reached_step
        .expect("passed through its goal");
    assert_eq!(arrivals(&sim), 1);
    assert_eq!(sim.world().status[0], AgentStatus::Active, "it keeps going");
    // `b` waits at its goal, still planning, and sees the learner as a moving agent.
    while sim.metrics()[1].reached_step.is_none() {
        drive(&mut sim, 0.0);
    }
    let seen = sim.observed_agents(AgentId(1)).unwrap();
    assert!(seen.iter().all(|o| o.id == AgentId(0) && !o.is_static));
    assert_eq!(sim.world().status[1], AgentStatus::Active);
    // Back to the goal: the episode ends the step the learner is within its tolerance.
    for _ in 0..10 {
        drive(&mut sim, -1.0);
    }
    let end = loop {
        sim.set_control(AgentId(0), Control::Unicycle { a: 0.0, w: 0.0 })
            .unwrap();
        sim.step();
        if let Some(end) = sim.end_reason() {
            break end;
        }
        assert!(sim.world().states[0].x > 1.0, "missed its goal");
    };
    assert_eq!(end, EndReason::AllDone);
    let s = &sim.world().states;
    assert!((s[0].position() - ipgsim::geometry::Vec2::new(2.0, 0.0)).norm() <= 0.2);
    assert!(s[0].v < -0.25, "still moving (backwards): {:?}", s[0]);
    assert_eq!(arrivals(&sim), 1, "arrival recorded once");
    assert_eq!(sim.metrics()[0].reached_step, Some(first));
    assert_eq!(sim.outcome(AgentId(0)), Outcome::Reached);
}

#[test]
fn max_steps_ends_with_timeouts() {
    let yaml = common::open_scene("", HEAD_ON).replace("max_steps: 300", "max_steps: 5");
    let mut sim = common::scene(&yaml).unwrap().simulation().unwrap();
    assert_eq!(sim.run(|_| {}), EndReason::MaxSteps);
    assert_eq!(sim.world().step, 5);
    assert_eq!(sim.outcome(AgentId(0)), Outcome::Timeout);
}

#[test]
fn obstacle_and_boundary_contacts_are_events() {
    // A straight-line blind agent (no route) drives into a disc; an external agent is
    // driven out through the boundary.
    let yaml = common::open_scene(
        "on_collision: continue\nobstacles:\n  - {shape: circle, center: [0, 0], radius: 1}",
        "  - {planner: {type: blind, follow_route: false}, start: {position: [-5, 0]}, goal: {position: [5, 0]}}
  - {profile: external, start: {position: [0, 9], heading: 1.5707963}, goal: {position: [0, 5]}}
",
    );
    let mut sim = common::scene(&yaml).unwrap().simulation().unwrap();
    for _ in 0..150 {
        sim.set_control(AgentId(1), Control::Unicycle { a: 1.0, w: 0.0 })
            .unwrap();
        sim.step();
    }
    let hit = |k: EventKind| -> Vec<_> {
        sim.events()
            .iter()
            .filter(|e| e.kind == k)
            .cloned()
            .collect()
    };
    let obstacle = hit(EventKind::ObstacleCollision);
    assert_eq!(obstacle.len(), 1, "{:?}", sim.events());
    assert_eq!(obstacle[0].agents, vec![AgentId(0)]);
    assert_eq!(obstacle[0].obstacle, Some(0));
    assert!(sim.metrics()[0].min_obstacle_clearance < 0.0);
    let wall = hit(EventKind::BoundaryCollision);
    assert_eq!(wall.len(), 1, "{:?}", sim.events());
    assert_eq!(wall[0].agents, vec![AgentId(1)]);
    assert!(wall[0].position[1] > 9.6, "{:?}", wall[0]);
}

#[test]
fn external_agent_follows_set_controls_and_brakes_without_one() {
    let yaml = common::open_scene(
        "",
        "  - {name: learner, profile: external, start: {position: [0, 0], heading: 0}, goal: {position: [5, 0]}}\n",
    );
    let mut sim = common::scene(&yaml).unwrap().simulation().unwrap();
    for _ in 0..10 {
        sim.set_control(AgentId(0), Control::Unicycle { a: 1.0, w: 0.0 })
            .unwrap();
        sim.step();
    }
    let s = sim.world().states[0];
    assert!((s.v - 1.0).abs() < 1e-9, "10 steps of a = 1 m/s^2: {s:?}");
    // No command: it brakes to a stop within a_max.
    for _ in 0..15 {
        sim.step();
    }
    assert!(sim.world().states[0].v.abs() < 1e-9);
    assert_eq!(
        sim.set_control(AgentId(3), Control::Unicycle { a: 0.0, w: 0.0 }),
        Err(ipgsim::sim::SimError::NoSuchAgent(AgentId(3)))
    );
}

#[test]
fn set_control_on_a_non_external_agent_is_an_error() {
    let mut sim = common::scene(&common::open_scene("", HEAD_ON))
        .unwrap()
        .simulation()
        .unwrap();
    assert_eq!(
        sim.set_control(AgentId(0), Control::Unicycle { a: 0.0, w: 0.0 }),
        Err(ipgsim::sim::SimError::NotExternal(AgentId(0)))
    );
}

/// A planner that fails on purpose, registered from this test crate exactly as a
/// user's crate would.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct FaultyConfig {
    mode: String,
    after: u64,
}

struct Faulty {
    mode: String,
    after: u64,
}

#[typetag::serde(name = "test_faulty")]
impl PlannerConfig for FaultyConfig {
    fn build(&self, _: &BuildContext<'_>) -> Result<Box<dyn Planner>, ConfigError> {
        if !["panic", "error", "nan", "wrong_kind"].contains(&self.mode.as_str()) {
            return Err(ConfigError::new(
                "mode",
                "must be panic, error, nan or wrong_kind",
            ));
        }
        Ok(Box::new(Faulty {
            mode: self.mode.clone(),
            after: self.after,
        }))
    }
}

impl Planner for Faulty {
    fn plan(&mut self, obs: &Observation<'_>) -> Result<Plan, PlannerError> {
        if obs.step < self.after {
            return Ok(Plan::control(Control::Unicycle { a: 1.0, w: 0.0 }));
        }
        match self.mode.as_str() {
            "panic" => panic!("deliberate test panic"),
            "error" => Err(PlannerError("solver diverged".into())),
            "nan" => Ok(Plan::control(Control::Unicycle {
                a: f64::NAN,
                w: 0.0,
            })),
            _ => Ok(Plan::control(Control::Velocity { vx: 1.0, vy: 0.0 })),
        }
    }
}

#[test]
fn a_failing_planner_brakes_its_agent_and_says_why() {
    for (mode, words) in [
        ("panic", "deliberate test panic"),
        ("error", "solver diverged"),
        ("nan", "non-finite"),
        ("wrong_kind", "cannot take a velocity control"),
    ] {
        let yaml = common::open_scene(
            "",
            &format!(
                "  - {{name: bad, planner: {{type: test_faulty, mode: {mode}, after: 5}}, start: {{position: [0, 0], heading: 0}}, goal: {{position: [9, 0]}}}}\n  - {{name: ok, profile: blind, start: {{position: [0, 4]}}, goal: {{position: [3, 4]}}}}\n"
            ),
        );
        let mut sim = common::scene(&yaml).unwrap().simulation().unwrap();
        for _ in 0..60 {
            sim.step();
        }
        let errs: Vec<_> = sim
            .events()
            .iter()
            .filter(|e| e.kind == EventKind::PlannerError)
            .collect();
        assert_eq!(errs.len(), 55, "{mode}: one event per failed step");
        assert!(
            errs[0].message.as_deref().unwrap().contains(words),
            "{mode}: {:?}",
            errs[0]
        );
        assert_eq!(errs[0].agents, vec![AgentId(0)]);
        // 5 steps at a = 1 then braking at a_max = 1: stopped after 10 steps.
        assert!(
            sim.world().states[0].v.abs() < 1e-9,
            "{mode}: braked to a stop"
        );
        assert_eq!(sim.metrics()[0].planner_errors, 55);
        assert_eq!(
            sim.outcome(AgentId(1)),
            Outcome::Reached,
            "{mode}: others unaffected"
        );
    }
}

#[test]
fn on_planner_error_stop_ends_the_episode() {
    let yaml = common::open_scene(
        "on_planner_error: stop",
        "  - {planner: {type: test_faulty, mode: error, after: 3}, start: {position: [0, 0]}, goal: {position: [9, 0]}}\n",
    );
    let mut sim = common::scene(&yaml).unwrap().simulation().unwrap();
    assert_eq!(sim.run(|_| {}), EndReason::PlannerError);
    assert_eq!(sim.world().step, 4);
}

#[test]
fn user_planner_types_are_registered_and_validated() {
    assert!(
        ipgsim::Registry::linked()
            .names()
            .contains(&"test_faulty".to_string())
    );
    let yaml = common::open_scene(
        "",
        "  - {planner: {type: test_faulty, mode: sideways, after: 3}, start: {position: [0, 0]}, goal: {position: [9, 0]}}\n",
    );
    let err = common::scene(&yaml).unwrap_err();
    assert_eq!(err.path, "agents[0].planner.mode");
    assert!(err.line.is_some(), "{err}");
}

#[test]
fn a_crash_on_arrival_is_recorded_even_when_arrivals_are_removed() {
    // Agent a starts inside its goal tolerance and overlapping b (only possible through
    // the API): the contact must count although a is done at once.
    for on_goal in ["stay", "remove"] {
        let yaml = common::open_scene(
            &format!("on_goal: {on_goal}\non_collision: continue"),
            "  - {name: a, profile: blind, start: {position: [0, 0]}, goal: {position: [0.1, 0]}}\n  - {name: b, profile: blind, start: {position: [3, 0]}, goal: {position: [8, 0]}}\n",
        );
        let scene = common::scene(&yaml).unwrap();
        let mut states: Vec<_> = scene.agents.iter().map(|a| a.start).collect();
        states[1].x = 0.5;
        let sim = ipgsim::Simulation::new(
            scene.settings,
            scene.map.clone(),
            scene.agents.iter().map(|a| a.spec.clone()).collect(),
            states,
            scene.build_planners().unwrap(),
        )
        .unwrap();
        assert_eq!(
            sim.outcome(AgentId(0)),
            Outcome::Collided,
            "{on_goal}: {:?}",
            sim.events()
        );
        assert!(sim.metrics()[0].reached_step.is_some());
    }
}

#[test]
fn holonomic_speeds_are_magnitudes() {
    let yaml = common::open_scene(
        "",
        "  - {profile: blind, dynamics: holonomic, start: {position: [0, 0], speed: -1}, goal: {position: [3, 0]}}\n",
    );
    let e = common::scene(&yaml).unwrap_err();
    assert!(e.message.contains("outside [0,"), "{e}");
    let yaml = yaml.replace("speed: -1", "velocity: [3, 3]");
    let e = common::scene(&yaml).unwrap_err();
    assert!(e.message.contains("initial speed"), "{e}");
}
