//! Routes around static obstacles: small maps and large ones, thin walls, start and goal
//! in one coarse cell.

use crate::common;
use ipgsim::AgentId;
use ipgsim::sim::{EndReason, EventKind, Outcome};

fn assert_no_planner_error(sim: &ipgsim::Simulation) {
    assert!(
        sim.events()
            .iter()
            .all(|e| e.kind != EventKind::PlannerError),
        "{:?}",
        sim.events()
    );
}

#[test]
fn start_and_goal_in_one_coarse_cell_behind_a_wall() {
    // 4 km wide map: route cells are 10 m; start and goal share a cell, a box between.
    let yaml = "name: big\nboundary: {min: [-2000, -2000], max: [2000, 2000]}\nobstacles:\n  - {shape: rectangle, center: [5, 5], size: [2, 2]}\nagents:\n  - {profile: blind, start: {position: [1, 5]}, goal: {position: [9, 5]}}\n";
    let mut sim = common::scene(yaml).unwrap().simulation().unwrap();
    let end = sim.run(|_| {});
    assert_no_planner_error(&sim);
    assert_eq!(end, EndReason::AllDone, "{:?}", sim.events());
    assert_eq!(sim.outcome(AgentId(0)), Outcome::Reached);
}

#[test]
fn routes_on_large_maps_do_not_cut_through_thin_walls() {
    let yaml = "name: thin\nboundary: {min: [-500, -500], max: [500, 500]}\nobstacles:\n  - {shape: rectangle, center: [0.6, 0], size: [0.05, 20]}\nagents:\n  - {profile: blind, start: {position: [-5, 0]}, goal: {position: [5, 0]}}\n";
    let mut sim = common::scene(yaml).unwrap().simulation().unwrap();
    let end = sim.run(|_| {});
    assert_eq!(end, EndReason::AllDone, "{:?}", sim.events());
    assert_eq!(sim.outcome(AgentId(0)), Outcome::Reached);
}

/// A scene of one agent (`agent`: its profile and overrides)  crossing from x = -8 to x = 8 past a 20 m wall (1 m
/// thick, across the straight line) on a square map `side` metres wide.
fn wall_on_a_map(side: f64, agent: &str) -> String {
    let h = 0.5 * side;
    format!(
        "name: wall\nmax_steps: 600\nboundary: {{min: [{}, {}], max: [{h}, {h}]}}\nobstacles:\n  - {{shape: rectangle, center: [0, 0], size: [1, 20]}}\nagents:\n  - {{profile: {agent}, start: {{position: [-8, 0.5]}}, goal: {{position: [8, 0.5]}}}}\n",
        -h, -h
    )
}

#[test]
fn routes_round_a_wall_are_found_at_any_map_size() {
    // The wall's ends lie outside the first search rectangle, and a grid over the whole
    // map has cells of 25 m (10 km) or 2.5 km (1000 km): the search must widen its
    // rectangle, not coarsen its cells.
    for side in [40.0, 10_000.0, 1.0e6] {
        for agent in [
            "blind",
            "ipg",
            "orca_holonomic, planner: {type: orca, follow_route: true}",
        ] {
            let yaml = wall_on_a_map(side, agent);
            let mut sim = common::scene(&yaml).unwrap().simulation().unwrap();
            let end = sim.run(|_| {});
            assert_eq!(
                (end, sim.outcome(AgentId(0))),
                (EndReason::AllDone, Outcome::Reached),
                "{agent} on a {side} m map: {:?}",
                sim.events()
            );
            assert_no_planner_error(&sim);
        }
    }
}
