//! Regression (issue 6, found by `ipgsim eval`): an IPG agent with nobody moving around
//! followed its route with the route follower, which ignores agents, and ran into agents
//! standing at their goals. 3 of 40 random three-agent hallway episodes ended so.

mod common;

use ipgsim::sim::Outcome;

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
