//! Perception: range, line of sight, rear occlusion, per-agent fields, and the k-nearest
//! search that must give exactly the first k of the full observation.

use crate::common;
use ipgsim::AgentId;
use ipgsim::Control;
use ipgsim::planner::{
    BuildContext, ConfigError, Observation, Plan, Planner, PlannerConfig, PlannerError,
};
use ipgsim::sim::{AgentStatus, EventKind};
use serde::{Deserialize, Serialize};

#[test]
fn perception_range_line_of_sight_and_rear_occlusion() {
    // ego at the origin facing +x; a: ahead 3 m; b: behind 3 m; c: behind 0.8 m;
    // d: ahead but behind a wall; e: ahead 12 m (out of range).
    let yaml = common::open_scene(
        "obstacles:\n  - {shape: rectangle, center: [0, 4], size: [4, 0.5]}\nperception: {range: 10, behind_radius: 1.0}",
        "  - {name: ego, profile: blind, start: {position: [0, 0], heading: 0}, goal: {position: [9, 0]}}
  - {name: a, profile: blind, start: {position: [3, 0]}, goal: {position: [4, 0]}}
  - {name: b, profile: blind, start: {position: [-3, 0]}, goal: {position: [-4, 0]}}
  - {name: c, profile: blind, start: {position: [-0.8, -0.1]}, goal: {position: [-0.8, -2]}}
  - {name: d, profile: blind, start: {position: [0.5, 7]}, goal: {position: [0.5, 8]}}
  - {name: e, profile: blind, start: {position: [12, 0]}, goal: {position: [13, 0]}}
",
    )
    .replace("[-10, -10], max: [10, 10]", "[-15, -15], max: [15, 15]");
    let sim = common::scene(&yaml).unwrap().simulation().unwrap();
    let seen: Vec<usize> = sim
        .observed_agents(AgentId(0))
        .unwrap()
        .iter()
        .map(|o| o.id.0)
        .collect();
    assert_eq!(seen, vec![3, 1], "c (close behind) then a; not b, d, e");

    // Switch both occlusion rules off: b and d become visible too.
    let yaml = yaml.replace(
        "perception: {range: 10, behind_radius: 1.0}",
        "perception: {range: 10, line_of_sight: false, rear_occlusion: false}",
    );
    let sim = common::scene(&yaml).unwrap().simulation().unwrap();
    let seen: Vec<usize> = sim
        .observed_agents(AgentId(0))
        .unwrap()
        .iter()
        .map(|o| o.id.0)
        .collect();
    assert_eq!(seen, vec![3, 1, 2, 4]);
}

#[test]
fn a_huge_perception_range_neither_panics_nor_hangs() {
    let yaml = common::open_scene(
        "perception: {range: 1.0e21}",
        "  - {profile: blind, start: {position: [-5, 0]}, goal: {position: [5, 0]}}\n  - {profile: blind, start: {position: [5, 1]}, goal: {position: [-5, 1]}}\n",
    );
    let mut sim = common::scene(&yaml).unwrap().simulation().unwrap();
    assert_eq!(sim.observed_agents(AgentId(0)).unwrap().len(), 1);
    sim.run(|_| {});
    assert!(sim.world().step > 0);
}

#[test]
fn agent_perception_changes_single_fields() {
    let yaml = common::open_scene(
        "perception: {line_of_sight: false, range: 3}",
        "  - {profile: blind, perception: {range: 5}, start: {position: [0, 0]}, goal: {position: [3, 0]}}\n",
    );
    let scene = common::scene(&yaml).unwrap();
    let p = scene.agents[0].spec.perception;
    assert_eq!(p.range, 5.0);
    assert!(!p.line_of_sight, "kept from the scene");
}

/// Records what it observes; drives in circles of different radii so the crowd mixes.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct RecorderConfig {
    k: usize,
    turn: f64,
}

struct Recorder {
    k: usize,
    turn: f64,
}

type Seen = Vec<(u64, AgentId, Vec<(AgentId, [u64; 2])>)>;
static SEEN: std::sync::Mutex<Seen> = std::sync::Mutex::new(Vec::new());

#[typetag::serde(name = "test_recorder")]
impl PlannerConfig for RecorderConfig {
    fn build(&self, _: &BuildContext<'_>) -> Result<Box<dyn Planner>, ConfigError> {
        Ok(Box::new(Recorder {
            k: self.k,
            turn: self.turn,
        }))
    }
}

impl Planner for Recorder {
    fn plan(&mut self, obs: &Observation<'_>) -> Result<Plan, PlannerError> {
        let seen = obs
            .others
            .iter()
            .map(|o| (o.id, [o.velocity.x.to_bits(), o.velocity.y.to_bits()]))
            .collect();
        SEEN.lock().unwrap().push((obs.step, obs.ego.id, seen));
        let a = if obs.ego.state.v < 0.8 { 0.5 } else { 0.0 };
        Ok(Plan::control(Control::Unicycle { a, w: self.turn }))
    }
    fn max_observed(&self) -> Option<usize> {
        Some(self.k)
    }
}

/// A planner that reads only the k nearest gets exactly the first k of the full
/// observation, with the observed velocities, while the crowd mixes (the search for the
/// k nearest is bounded by last step's k at their new positions and widens when turning
/// or an obstacle hides some of them: it must never change the answer).
#[test]
fn the_k_nearest_are_the_first_k_of_everything_observed() {
    // In the open; with a block in the middle that hides agents from one another; and
    // with every fifth agent leaving the scene at a goal near its start.
    for (extra, leaving) in [
        ("on_collision: continue", false),
        (
            "on_collision: continue\nobstacles:\n  - {shape: rectangle, center: [0, 0], size: [3, 0.6]}",
            false,
        ),
        ("on_collision: continue\non_goal: remove", true),
    ] {
        k_nearest_match_the_full_observation(extra, leaving);
    }
}

fn k_nearest_match_the_full_observation(extra: &str, leaving: bool) {
    SEEN.lock().unwrap().clear();
    let mut agents = String::new();
    for i in 0..48 {
        let (x, y) = (-7.0 + 2.0 * (i % 8) as f64, -6.0 + 2.4 * (i / 8) as f64);
        let (turn, k) = (0.2 + 0.05 * (i % 7) as f64, 1 + i % 6);
        let heading = (0.7 * i as f64).rem_euclid(std::f64::consts::TAU);
        // 0.3 to 1.2 m ahead of a 0.25 m tolerance, so that they leave at different steps
        // (none exactly on the tolerance at the start, where rounding would decide).
        let ahead = 0.3 + 0.1 * (i % 10) as f64;
        let goal = if leaving && i % 5 == 0 {
            format!(
                "{{position: [{}, {}], tolerance: 0.25}}",
                x + ahead * heading.cos(),
                y + ahead * heading.sin()
            )
        } else {
            "{position: [9.5, 9.5]}".to_string()
        };
        agents.push_str(&format!(
            "  - {{planner: {{type: test_recorder, k: {k}, turn: {turn}}}, start: {{position: [{x}, {y}], heading: {heading}}}, goal: {goal}}}\n"
        ));
    }
    let yaml = common::open_scene(extra, &agents);
    let mut sim = common::scene(&yaml).unwrap().simulation().unwrap();
    let (mut compared, mut deciding) = (0, 0);
    for _ in 0..60 {
        let step = sim.world().step;
        deciding += sim
            .world()
            .status
            .iter()
            .filter(|&&s| s == AgentStatus::Active)
            .count();
        let expected: Vec<Vec<(AgentId, [u64; 2])>> = (0..48)
            .map(|i| {
                let k = 1 + i % 6;
                let all = sim.observed_agents(AgentId(i)).unwrap();
                all.iter()
                    .take(k)
                    .map(|o| {
                        let v = o.state.velocity();
                        (o.id, [v.x.to_bits(), v.y.to_bits()])
                    })
                    .collect()
            })
            .collect();
        sim.step();
        let seen = SEEN.lock().unwrap();
        for (s, id, got) in seen.iter().filter(|e| e.0 == step) {
            assert_eq!(got, &expected[id.0], "agent {} at step {s}", id.0);
            compared += 1;
        }
    }
    assert_eq!(compared, deciding, "every deciding agent was compared");
    let left: std::collections::BTreeSet<_> = sim
        .events()
        .iter()
        .filter(|e| e.kind == EventKind::GoalReached)
        .map(|e| e.step)
        .collect();
    if leaving {
        assert!(
            left.iter().filter(|&&s| s > 0).count() >= 2,
            "agents left at several steps during the run: {left:?}"
        );
    } else {
        assert_eq!(compared, 48 * 60);
    }
}
