//! Routes around static obstacles: small maps and large ones, thin walls, start and goal
//! in one coarse cell.

use crate::common;
use ipgsim::AgentId;
use ipgsim::sim::{EndReason, EventKind, Outcome};

#[test]
fn start_and_goal_in_one_coarse_cell_behind_a_wall() {
    // 4 km wide map: route cells are 10 m; start and goal share a cell, a box between.
    let yaml = "name: big\nboundary: {min: [-2000, -2000], max: [2000, 2000]}\nobstacles:\n  - {shape: rectangle, center: [5, 5], size: [2, 2]}\nagents:\n  - {profile: blind, start: {position: [1, 5]}, goal: {position: [9, 5]}}\n";
    let mut sim = common::scene(yaml).unwrap().simulation().unwrap();
    let end = sim.run(|_| {});
    assert!(
        sim.events()
            .iter()
            .all(|e| e.kind != EventKind::PlannerError),
        "{:?}",
        sim.events()
    );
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
