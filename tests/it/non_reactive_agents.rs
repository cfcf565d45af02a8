//! Agents known not to react (`blind`): others observe them as such, and an IPG agent
//! imagines them driving their own way along their route, at their speed
//! (`predict_non_reactive`), instead of giving way in its game, which it does for
//! cooperative agents.

use crate::common::{open_scene, scene};
use ipgsim::AgentId;
use ipgsim::dynamics::State;

/// An IPG agent at the origin heading east and, 4 m ahead, `other` coming west at 1 m/s
/// slightly off the line; the IPG agent's `predict_non_reactive` is `predict`.
fn head_on(other: &str, predict: bool) -> String {
    open_scene(
        "",
        &format!(
            "  - {{profile: ipg, planner: {{type: ipg, predict_non_reactive: {predict}}}, start: {{position: [0, 0], heading: 0}}, goal: {{position: [8, 0]}}}}\n\
             \x20 - {{profile: {other}, start: {{position: [4, 0.1], heading: 3.14159, speed: 1.0}}, goal: {{position: [-6, 0.1]}}}}\n"
        ),
    )
}

/// The T-junction of `builtin:t_intersection` (1.2 m passages: the arms along y = 0, the
/// stem up from x = 0) with the given agents.
fn t_junction(agents: &str) -> String {
    format!(
        "name: t\ndt: 0.1\nmax_steps: 300\nboundary: {{min: [-6, -0.6], max: [6, 6]}}\n\
         obstacles:\n\
         \x20 - {{shape: rectangle, center: [-3.3, 3.3], size: [5.4, 5.4]}}\n\
         \x20 - {{shape: rectangle, center: [3.3, 3.3], size: [5.4, 5.4]}}\n\
         agents:\n{agents}"
    )
}

/// The IPG agent's prediction of the other after its first plan: the predicted states.
fn first_prediction(yaml: &str) -> Vec<State> {
    let s = scene(yaml).unwrap();
    let mut sim = s.simulation().unwrap();
    sim.step();
    let plan = sim.last_plan(AgentId(0)).expect("a plan");
    let p = plan
        .predictions
        .iter()
        .find(|p| p.agent == AgentId(1))
        .expect("a prediction of the other");
    p.states.clone()
}

/// How far the predicted states depart from keeping the first one's speed and heading:
/// the largest of the sideways distance from its line (m) and the change of speed (m/s).
fn departure_from_straight(states: &[State]) -> f64 {
    let s0 = states[0];
    let (c, n) = (s0.theta.cos(), s0.theta.sin());
    states
        .iter()
        .map(|s| {
            let sideways = ((s.x - s0.x) * n - (s.y - s0.y) * c).abs();
            sideways.max((s.v - s0.v).abs())
        })
        .fold(0.0, f64::max)
}

#[test]
fn blind_agents_are_observed_as_not_reacting_and_ipg_ones_as_reacting() {
    for (other, reactive) in [("blind", false), ("ipg", true)] {
        let s = scene(&head_on(other, true)).unwrap();
        assert_eq!(s.agents[1].spec.reactive, reactive, "{other}");
        assert!(s.agents[0].spec.reactive);
        let mut sim = s.simulation().unwrap();
        sim.step();
        let seen = sim.observed_agents(AgentId(0)).unwrap();
        let o = seen.iter().find(|o| o.id == AgentId(1)).expect("in view");
        assert_eq!(o.reactive, reactive, "{other}");
    }
}

#[test]
fn ipg_imagines_a_blind_agent_keeping_its_way_and_a_cooperative_one_giving_way() {
    let blind = departure_from_straight(&first_prediction(&head_on("blind", true)));
    let played = departure_from_straight(&first_prediction(&head_on("blind", false)));
    let cooperative = departure_from_straight(&first_prediction(&head_on("ipg", true)));
    assert!(blind < 0.01, "blind agent predicted {blind} m off its way");
    assert!(
        played > 0.08 && cooperative > 0.08,
        "played as cooperative, the other gives way in the game: {played} m, {cooperative} m"
    );
}

#[test]
fn ipg_predicts_a_blind_agent_turning_along_its_route_round_a_corner() {
    // The blind agent comes west along the arms and is bound up the stem; the IPG agent,
    // further west on the arms, sees it. Kept straight, the blind agent would be imagined
    // driving on west through the IPG agent; along its route it turns north into the stem.
    let yaml = t_junction(
        "  - {profile: ipg, start: {position: [-4.5, 0], heading: 0}, goal: {position: [4.5, 0]}}\n\
         \x20 - {profile: blind, start: {position: [2.5, 0], heading: 3.14159, speed: 0.8}, goal: {position: [0, 4.0]}}\n",
    );
    let states = first_prediction(&yaml);
    let last = states.last().unwrap();
    assert!(
        last.y > 1.5 && last.x.abs() < 0.6,
        "predicted to end at {last:?}, not up the stem"
    );
    // Round the corner without cutting through the block (body radius 0.35 m).
    for s in &states {
        let in_block = s.y > 0.6 - 0.3 && s.x.abs() > 0.6 - 0.3;
        assert!(!in_block, "predicted through the block corner at {s:?}");
    }
}

/// The d_safe the IPG agent played its first game with, next to a standing `other`.
fn first_d_safe(other: &str, predict: bool) -> f64 {
    let yaml = open_scene(
        "",
        &format!(
            "  - {{profile: ipg, planner: {{type: ipg, predict_non_reactive: {predict}}}, start: {{position: [0, 0], heading: 0}}, goal: {{position: [8, 0]}}}}\n\
             \x20 - {{profile: {other}, start: {{position: [2.5, 0.1], heading: 3.14159}}, goal: {{position: [-6, 0.1]}}}}\n"
        ),
    );
    let mut sim = scene(&yaml).unwrap().simulation().unwrap();
    sim.step();
    let plan = sim.last_plan(AgentId(0)).expect("a plan");
    plan.diagnostics
        .iter()
        .find(|(name, _)| *name == "d_safe")
        .map(|(_, v)| *v)
        .expect("a d_safe diagnostic")
}

#[test]
fn the_distance_kept_from_an_agent_known_not_to_react_is_not_shrunk_when_slow() {
    // Everyone stands at the start: adaptive safety shrinks d_safe for an imagined
    // compromise with a cooperative player, but a blind agent makes none.
    let with_blind = first_d_safe("blind", true);
    let with_ipg = first_d_safe("ipg", true);
    assert!(
        with_blind > with_ipg + 0.1,
        "blind {with_blind} vs cooperative {with_ipg}"
    );
    // Played as a cooperative player (the paper's way), it is shrunk the same.
    let played = first_d_safe("blind", false);
    assert!((played - with_ipg).abs() < 1e-12, "{played} vs {with_ipg}");
}
