//! Episode outputs: trajectory CSV, episode JSON, SVG picture, replays (`replay/`).
//!
//! Every file is written whole or not at all: content goes to a temporary file
//! beside the target, which is renamed over it only once complete.

pub mod eval_replays;
pub mod fit_svg;
pub mod gif;
pub mod mcap;
pub mod raster;
pub mod replay;
mod svg;

pub use crate::fsio::{AtomicFile, Staged, commit_all, stage_bytes, write_atomic};
pub use svg::render_svg;

use std::io::Write;
use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::agent::AgentId;
use crate::scene::Scene;
use crate::sim::{EndReason, Event, Outcome, Simulation};

/// `s` with `& < > "` escaped, for HTML and SVG text and attribute values.
pub fn escape_markup(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// The header of `trajectory.csv`.
pub const TRAJECTORY_HEADER: &str = "step,time,agent,name,x,y,theta,v,vx,vy,status";

/// Streams one CSV row per agent per step to `trajectory.csv` (memory O(agents)).
pub struct TrajectoryRecorder {
    csv: AtomicFile,
}

impl TrajectoryRecorder {
    /// Records to `csv`, starting with the initial state.
    pub fn new(csv: &Path, sim: &Simulation) -> std::io::Result<Self> {
        let mut csv = AtomicFile::create(csv)?;
        writeln!(csv, "{TRAJECTORY_HEADER}")?;
        let mut r = Self { csv };
        r.record(sim)?;
        Ok(r)
    }

    /// Records the current step.
    pub fn record(&mut self, sim: &Simulation) -> std::io::Result<()> {
        let w = sim.world();
        let t = sim.time();
        // Removed agents keep their rows (last position, status `removed`).
        for (i, a) in w.agents.iter().enumerate() {
            let s = w.states[i];
            let vel = s.velocity();
            writeln!(
                self.csv,
                "{},{},{},{},{},{},{},{},{},{},{}",
                w.step,
                t,
                a.id,
                csv_field(&a.name),
                s.x,
                s.y,
                s.theta,
                s.v,
                vel.x,
                vel.y,
                w.status[i].name()
            )?;
        }
        Ok(())
    }

    /// Completes the CSV file.
    pub fn finish(self) -> std::io::Result<()> {
        self.csv.commit()
    }

    /// Completes the CSV file under its temporary name, to be renamed into place with the
    /// run's other outputs ([`commit_all`]).
    pub fn finish_staged(self) -> std::io::Result<Staged> {
        self.csv.stage()
    }
}

fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// One agent's result in `episode.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AgentReport {
    /// The agent's index in the scene.
    pub id: AgentId,
    /// The agent's name.
    pub name: String,
    /// Planner type, e.g. `blind`.
    pub planner: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    /// The profile it came from, if any.
    pub profile: Option<String>,
    /// How its episode ended.
    pub outcome: Outcome,
    /// Seconds from the start to reaching the goal (null if never reached).
    pub time_to_goal: Option<f64>,
    /// Distance travelled (m).
    pub path_length: f64,
    /// Smallest clearance to any agent, obstacle or the boundary (m; negative = overlap;
    /// null if nothing was ever near).
    pub min_clearance: Option<f64>,
    /// Smallest surface-to-surface distance to another agent (m; negative = overlap; null if
    /// none was ever near).
    pub min_agent_clearance: Option<f64>,
    /// Smallest distance from the body to an obstacle or the boundary (m; negative = overlap).
    pub min_obstacle_clearance: Option<f64>,
    /// Steps at which its planner returned an error.
    pub planner_errors: u64,
}

/// `episode.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EpisodeReport {
    /// The scene's name.
    pub scene: String,
    /// Where the scene was read from (a path, or `builtin:NAME`).
    pub source: String,
    /// The scene's seed.
    pub seed: u64,
    /// Step length (s).
    pub dt: f64,
    /// Steps simulated.
    pub steps: u64,
    /// Simulated seconds.
    pub time: f64,
    /// Why the episode ended (`max_steps` if it was stopped before an end).
    pub end_reason: EndReason,
    /// Per-agent results, in agent order.
    pub agents: Vec<AgentReport>,
    /// Every event of the episode (collisions, goals reached, planner errors, ...), in order.
    pub events: Vec<Event>,
}

fn finite(x: f64) -> Option<f64> {
    x.is_finite().then_some(x)
}

impl EpisodeReport {
    /// Summarises a finished (or stopped) simulation of `scene`.
    pub fn new(scene: &Scene, sim: &Simulation) -> Self {
        let dt = sim.settings().dt;
        let agents = scene
            .agents
            .iter()
            .map(|a| {
                let m = sim.metrics()[a.spec.id.0];
                AgentReport {
                    id: a.spec.id,
                    name: a.spec.name.clone(),
                    planner: a.planner_type().to_string(),
                    profile: a.profile.clone(),
                    outcome: sim.outcome(a.spec.id),
                    // From its entry: the time it took, not the time it arrived.
                    time_to_goal: m
                        .reached_step
                        .map(|s| s.saturating_sub(a.spec.enter_step) as f64 * dt),
                    path_length: m.path_length,
                    min_clearance: finite(m.min_clearance()),
                    min_agent_clearance: finite(m.min_agent_clearance),
                    min_obstacle_clearance: finite(m.min_obstacle_clearance),
                    planner_errors: m.planner_errors,
                }
            })
            .collect();
        Self {
            scene: scene.name.clone(),
            source: scene.source.clone(),
            seed: scene.seed,
            dt,
            steps: sim.world().step,
            time: sim.time(),
            end_reason: sim.end_reason().unwrap_or(EndReason::MaxSteps),
            agents,
            events: sim.events().to_vec(),
        }
    }

    /// A plain-text table, one row per agent.
    pub fn summary_table(&self) -> String {
        let mut rows = vec![[
            "id".to_string(),
            "name".into(),
            "planner".into(),
            "outcome".into(),
            "time_to_goal_s".into(),
            "path_m".into(),
            "min_clearance_m".into(),
        ]];
        let opt = |x: Option<f64>, p: usize| x.map(|v| format!("{v:.p$}")).unwrap_or("-".into());
        for a in &self.agents {
            rows.push([
                a.id.to_string(),
                a.name.clone(),
                a.planner.clone(),
                a.outcome.name().to_string(),
                opt(a.time_to_goal, 1),
                format!("{:.2}", a.path_length),
                opt(a.min_clearance, 3),
            ]);
        }
        let widths: Vec<usize> = (0..7)
            .map(|c| rows.iter().map(|r| r[c].chars().count()).max().unwrap_or(0))
            .collect();
        let mut out = String::new();
        for r in &rows {
            let line: Vec<String> = r
                .iter()
                .zip(&widths)
                // By hand: `format!`'s width is limited to u16::MAX (a panic beyond), and
                // an agent's name can be longer.
                .map(|(cell, &w)| {
                    let mut c = cell.clone();
                    c.extend(std::iter::repeat_n(
                        ' ',
                        w.saturating_sub(cell.chars().count()),
                    ));
                    c
                })
                .collect();
            out.push_str(line.join("  ").trim_end());
            out.push('\n');
        }
        let collisions = self.events.iter().filter(|e| e.kind.is_collision()).count();
        out.push_str(&format!(
            "{} steps ({:.1} s), ended: {}, collision events: {collisions}\n",
            self.steps,
            self.time,
            self.end_reason.name()
        ));
        out
    }
}
