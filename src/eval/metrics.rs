//! Per-agent metrics of one episode, computed from its recorded states (definitions in
//! `docs/metrics.md`).

use serde::{Deserialize, Serialize};

use crate::geometry::Vec2;
use crate::scene::Scene;
use crate::sim::{AgentStatus, EventKind, Outcome, Simulation};

/// Thresholds of the metrics. Defaults are documented in `docs/metrics.md`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MetricSettings {
    /// An active agent slower than this is stalled (m/s). Default 0.05.
    pub stall_speed: f64,
    /// Length of the deadlock window (s). Default 3.0.
    pub deadlock_window: f64,
    /// An active agent that moved less than this over a whole window is deadlocked (m).
    /// Default 0.1.
    pub deadlock_displacement: f64,
}

impl Default for MetricSettings {
    fn default() -> Self {
        Self {
            stall_speed: 0.05,
            deadlock_window: 3.0,
            deadlock_displacement: 0.1,
        }
    }
}

/// One recorded state of one agent.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Sample {
    position: Vec2,
    velocity: Vec2,
    active: bool,
}

/// The states of every agent after every step (row 0: the start).
#[derive(Debug, Clone, Default)]
pub struct Track {
    rows: Vec<Vec<Sample>>,
}

impl Track {
    /// Appends the simulation's current states.
    pub fn record(&mut self, sim: &Simulation) {
        let w = sim.world();
        self.rows.push(
            w.states
                .iter()
                .zip(&w.status)
                .map(|(s, st)| Sample {
                    position: s.position(),
                    velocity: s.velocity(),
                    active: *st == AgentStatus::Active,
                })
                .collect(),
        );
    }

    /// Agent `i`'s recorded positions, one per recorded step.
    pub fn positions(&self, i: usize) -> Vec<[f64; 2]> {
        self.rows
            .iter()
            .map(|row| [row[i].position.x, row[i].position.y])
            .collect()
    }
}

/// One agent's result in an episode (a field of each line of `episodes.jsonl`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AgentResult {
    /// The agent's name in the scene.
    pub name: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    /// The profile it came from, if any.
    pub profile: Option<String>,
    /// Planner type, e.g. `ipg`.
    pub planner: String,
    /// How its episode ended.
    pub outcome: Outcome,
    /// Seconds from the start to the goal.
    pub time_to_goal: Option<f64>,
    /// Seconds the same agent needs alone in the same scene.
    pub time_alone: Option<f64>,
    /// `time_to_goal - time_alone` (s): the price of interaction.
    pub extra_time: Option<f64>,
    /// Distance travelled (m).
    pub path_length: f64,
    /// Shortest obstacle-free route from start to goal (m).
    pub route_length: f64,
    /// `route_length / path_length` for agents that reached their goal (1 = no detour).
    pub path_efficiency: Option<f64>,
    /// Smallest surface-to-surface distance to another agent (m; negative = overlap).
    pub min_agent_clearance: Option<f64>,
    /// Smallest distance from the body to an obstacle or the boundary (m).
    pub min_obstacle_clearance: Option<f64>,
    /// Seconds active and slower than `stall_speed`.
    pub stalled_time: f64,
    /// Separate stretches of time in which the agent, active, moved less than
    /// `deadlock_displacement` over a whole `deadlock_window`.
    pub deadlock_windows: u32,
    /// Seconds inside such stretches.
    pub deadlock_time: f64,
    /// Root mean square of the jerk (m/s^3) while active.
    pub jerk_rms: Option<f64>,
    /// Steps at which its planner returned an error.
    pub planner_errors: u64,
    /// Average displacement error against the recorded track (m), when the episode
    /// replays a recording (`ipgsim eval --recording`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ade: Option<f64>,
    /// Final displacement error against the recorded track (m), likewise.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fde: Option<f64>,
    /// At the agent's first collision with another agent: its speed toward that agent
    /// (m/s) in the state that shows the contact. Above `stall_speed` it drove into the
    /// other; at or below, it stood or was moving away, and the other ran into it. None
    /// without a collision with an agent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub impact_speed: Option<f64>,
}

fn finite(x: f64) -> Option<f64> {
    x.is_finite().then_some(x)
}

/// Every agent's result. `time_alone[i]` is agent `i`'s time to goal alone, if measured.
pub fn agent_results(
    scene: &Scene,
    sim: &Simulation,
    track: &Track,
    time_alone: &[Option<f64>],
    settings: &MetricSettings,
) -> Vec<AgentResult> {
    let dt = sim.settings().dt;
    let window = ((settings.deadlock_window / dt).round() as usize).max(1);
    scene
        .agents
        .iter()
        .enumerate()
        .map(|(i, a)| {
            let m = sim.metrics()[i];
            let samples: Vec<Sample> = track.rows.iter().map(|r| r[i]).collect();
            let stalled = samples
                .iter()
                .filter(|s| s.active && s.velocity.norm() < settings.stall_speed)
                .count();
            let (mut windows, mut stuck_steps, mut in_window) = (0u32, 0usize, false);
            for k in 0..samples.len() {
                let stuck = k >= window
                    && samples[k].active
                    && (samples[k].position - samples[k - window].position).norm()
                        < settings.deadlock_displacement;
                if stuck {
                    stuck_steps += 1;
                    if !in_window {
                        windows += 1;
                    }
                }
                in_window = stuck;
            }
            let mut jerk2 = 0.0;
            let mut jerks = 0usize;
            for k in 0..samples.len().saturating_sub(3) {
                if samples[k..k + 3].iter().all(|s| s.active) {
                    let (v0, v1, v2) = (
                        samples[k].velocity,
                        samples[k + 1].velocity,
                        samples[k + 2].velocity,
                    );
                    let j = (v2 - 2.0 * v1 + v0) / (dt * dt * dt);
                    jerk2 += j.norm_squared();
                    jerks += 1;
                }
            }
            let impact_speed = impact_speed(sim, track, i);
            let start = samples.first().map_or(Vec2::zeros(), |s| s.position);
            let route_length = route_length(scene, start, a.spec.goal.position(), a.spec.radius);
            let outcome = sim.outcome(a.spec.id);
            // From its entry: the time it took, not the time it arrived.
            let time_to_goal = m
                .reached_step
                .map(|s| s.saturating_sub(a.spec.enter_step) as f64 * dt);
            let alone = time_alone.get(i).copied().flatten();
            AgentResult {
                name: a.spec.name.clone(),
                profile: a.profile.clone(),
                planner: a.planner_type().to_string(),
                outcome,
                time_to_goal,
                time_alone: alone,
                extra_time: time_to_goal.zip(alone).map(|(t, t0)| t - t0),
                path_length: m.path_length,
                route_length,
                path_efficiency: (outcome == Outcome::Reached && m.path_length > 0.0)
                    .then(|| route_length / m.path_length),
                min_agent_clearance: finite(m.min_agent_clearance),
                min_obstacle_clearance: finite(m.min_obstacle_clearance),
                stalled_time: stalled as f64 * dt,
                deadlock_windows: windows,
                deadlock_time: stuck_steps as f64 * dt,
                jerk_rms: (jerks > 0).then(|| (jerk2 / jerks as f64).sqrt()),
                planner_errors: m.planner_errors,
                ade: None,
                fde: None,
                impact_speed,
            }
        })
        .collect()
}

/// Agent `i`'s speed toward the other agent of its first agent collision, from the
/// recorded states of the step that detected it.
fn impact_speed(sim: &Simulation, track: &Track, i: usize) -> Option<f64> {
    let e = sim
        .events()
        .iter()
        .find(|e| e.kind == EventKind::AgentCollision && e.agents.iter().any(|a| a.0 == i))?;
    let j = e.agents.iter().find(|a| a.0 != i)?.0;
    let row = track.rows.get(usize::try_from(e.step).ok()?)?;
    let (me, other) = (row.get(i)?, row.get(j)?);
    let towards = other.position - me.position;
    let d = towards.norm();
    // Coincident centres give no direction: all of the speed counts.
    Some(if d > 0.0 {
        me.velocity.dot(&towards) / d
    } else {
        me.velocity.norm()
    })
}

/// Length of the shortest route around obstacles for a body of radius `r` (m).
fn route_length(scene: &Scene, start: Vec2, goal: Vec2, r: f64) -> f64 {
    let route = crate::route::plan_route(&scene.map, start, goal, r + 0.05, r);
    let mut len = 0.0;
    let mut at = start;
    for p in route {
        len += (p - at).norm();
        at = p;
    }
    len
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every agent's result of one episode of the scene `yaml`, without solo runs.
    fn results_of(yaml: &str) -> Vec<AgentResult> {
        let scene = Scene::from_yaml(yaml, "s.yaml", None).unwrap();
        let mut sim = scene.simulation().unwrap();
        let mut track = Track::default();
        track.record(&sim);
        sim.run(|s| track.record(s));
        let alone = vec![None; scene.agents.len()];
        agent_results(&scene, &sim, &track, &alone, &MetricSettings::default())
    }

    /// A blind walker runs into an agent that stands on its goal: the walker struck it,
    /// the stander did not.
    #[test]
    fn impact_speed_tells_who_ran_into_whom() {
        let r = results_of(
            "name: s\non_collision: stop\nboundary: {min: [-5, -2], max: [5, 2]}\nagents:\n  - {name: walker, profile: blind, start: {position: [-3, 0]}, goal: {position: [4, 0]}}\n  - {name: stander, profile: blind, start: {position: [1, 0]}, goal: {position: [1, 0]}}\n",
        );
        assert_eq!(r[0].outcome, Outcome::Collided);
        let (walker, stander) = (r[0].impact_speed.unwrap(), r[1].impact_speed.unwrap());
        assert!(walker > 0.5, "the walker drove on at {walker} m/s");
        assert!(stander.abs() < 1e-12, "the stander stood: {stander} m/s");
        // Without a collision there is no impact speed.
        let r = results_of(
            "name: a\nboundary: {min: [-5, -2], max: [5, 2]}\nagents:\n  - {profile: blind, start: {position: [-3, 0]}, goal: {position: [4, 0]}}\n",
        );
        assert_eq!(r[0].outcome, Outcome::Reached);
        assert_eq!(r[0].impact_speed, None);
    }
}
