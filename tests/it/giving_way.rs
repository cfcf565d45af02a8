//! Giving way (`give_way`): two IPG agents meet head-on in one lane of the U-turn, one
//! bound for the lane's closed end. Only the other can pass once that one has backed
//! out into the bay, several metres behind it and beyond the game's 6 s view. With
//! giving way both arrive; without it they stand facing each other.

use crate::common::scene;
use ipgsim::sim::Outcome;
use ipgsim::{AgentId, Scene};

/// The U-turn (`scenarios/u_turn.yaml`), one agent in the upper lane heading for the bay
/// and round into the lower lane, the other coming out of the bay toward the upper
/// lane's closed end: `x` is where the second starts.
fn meeting(x: f64) -> Scene {
    scene(&format!(
        "name: u_turn_meeting\ndt: 0.1\nmax_steps: 400\nseed: 0\non_collision: stop\n\
         boundary: {{min: [-6.0, -1.5], max: [6.0, 1.5]}}\n\
         obstacles:\n  - {{shape: rectangle, center: [-1.25, 0.0], size: [9.5, 0.6]}}\n\
         agents:\n\
         \x20 - {{profile: ipg, start: {{position: [-2.0, 0.9], heading: 0.0}}, goal: {{position: [5.2, -1.0]}}}}\n\
         \x20 - {{profile: ipg, start: {{position: [{x}, 0.9], heading: 3.14159}}, goal: {{position: [-5.2, 0.9]}}}}\n"
    ))
    .unwrap()
}

/// Outcomes, collision count and whether each agent ever reported giving way, of `scene`
/// run to its end, seeded `seed`, with `give_way` switched off when `ablate`.
fn run(mut scene: Scene, seed: u64, ablate: bool) -> (Vec<Outcome>, usize, [bool; 2]) {
    scene.set_seed(seed);
    if ablate {
        for a in &mut scene.agents {
            a.planner = a
                .planner
                .without_strategy("give_way")
                .expect("an ipg strategy");
        }
    }
    let mut sim = scene.simulation().unwrap();
    let mut gave_way = [false; 2];
    sim.run(|sim| {
        for (i, g) in gave_way.iter_mut().enumerate() {
            let giving = sim.last_plan(AgentId(i)).is_some_and(|p| {
                p.diagnostics
                    .iter()
                    .any(|&(k, v)| k == "giving_way" && v == 1.0)
            });
            *g |= giving;
        }
    });
    let outcomes = (0..2).map(|i| sim.outcome(AgentId(i))).collect();
    let collisions = sim
        .events()
        .iter()
        .filter(|e| e.kind.is_collision())
        .count();
    (outcomes, collisions, gave_way)
}

#[test]
fn the_agent_bound_for_the_closed_end_backs_out_and_both_arrive() {
    for (x, seed) in [(2.0, 0), (1.0, 1), (2.5, 2)] {
        let (outcomes, collisions, gave_way) = run(meeting(x), seed, false);
        assert_eq!(collisions, 0, "x {x}, seed {seed}");
        assert_eq!(outcomes, [Outcome::Reached; 2], "x {x}, seed {seed}");
        assert_eq!(gave_way, [false, true], "x {x}, seed {seed}: who gave way");
    }
}

#[test]
fn without_giving_way_they_stand_face_to_face() {
    let (outcomes, collisions, _) = run(meeting(2.0), 0, true);
    assert_eq!(collisions, 0);
    assert!(
        outcomes.contains(&Outcome::Timeout),
        "the ablation should not arrive: {outcomes:?}"
    );
}
