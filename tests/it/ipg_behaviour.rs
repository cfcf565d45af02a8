//! Closed-loop IPG behaviour in the built-in interactive scenes: everyone arrives,
//! nobody collides, and someone yields.

use crate::common;
use ipgsim::sim::{EndReason, EventKind, Outcome};
use ipgsim::{AgentId, Scene, Simulation};

/// Per step of one agent: (distance to goal, speed, x, y).
type Track = Vec<(f64, f64, f64, f64)>;

/// Runs a scene, recording each agent's distance to its goal, speed and position per step.
fn run(name: &str) -> (Scene, Simulation, Vec<Track>) {
    let scene = Scene::load(&format!("scenarios/{name}.yaml")).unwrap();
    let mut sim = scene.simulation().unwrap();
    let n = scene.agents.len();
    let mut track = vec![Vec::new(); n];
    let mut record = |sim: &Simulation| {
        for (i, a) in scene.agents.iter().enumerate() {
            if sim.world().status[i].is_present() && sim.metrics()[i].reached_step.is_none() {
                let s = sim.world().states[i];
                track[i].push((
                    (s.position() - a.spec.goal.position()).norm(),
                    s.v,
                    s.x,
                    s.y,
                ));
            }
        }
    };
    record(&sim);
    sim.run(&mut record);
    (scene, sim, track)
}

fn assert_all_arrive_safely(name: &str, scene: &Scene, sim: &Simulation) {
    let collisions: Vec<_> = sim
        .events()
        .iter()
        .filter(|e| e.kind.is_collision())
        .collect();
    assert!(collisions.is_empty(), "{name}: {collisions:?}");
    assert_eq!(sim.end_reason(), Some(EndReason::AllDone), "{name}");
    for a in &scene.agents {
        assert_eq!(
            sim.outcome(a.spec.id),
            Outcome::Reached,
            "{name}: {}",
            a.spec.name
        );
        assert!(
            sim.metrics()[a.spec.id.0].min_clearance() > 0.0,
            "{name}: {}",
            a.spec.name
        );
        assert!(
            sim.events()
                .iter()
                .all(|e| e.kind != EventKind::PlannerError),
            "{name}: planner errors"
        );
    }
}

/// The most ground an agent gave up: how far it got from its goal again after having
/// been closer (m).
fn ground_given(track: &[(f64, f64, f64, f64)]) -> f64 {
    let mut best = f64::INFINITY;
    let mut given = 0.0f64;
    for &(d, ..) in track {
        best = best.min(d);
        given = given.max(d - best);
    }
    given
}

#[test]
fn two_ipg_agents_head_on_in_the_standard_hallway() {
    let (scene, sim, track) = run("ipg_hallway");
    assert_all_arrive_safely("ipg_hallway", &scene, &sim);
    // Only one fits in the passage (|x| < 1 m): one of them must wait in its hall or back
    // out until the other is through. Track entries are per step until arrival.
    let inside = |t: &[(f64, f64, f64, f64)]| -> Vec<bool> {
        t.iter().map(|&(_, _, x, _)| x.abs() < 1.0).collect()
    };
    let (a, b) = (inside(&track[0]), inside(&track[1]));
    assert!(
        a.contains(&true) && b.contains(&true),
        "both cross the passage"
    );
    let shared: Vec<usize> = (0..a.len().min(b.len()))
        .filter(|&k| a[k] && b[k])
        .collect();
    assert!(
        shared.is_empty(),
        "both in the passage at steps {shared:?}; ground given {:?}",
        track.iter().map(|t| ground_given(t)).collect::<Vec<_>>()
    );
}

#[test]
fn two_ipg_agents_at_the_t_intersection() {
    let (scene, sim, track) = run("ipg_t_intersection");
    assert_all_arrive_safely("ipg_t_intersection", &scene, &sim);
    // Both need the junction; one lets the other clear it first: they first come within
    // 0.8 m of its centre at least 1 s apart.
    let first_at_junction = |t: &[(f64, f64, f64, f64)]| {
        t.iter()
            .position(|&(_, _, x, y)| x.hypot(y) < 0.8)
            .expect("passes the junction")
    };
    let (a, b) = (first_at_junction(&track[0]), first_at_junction(&track[1]));
    assert!(a.abs_diff(b) >= 10, "junction reached at steps {a} and {b}");
}

#[test]
fn the_cautious_agent_yields_to_the_assertive_one() {
    let (scene, sim, track) = run("ipg_hallway_mixed");
    assert_all_arrive_safely("ipg_hallway_mixed", &scene, &sim);
    assert_eq!(scene.agents[0].profile.as_deref(), Some("ipg_cautious"));
    assert_eq!(scene.agents[1].profile.as_deref(), Some("ipg_assertive"));
    let cautious = sim.metrics()[0].reached_step.unwrap();
    let assertive = sim.metrics()[1].reached_step.unwrap();
    // The cautious one lets the assertive one through first (they would arrive together
    // if neither gave way: same distance, similar speeds).
    assert!(
        assertive + 30 < cautious,
        "assertive {assertive}, cautious {cautious}"
    );
    let slowest = track[0]
        .iter()
        .skip(20)
        .map(|t| t.1.abs())
        .fold(f64::INFINITY, f64::min);
    assert!(
        slowest < 0.2,
        "the cautious agent never stopped to let the other by ({slowest} m/s)"
    );
}

#[test]
fn three_ipg_agents_in_the_standard_hallway() {
    let (scene, sim, _) = run("ipg_hallway_three");
    assert_all_arrive_safely("ipg_hallway_three", &scene, &sim);
    assert_eq!(scene.agents.len(), 3);
}

#[test]
fn ipg_plans_carry_trajectories_predictions_and_diagnostics() {
    let scene = Scene::load("scenarios/ipg_hallway.yaml").unwrap();
    let mut sim = scene.simulation().unwrap();
    // Step until both see each other and really play the game.
    let mut seen = false;
    for _ in 0..120 {
        sim.step();
        if let Some(p) = sim.last_plan(AgentId(0))
            && !p.predictions.is_empty()
        {
            seen = true;
            assert_eq!(
                p.trajectory.len(),
                31,
                "the profile's horizon of 30 plus the start"
            );
            assert_eq!(p.predictions[0].agent, AgentId(1));
            assert_eq!(p.predictions[0].states.len(), 31);
            for key in ["cost", "Q_term", "D_term", "iterations", "d_safe"] {
                assert!(p.diagnostic(key).is_some_and(f64::is_finite), "{key}");
            }
            assert!(p.status.is_some());
            // The plan starts where the agent is.
            let s = sim.world().states[0];
            let p0 = p.trajectory[0];
            assert!((p0.x - s.x).abs() < 0.5 && (p0.y - s.y).abs() < 0.5);
            break;
        }
    }
    assert!(seen, "agent 0 never played a game with agent 1");
}

/// Regression: with nobody moving around, an IPG agent followed its route with the route
/// follower (which ignores agents) and ran into agents standing at their goals (found by
/// `ipgsim eval`: 3 of 40 random three-agent hallway episodes).
#[test]
fn ipg_agents_walk_around_agents_standing_at_their_goals() {
    // `parked` reaches its goal at once and stays there, right on `walker`'s way.
    let yaml = common::open_scene(
        "on_collision: stop",
        "  - {name: parked, profile: ipg, start: {position: [0.0, 0.05]}, goal: {position: [0.0, 0.0]}}
  - {name: walker, profile: ipg, start: {position: [-5.0, 0.0]}, goal: {position: [5.0, 0.0]}}
",
    );
    let scene = common::scene(&yaml).unwrap();
    let mut sim = scene.simulation().unwrap();
    sim.run(|_| {});
    let ids: Vec<_> = scene.agents.iter().map(|a| a.spec.id).collect();
    assert_eq!(sim.outcome(ids[0]), Outcome::Reached);
    assert_eq!(sim.outcome(ids[1]), Outcome::Reached, "{:?}", sim.events());
    assert!(
        sim.events().iter().all(|e| !e.kind.is_collision()),
        "{:?}",
        sim.events()
    );
    let m = sim.metrics()[1];
    assert!(m.min_agent_clearance > 0.0, "{}", m.min_agent_clearance);
}
