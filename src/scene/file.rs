//! The scene file format as written: [`SceneFile`] and its entries (obstacles, agents,
//! starts, goals, limit and perception patches), with their defaults.

use std::collections::BTreeMap;
use std::sync::Arc;

use serde::{Deserialize, Serialize};

use super::{SceneError, yaml};
use crate::agent::Perception;
use crate::dynamics::{Dynamics, Limits};
use crate::geometry::{Aabb, Shape};
use crate::planner::PlannerConfig;
use crate::sim::{OnCollision, OnGoal, OnPlannerError};

fn default_dt() -> f64 {
    0.1
}
fn default_max_steps() -> u64 {
    400
}

/// A scene file as written.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneFile {
    /// The scene's name.
    pub name: String,
    /// Free text describing the scene.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub description: Option<String>,
    /// Step length (s). Default 0.1.
    #[serde(default = "default_dt")]
    pub dt: f64,
    /// Episode length limit (steps). Default 400.
    #[serde(default = "default_max_steps")]
    pub max_steps: u64,
    /// Seed of all randomness in the episode. Default 0.
    #[serde(default)]
    pub seed: u64,
    /// What a collision does. Default `stop`.
    #[serde(default)]
    pub on_collision: OnCollision,
    /// What happens to an agent at its goal. Default `stay`.
    #[serde(default)]
    pub on_goal: OnGoal,
    /// What a planner failure does. Default `brake`.
    #[serde(default)]
    pub on_planner_error: OnPlannerError,
    /// Wall-clock budget of one plan (s); a plan not back in time is a planner error.
    /// Default none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub plan_timeout: Option<f64>,
    /// Default senses of every agent (profiles and agents may change single fields).
    #[serde(default)]
    pub perception: Perception,
    /// The rectangle agents must stay inside (m).
    pub boundary: Aabb,
    /// Static obstacles. Default none.
    #[serde(default)]
    pub obstacles: Vec<ObstacleEntry>,
    /// Named start/goal regions for random configurations.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub zones: BTreeMap<String, Aabb>,
    /// Plugin libraries to load before the agents are read (paths relative to the file).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub plugins: Vec<String>,
    /// A recording of this scene's agents (a path relative to the file: CSV, else
    /// pedestrian text): `ipgsim eval` then replays it, each variant's agents set going
    /// as recorded and scored by ADE/FDE against it, instead of sampling
    /// configurations. Default: none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub recording: Option<String>,
    /// The agents, in order (their index is their [`AgentId`](crate::AgentId)).
    pub agents: Vec<AgentEntry>,
}

impl SceneFile {
    /// The file as YAML (what `ipgsim sample` writes); reading it back gives the same scene.
    pub fn to_yaml(&self) -> Result<String, SceneError> {
        yaml::to_string(self).map_err(|message| {
            SceneError::unlocated(
                &self.name,
                "",
                format!("cannot write the scene as YAML: {message}"),
            )
        })
    }
}

/// An obstacle as written: a shape with an optional name.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(tag = "shape", rename_all = "snake_case", deny_unknown_fields)]
pub enum ObstacleEntry {
    /// A disc ([`Shape::Circle`]).
    Circle {
        /// Optional label.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        name: Option<String>,
        /// Centre `[x, y]` (m).
        center: [f64; 2],
        /// Radius (m), > 0.
        radius: f64,
    },
    /// A possibly rotated rectangle ([`Shape::Rectangle`]).
    Rectangle {
        /// Optional label.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        name: Option<String>,
        /// Centre `[x, y]` (m).
        center: [f64; 2],
        /// `[width, height]` (m), both > 0.
        size: [f64; 2],
        /// Rotation (rad). Default 0.
        #[serde(default)]
        angle: f64,
    },
    /// A convex polygon ([`Shape::Polygon`]).
    Polygon {
        /// Optional label.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        name: Option<String>,
        /// At least three `[x, y]` vertices (m).
        vertices: Vec<[f64; 2]>,
    },
}

impl ObstacleEntry {
    /// The label and the shape.
    pub fn split(&self) -> (Option<String>, Shape) {
        match self.clone() {
            ObstacleEntry::Circle {
                name,
                center,
                radius,
            } => (name, Shape::Circle { center, radius }),
            ObstacleEntry::Rectangle {
                name,
                center,
                size,
                angle,
            } => (
                name,
                Shape::Rectangle {
                    center,
                    size,
                    angle,
                },
            ),
            ObstacleEntry::Polygon { name, vertices } => (name, Shape::Polygon { vertices }),
        }
    }
}

/// Limits as written: any subset; the rest comes from the profile or the defaults.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LimitsPatch {
    /// Lowest speed (m/s); see [`Limits::v_min`].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub v_min: Option<f64>,
    /// Highest speed (m/s); see [`Limits::v_max`].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub v_max: Option<f64>,
    /// Largest |acceleration| (m/s^2); see [`Limits::a_max`].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub a_max: Option<f64>,
    /// Largest |turn rate| (rad/s); see [`Limits::w_max`].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub w_max: Option<f64>,
}

impl LimitsPatch {
    pub(super) fn apply(&self, l: &mut Limits) {
        if let Some(v) = self.v_min {
            l.v_min = v;
        }
        if let Some(v) = self.v_max {
            l.v_max = v;
        }
        if let Some(v) = self.a_max {
            l.a_max = v;
        }
        if let Some(v) = self.w_max {
            l.w_max = v;
        }
    }
}

/// Perception as written in a profile or agent: any subset of the fields.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PerceptionPatch {
    /// Sight range (m); see [`Perception::range`].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub range: Option<f64>,
    /// See [`Perception::line_of_sight`].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub line_of_sight: Option<bool>,
    /// See [`Perception::rear_occlusion`].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rear_occlusion: Option<bool>,
    /// Radius within which others behind are seen (m); see [`Perception::behind_radius`].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub behind_radius: Option<f64>,
}

impl PerceptionPatch {
    pub(super) fn apply(&self, p: &mut Perception) {
        if let Some(v) = self.range {
            p.range = v;
        }
        if let Some(v) = self.line_of_sight {
            p.line_of_sight = v;
        }
        if let Some(v) = self.rear_occlusion {
            p.rear_occlusion = v;
        }
        if let Some(v) = self.behind_radius {
            p.behind_radius = v;
        }
    }
}

/// Start state as written.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StartEntry {
    /// `[x, y]` (m).
    pub position: [f64; 2],
    /// Heading (rad). Default: facing the goal.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub heading: Option<f64>,
    /// Initial signed speed along the heading (m/s). Default 0.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub speed: Option<f64>,
    /// Initial velocity `[vx, vy]` (m/s), instead of heading and speed (holonomic agents).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub velocity: Option<[f64; 2]>,
    /// When the agent enters the scene (s, rounded to whole steps): until then it waits
    /// at its start, absent (not seen, not touched, not planning). Default 0.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub time: Option<f64>,
}

/// Goal as written.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GoalEntry {
    /// `[x, y]` (m).
    pub position: [f64; 2],
    /// Goal heading (rad); omit to accept any heading.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub heading: Option<f64>,
    /// Distance tolerance (m). Default: the profile's `goal_tolerance`, else 0.2.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tolerance: Option<f64>,
    /// Heading tolerance (rad). Default 0.2.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub heading_tolerance: Option<f64>,
}

/// An agent as written in a scene.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AgentEntry {
    /// Display name. Default `agent<index>`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    /// An agent profile: a name from `agents/` or a path to a YAML file.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub profile: Option<String>,
    /// An inline planner; replaces the profile's.
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        deserialize_with = "crate::scene::planner_field::planner_opt"
    )]
    pub planner: Option<Arc<dyn PlannerConfig>>,
    /// Body radius (m). Default: the profile's, else 0.35.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub radius: Option<f64>,
    /// Motion model. Default: the profile's, else `unicycle`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dynamics: Option<Dynamics>,
    /// Changes single limits of the profile's (or of the defaults, [`Limits::default`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub limits: Option<LimitsPatch>,
    /// Changes single fields of the scene's default perception.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub perception: Option<PerceptionPatch>,
    /// Where and how the agent starts.
    pub start: StartEntry,
    /// Where it wants to be.
    pub goal: GoalEntry,
}

pub(super) fn default_radius() -> f64 {
    0.35
}
pub(super) fn default_goal_tolerance() -> f64 {
    0.2
}
