//! What an agent is: its identity, body, limits, goal and senses.

use crate::dynamics::{Dynamics, Limits, State};
use crate::geometry::{Vec2, wrap_angle};
use serde::{Deserialize, Serialize};

/// Index of an agent in its scene (0-based, in file order). Stable for a whole episode.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(transparent)]
pub struct AgentId(pub usize);

impl std::fmt::Display for AgentId {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        self.0.fmt(f)
    }
}

/// Where an agent wants to be.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Goal {
    /// Goal position (m).
    pub position: [f64; 2],
    /// Optional goal heading (rad); `None` accepts any heading.
    pub heading: Option<f64>,
    /// Done when within this distance of `position` (m). Default 0.2.
    pub tolerance: f64,
    /// With a goal heading: done when also within this angle of it (rad). Default 0.2.
    pub heading_tolerance: f64,
}

impl Goal {
    /// The goal position as a vector (m).
    pub fn position(&self) -> Vec2 {
        Vec2::new(self.position[0], self.position[1])
    }
    /// The goal as a full state (zero speed; heading 0 when unspecified).
    pub fn as_state(&self) -> State {
        State::new(
            self.position[0],
            self.position[1],
            self.heading.unwrap_or(0.0),
            0.0,
        )
    }
    /// True when `state` satisfies the goal.
    pub fn is_reached(&self, state: &State) -> bool {
        let close = (state.position() - self.position()).norm() <= self.tolerance;
        close
            && self
                .heading
                .is_none_or(|h| wrap_angle(state.theta - h).abs() <= self.heading_tolerance)
    }
}

/// What an agent can see of others.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Perception {
    /// Others farther than this (centre to centre) are unseen (m). Default 10.
    pub range: f64,
    /// Others hidden behind an obstacle (the centre-to-centre segment touches one) are unseen.
    /// Default true.
    pub line_of_sight: bool,
    /// Others behind the agent (negative projection on its heading) and farther than
    /// `behind_radius` are unseen (the paper's occlusion rule). Default true.
    pub rear_occlusion: bool,
    /// Radius within which others behind are still seen (m). Default 1.0.
    pub behind_radius: f64,
}

impl Default for Perception {
    fn default() -> Self {
        Self {
            range: 10.0,
            line_of_sight: true,
            rear_occlusion: true,
            behind_radius: 1.0,
        }
    }
}

/// Everything fixed about an agent for one episode.
#[derive(Debug, Clone, PartialEq)]
pub struct AgentSpec {
    /// Index in the scene.
    pub id: AgentId,
    /// Name from the scene (`agent{i}` when unset); unique within the scene.
    pub name: String,
    /// Body radius (m), > 0.
    pub radius: f64,
    /// Motion model (unicycle or holonomic).
    pub dynamics: Dynamics,
    /// Speed, acceleration and turn-rate limits.
    pub limits: Limits,
    /// Where the agent wants to be.
    pub goal: Goal,
    /// What the agent can see of others.
    pub perception: Perception,
    /// Whether its planner reacts to others (`PlannerConfig::reacts_to_others`); others
    /// observe it. Default (scenes): from the planner.
    pub reactive: bool,
    /// The step at which it enters the scene (a scene's `start.time` in steps). Until
    /// then it waits at its start, absent: nobody sees or touches it and it does not
    /// plan. 0 (the default): present from the start.
    pub enter_step: u64,
}
