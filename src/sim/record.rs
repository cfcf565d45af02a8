//! What an episode records: agents' status, events, per-agent metrics, outcomes and why
//! the episode ended.

use serde::{Deserialize, Serialize};

use crate::agent::AgentId;

/// Where an agent is in its episode.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AgentStatus {
    /// Planning and moving.
    Active,
    /// At its goal; a static occupant.
    Reached,
    /// Stopped by a collision under `on_collision: freeze`; a static occupant.
    Frozen,
    /// Gone from the scene (reached its goal under `on_goal: remove`).
    Removed,
    /// Not in the scene yet: waits at its start until its entry step
    /// ([`crate::AgentSpec::enter_step`]), absent as a removed agent is.
    Waiting,
}

impl AgentStatus {
    /// The name used in files (as serialised).
    pub fn name(self) -> &'static str {
        match self {
            AgentStatus::Active => "active",
            AgentStatus::Reached => "reached",
            AgentStatus::Frozen => "frozen",
            AgentStatus::Removed => "removed",
            AgentStatus::Waiting => "waiting",
        }
    }
    /// Still occupies space.
    #[inline]
    pub fn is_present(self) -> bool {
        !matches!(self, AgentStatus::Removed | AgentStatus::Waiting)
    }
}

/// Kinds of recorded events.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EventKind {
    /// Two agents overlap (recorded when contact begins).
    AgentCollision,
    /// An agent overlaps an obstacle.
    ObstacleCollision,
    /// An agent crosses the boundary.
    BoundaryCollision,
    /// An agent reached its goal.
    GoalReached,
    /// A planner failed; the agent braked.
    PlannerError,
}

impl EventKind {
    /// One of the three collision kinds (agent, obstacle, boundary).
    pub fn is_collision(self) -> bool {
        matches!(
            self,
            EventKind::AgentCollision | EventKind::ObstacleCollision | EventKind::BoundaryCollision
        )
    }
}

/// Something that happened at a step.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Event {
    /// The step after which it was detected (states of row `step` show it).
    pub step: u64,
    /// What happened.
    pub kind: EventKind,
    /// The agents involved: two for an agent collision (lower index first), else one.
    pub agents: Vec<AgentId>,
    /// The obstacle involved (index in the scene's list).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub obstacle: Option<usize>,
    /// Where (m): contact midpoint or the agent's position.
    pub position: [f64; 2],
    /// Details, for a planner error: what the planner reported.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub message: Option<String>,
}

/// Why an episode ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EndReason {
    /// No agent is active any more (under `on_goal: continue`: every active agent is at
    /// its goal).
    AllDone,
    /// A collision under `on_collision: stop`.
    Collision,
    /// A planner failed under `on_planner_error: stop`.
    PlannerError,
    /// `max_steps` were taken.
    MaxSteps,
}

impl EndReason {
    /// The name used in files (as serialised).
    pub fn name(self) -> &'static str {
        match self {
            EndReason::AllDone => "all_done",
            EndReason::Collision => "collision",
            EndReason::PlannerError => "planner_error",
            EndReason::MaxSteps => "max_steps",
        }
    }
}

/// Running per-agent measurements.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AgentMetrics {
    /// Distance travelled (m).
    pub path_length: f64,
    /// Smallest surface-to-surface distance to another agent seen (m); +inf if none near.
    pub min_agent_clearance: f64,
    /// Smallest distance from the body to an obstacle or the boundary (m).
    pub min_obstacle_clearance: f64,
    /// Step at which the goal was reached.
    pub reached_step: Option<u64>,
    /// First step with a collision.
    pub collided_step: Option<u64>,
    /// How many steps its planner failed at (the agent braked).
    pub planner_errors: u64,
}

impl AgentMetrics {
    /// Nothing measured yet: no distance, infinite clearances, no steps.
    pub(super) fn new() -> Self {
        Self {
            path_length: 0.0,
            min_agent_clearance: f64::INFINITY,
            min_obstacle_clearance: f64::INFINITY,
            reached_step: None,
            collided_step: None,
            planner_errors: 0,
        }
    }
    /// The smaller of the two clearances.
    pub fn min_clearance(&self) -> f64 {
        self.min_agent_clearance.min(self.min_obstacle_clearance)
    }
}

/// An agent's final classification.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Outcome {
    /// Reached its goal and never collided.
    Reached,
    /// Was in at least one collision.
    Collided,
    /// Did not reach its goal before the episode ended.
    Timeout,
}

impl Outcome {
    /// The name used in files (as serialised).
    pub fn name(self) -> &'static str {
        match self {
            Outcome::Reached => "reached",
            Outcome::Collided => "collided",
            Outcome::Timeout => "timeout",
        }
    }
}
