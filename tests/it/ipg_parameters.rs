//! IPG parameters: bad values are config errors naming the field; every strategy can be
//! switched off; results do not depend on the thread count.

use crate::common;
use ipgsim::Scene;

fn with_planner(planner: &str) -> Result<Scene, ipgsim::SceneError> {
    common::scene(&common::open_scene(
        "",
        &format!(
            "  - {{planner: {planner}, start: {{position: [-3, 0]}}, goal: {{position: [3, 0]}}}}\n  - {{profile: ipg, start: {{position: [3, 0.5]}}, goal: {{position: [-3, 0.5]}}}}\n"
        ),
    ))
}

#[test]
fn bad_parameters_name_their_field() {
    for (planner, path) in [
        ("{type: ipg, horizon: 0}", "agents[0].planner.horizon"),
        (
            "{type: ipg, horizon: 1000000000}",
            "agents[0].planner.horizon",
        ),
        (
            "{type: ipg, neighbours: 100}",
            "agents[0].planner.neighbours",
        ),
        ("{type: ipg, plan_dt: 0}", "agents[0].planner.plan_dt"),
        ("{type: ipg, plan_dt: -0.1}", "agents[0].planner.plan_dt"),
        (
            "{type: ipg, safety_weight: -1}",
            "agents[0].planner.safety_weight",
        ),
        ("{type: ipg, D: -1}", "agents[0].planner.safety_weight"),
        (
            "{type: ipg, goal_weights: [0.01, -0.01, 0, 0]}",
            "agents[0].planner.goal_weights[1]",
        ),
        (
            "{type: ipg, input_weights: [0, 1]}",
            "agents[0].planner.input_weights[0]",
        ),
        (
            "{type: ipg, safety_distance: 0}",
            "agents[0].planner.safety_distance",
        ),
        (
            "{type: ipg, conservative: {factor: 1.5}}",
            "agents[0].planner.conservative.factor",
        ),
        (
            "{type: ipg, deadlock: {probability: 2}}",
            "agents[0].planner.deadlock.probability",
        ),
        (
            "{type: ipg, solver: {max_iterations: 0}}",
            "agents[0].planner.solver.max_iterations",
        ),
        (
            "{type: ipg, randomize: {safety_distance: [2.0, 1.2]}}",
            "agents[0].planner.randomize.safety_distance",
        ),
    ] {
        let e = with_planner(planner).unwrap_err();
        assert_eq!(e.path, path, "{planner}: {e}");
        assert!(e.line.is_some(), "{planner}: {e}");
    }
    let e = with_planner("{type: ipg, horizon: .nan}").unwrap_err();
    assert!(e.message.contains("non-finite"), "{e}");
    let e = with_planner("{type: ipg, horizn: 20}").unwrap_err();
    assert!(e.message.contains("unknown field `horizn`"), "{e}");
}

#[test]
fn ipg_needs_unicycle_dynamics() {
    let yaml = common::open_scene(
        "",
        "  - {planner: {type: ipg}, dynamics: holonomic, start: {position: [-3, 0]}, goal: {position: [3, 0]}}\n",
    );
    let e = common::scene(&yaml).unwrap_err();
    assert!(e.message.contains("unicycle"), "{e}");
}

#[test]
fn every_strategy_can_be_switched_off() {
    let off = "{type: ipg, multiple_solutions: {enabled: false}, adaptive_safety: {enabled: false}, conservative: {enabled: false}, deadlock: {enabled: false}, route_guidance: false, track_when_alone: false, arrival_distance: 0}";
    let scene = with_planner(off).unwrap();
    let mut sim = scene.simulation().unwrap();
    for _ in 0..30 {
        sim.step();
    }
    let p = sim.last_plan(ipgsim::AgentId(0)).expect("planned");
    assert_eq!(p.diagnostic("candidates"), Some(1.0), "single solution");
}

#[test]
fn ipg_episodes_are_identical_at_one_and_two_threads() {
    let mut scene = Scene::load("scenarios/ipg_hallway.yaml").unwrap();
    scene.settings.max_steps = 150;
    let run = |threads: usize| {
        common::in_pool(threads, || {
            let mut sim = scene.simulation().unwrap();
            let mut bits = Vec::new();
            sim.run(|s| common::push_state_bits(s, &mut bits));
            bits
        })
    };
    let one = run(1);
    // Well into the interaction (the episode may end before max_steps).
    assert!(one.len() >= 100 * 2 * 4, "{} steps", one.len() / 8);
    assert_eq!(one, run(2));
}

#[test]
fn different_seeds_give_different_agents() {
    // Safety distances are drawn per agent from the profile's range.
    let a = Scene::load("scenarios/ipg_hallway.yaml").unwrap();
    let mut b = a.clone();
    b.seed = 99;
    let run = |s: &Scene| {
        let mut sim = s.simulation().unwrap();
        for _ in 0..100 {
            sim.step();
        }
        sim.world().states[0]
    };
    assert_ne!(run(&a), run(&b));
}

#[test]
fn hard_constraints_run_through_the_augmented_lagrangian() {
    let scene =
        with_planner("{type: ipg, hard_constraints: {enabled: true, margin: 0.1}}").unwrap();
    let mut sim = scene.simulation().unwrap();
    sim.run(|_| {});
    assert!(
        sim.events()
            .iter()
            .all(|e| e.kind != ipgsim::sim::EventKind::PlannerError),
        "{:?}",
        sim.events()
    );
    assert!(
        sim.events().iter().all(|e| !e.kind.is_collision()),
        "{:?}",
        sim.events()
    );
    assert!(sim.metrics()[0].min_agent_clearance > 0.0);
    let e =
        with_planner("{type: ipg, hard_constraints: {outer: {outer_iterations: 0}}}").unwrap_err();
    assert_eq!(
        e.path, "agents[0].planner.hard_constraints.outer.outer_iterations",
        "{e}"
    );
}

/// Candidate counts of agent 0's IPG plans over one episode of the two-agent hallway
/// with `multiple_solutions.interval` at `interval` (seconds), and whether it was safe.
fn candidates_with_interval(interval: f64) -> (Vec<f64>, bool) {
    let scene = with_planner(&format!(
        "{{type: ipg, multiple_solutions: {{interval: {interval}}}}}"
    ))
    .unwrap();
    let mut sim = scene.simulation().unwrap();
    let mut counts = Vec::new();
    sim.run(|sim| {
        if let Some(c) = sim
            .last_plan(ipgsim::AgentId(0))
            .and_then(|p| p.diagnostic("candidates"))
        {
            counts.push(c);
        }
    });
    let safe = sim.events().iter().all(|e| !e.kind.is_collision());
    (counts, safe && sim.metrics()[0].reached_step.is_some())
}

#[test]
fn exploring_less_often_solves_the_warm_start_alone_in_between() {
    let (every_step, safe) = candidates_with_interval(0.0);
    assert!(safe);
    let (sparse, safe) = candidates_with_interval(0.5);
    assert!(safe, "the agent still arrives without collision");
    let explorations = |c: &[f64]| c.iter().filter(|&&k| k > 1.0).count();
    assert!(explorations(&every_step) > 0);
    // Between explorations only the warm start is solved, so at most every fifth
    // interacting step of a steady approach explores (plus the forced ones).
    let lone = sparse.iter().filter(|&&k| k == 1.0).count();
    assert!(lone > explorations(&sparse), "{sparse:?}");
    assert!(
        explorations(&sparse) < explorations(&every_step),
        "{sparse:?}"
    );
    let e = with_planner("{type: ipg, multiple_solutions: {interval: -1}}").unwrap_err();
    assert_eq!(
        e.path, "agents[0].planner.multiple_solutions.interval",
        "{e}"
    );
}
