//! Replays: an episode's frames (every agent's state at every step), its map, agents and
//! events, and optionally what each planner returned at each step (own plan, predictions
//! of others, diagnostics, status). One [`Replay`] value feeds `replay.html`, the GIF
//! renderer and the MCAP export.
//!
//! Files: `record` ([`FrameRecorder`], [`PlanRecorder`]: read a running simulation, change
//! nothing), `frames` ([`FrameSource`]: frames from memory or from the [`FrameSpool`] a run
//! streams them into), `container` (the safetensors layout of `plans.safetensors` and of the data
//! inside `replay.html`), `html` (the self-contained viewer page), `load` (a replay back
//! from a run's folder).

mod container;
mod frames;
mod html;
mod load;
mod record;

pub use container::{
    ContainerError, PLANS_FILE, plans_bytes, read_plans, read_replay, replay_bytes, write_plans,
    write_replay,
};
pub use frames::{FrameSource, FrameSpool, SpooledFrames, for_each_path, path_steps};
pub use html::{REPLAY_FILE, replay_from_html, replay_html, write_replay_html};
pub use load::{LoadError, load_dir, replay_page};
pub use record::{FrameRecorder, PlanRecorder};

use serde::{Deserialize, Serialize};

use crate::geometry::{Aabb, Shape};
use crate::output::EpisodeReport;
use crate::scene::Scene;
use crate::sim::{AgentStatus, Event};

/// The replay format's version (in the `replay` metadata).
pub const REPLAY_VERSION: u32 = 1;

/// Units per metre, radian and metre per second of the frames' `x, y, theta, v`: the
/// frames are kept on this grid (1 mm, 0.1 mrad, 1 mm/s), which lets the page store them
/// as small integer deltas that compress ~6x better than raw `f32`.
pub const STATE_SCALE: [f64; 4] = [1000.0, 1000.0, 10000.0, 1000.0];

/// An obstacle as drawn: a disc or a convex polygon (rectangles become polygons).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "shape", rename_all = "snake_case")]
pub enum ReplayShape {
    /// A disc.
    Circle {
        /// Centre `[x, y]` (m).
        center: [f64; 2],
        /// Radius (m).
        radius: f64,
    },
    /// A convex polygon, counter-clockwise.
    Polygon {
        /// Vertices `[x, y]` (m).
        vertices: Vec<[f64; 2]>,
    },
}

/// One obstacle of the map.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ReplayObstacle {
    /// Its label in the scene file.
    pub name: Option<String>,
    /// Its shape.
    #[serde(flatten)]
    pub shape: ReplayShape,
}

/// A named zone of the scene (start and goal regions of sampled configurations).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ReplayZone {
    /// Its name.
    pub name: String,
    /// Lower-left corner (m).
    pub min: [f64; 2],
    /// Upper-right corner (m).
    pub max: [f64; 2],
}

/// One agent of the episode.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ReplayAgent {
    /// Index in the scene.
    pub id: usize,
    /// Its name.
    pub name: String,
    /// Planner type (`ipg`, `orca`, `blind`, `external`, a plugin's name).
    pub planner: String,
    /// The profile it came from.
    pub profile: Option<String>,
    /// Body radius (m).
    pub radius: f64,
    /// Goal position (m).
    pub goal: [f64; 2],
    /// Goal tolerance (m).
    pub goal_tolerance: f64,
    /// How its episode ended (`reached`, `collided`, `timeout`, ...).
    pub outcome: String,
}

/// Everything about a replay but its arrays (JSON in the container's metadata).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ReplayMeta {
    /// Always `ipgsim-replay`.
    pub format: String,
    /// [`REPLAY_VERSION`].
    pub version: u32,
    /// The scene's name.
    pub scene: String,
    /// Where the scene was read from.
    pub source: String,
    /// The scene's description.
    pub description: Option<String>,
    /// The scene's seed.
    pub seed: u64,
    /// Step length (s).
    pub dt: f64,
    /// Steps simulated (frames = steps + 1).
    pub steps: u64,
    /// Why the episode ended.
    pub end_reason: String,
    /// The boundary rectangle.
    pub boundary: Aabb,
    /// Obstacles in scene order.
    pub obstacles: Vec<ReplayObstacle>,
    /// Zones by name.
    pub zones: Vec<ReplayZone>,
    /// Agents in scene order.
    pub agents: Vec<ReplayAgent>,
    /// Every event, in order.
    pub events: Vec<Event>,
    /// Diagnostic names (indexed by [`PlanRecord::diagnostics`]).
    pub diagnostics: Vec<String>,
    /// Status words (indexed by [`PlanRecord::status`]).
    pub statuses: Vec<String>,
    /// True when plans were recorded.
    pub has_plans: bool,
    /// [`STATE_SCALE`]: units per metre, radian, metre per second of `states_delta`.
    pub state_scale: [f64; 4],
}

/// What one agent's planner returned at one step.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct PlanRecord {
    /// The frame it planned from (its trajectory starts at that frame's state).
    pub step: u32,
    /// The agent.
    pub agent: u32,
    /// Index into [`PlanLog::statuses`].
    pub status: Option<u32>,
    /// `(index into PlanLog::diagnostics, value)`.
    pub diagnostics: Vec<(u16, f32)>,
    /// The planned own trajectory, `(x, y, theta, v)` per planner step.
    pub trajectory: Vec<[f32; 4]>,
    /// Predicted trajectories of others: `(agent, states)`.
    pub predictions: Vec<(u32, Vec<[f32; 4]>)>,
}

/// The plans of an episode, sorted by step then agent, with their interned names.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct PlanLog {
    /// Diagnostic names in first-seen order.
    pub diagnostics: Vec<String>,
    /// Status words in first-seen order.
    pub statuses: Vec<String>,
    /// The records.
    pub records: Vec<PlanRecord>,
}

/// A whole episode, ready to view, render or export.
#[derive(Debug, Clone, PartialEq)]
pub struct Replay {
    /// Map, agents, events, names.
    pub meta: ReplayMeta,
    /// `(x, y, theta, v)` of agent `a` at frame `f` at `f * agents + a`, on the grid of
    /// [`STATE_SCALE`].
    pub states: Vec<[f32; 4]>,
    /// [`status_code`] of agent `a` at frame `f`, same layout.
    pub status: Vec<u8>,
    /// The recorded plans (empty when not recorded).
    pub plans: PlanLog,
}

/// The code of a status in [`Replay::status`]: 0 active, 1 reached, 2 frozen, 3 removed.
pub fn status_code(s: AgentStatus) -> u8 {
    match s {
        AgentStatus::Active => 0,
        AgentStatus::Reached => 1,
        AgentStatus::Frozen => 2,
        AgentStatus::Removed => 3,
        AgentStatus::Waiting => 4,
    }
}

impl ReplayMeta {
    /// The description of a finished (or stopped) run of `scene`, with the names `plans`
    /// uses.
    pub fn new(scene: &Scene, report: &EpisodeReport, plans: &PlanLog) -> Self {
        let agents = scene
            .agents
            .iter()
            .zip(&report.agents)
            .map(|(a, r)| ReplayAgent {
                id: a.spec.id.0,
                name: a.spec.name.clone(),
                planner: r.planner.clone(),
                profile: a.profile.clone(),
                radius: a.spec.radius,
                goal: a.spec.goal.position,
                goal_tolerance: a.spec.goal.tolerance,
                outcome: r.outcome.name().to_string(),
            })
            .collect();
        let obstacles = scene
            .map
            .obstacles()
            .iter()
            .map(|o| ReplayObstacle {
                name: o.name.clone(),
                shape: replay_shape(o.shape()),
            })
            .collect();
        let zones = scene
            .zones
            .iter()
            .map(|(name, z)| ReplayZone {
                name: name.clone(),
                min: z.min,
                max: z.max,
            })
            .collect();
        ReplayMeta {
            format: "ipgsim-replay".into(),
            version: REPLAY_VERSION,
            scene: report.scene.clone(),
            source: report.source.clone(),
            description: scene.description.clone(),
            seed: report.seed,
            dt: report.dt,
            steps: report.steps,
            end_reason: report.end_reason.name().to_string(),
            boundary: scene.map.boundary,
            obstacles,
            zones,
            agents,
            events: report.events.clone(),
            diagnostics: plans.diagnostics.clone(),
            statuses: plans.statuses.clone(),
            has_plans: !plans.records.is_empty(),
            state_scale: STATE_SCALE,
        }
    }
}

impl Replay {
    /// The replay of a finished (or stopped) run of `scene`.
    pub fn new(
        scene: &Scene,
        report: &EpisodeReport,
        frames: FrameRecorder,
        plans: Option<PlanLog>,
    ) -> Self {
        let plans = plans.unwrap_or_default();
        let meta = ReplayMeta::new(scene, report, &plans);
        let (states, status) = frames.finish();
        Self {
            meta,
            states,
            status,
            plans,
        }
    }

    /// Number of agents.
    pub fn agents(&self) -> usize {
        self.meta.agents.len()
    }

    /// Number of frames (steps + 1 for a whole run).
    pub fn frames(&self) -> usize {
        self.states.len().checked_div(self.agents()).unwrap_or(0)
    }

    /// The states of every agent at frame `f`.
    pub fn frame(&self, f: usize) -> &[[f32; 4]] {
        let n = self.agents();
        &self.states[f * n..(f + 1) * n]
    }

    /// The status codes of every agent at frame `f`.
    pub fn frame_status(&self, f: usize) -> &[u8] {
        let n = self.agents();
        &self.status[f * n..(f + 1) * n]
    }

    /// The plan records of frame `f` (sorted by agent).
    pub fn plans_at(&self, f: usize) -> &[PlanRecord] {
        let r = &self.plans.records;
        let lo = r.partition_point(|p| (p.step as usize) < f);
        let hi = r.partition_point(|p| (p.step as usize) <= f);
        &r[lo..hi]
    }
}

/// An obstacle shape as drawn (rectangles become their four corners).
pub fn replay_shape(shape: &Shape) -> ReplayShape {
    match shape {
        Shape::Circle { center, radius } => ReplayShape::Circle {
            center: *center,
            radius: *radius,
        },
        other => ReplayShape::Polygon {
            vertices: other
                .polygon_vertices()
                .unwrap_or_default()
                .iter()
                .map(|p| [p.x, p.y])
                .collect(),
        },
    }
}

#[cfg(test)]
mod tests;
