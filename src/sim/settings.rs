//! Episode-level settings: step length, step budget, and what collisions, arrivals and
//! planner failures do.

use serde::{Deserialize, Serialize};

/// What happens when something collides.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum OnCollision {
    /// End the episode (default).
    #[default]
    Stop,
    /// The agents involved stop where they are and stay as static occupants.
    Freeze,
    /// Record the event and go on.
    Continue,
}

/// What happens to an agent that reached its goal.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum OnGoal {
    /// It stays at its goal as a static occupant others must avoid (default).
    #[default]
    Stay,
    /// It leaves the scene.
    Remove,
    /// It keeps planning and moving, as the agents of RVO2's examples do: others go on
    /// avoiding it as a moving agent, and it may be pushed off its goal and come back. Its
    /// arrival is recorded the first time; the episode ends at the first step at which
    /// every active agent is at its goal (RVO2's `reachedGoal`).
    Continue,
}

/// What happens when a planner fails (error, panic, unusable control).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum OnPlannerError {
    /// The agent brakes this step and the episode goes on (default).
    #[default]
    Brake,
    /// The agent brakes and the episode ends after this step.
    Stop,
}

/// Episode-level settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimSettings {
    /// Step length (s). Default 0.1.
    pub dt: f64,
    /// The episode ends after this many steps. Default 400.
    pub max_steps: u64,
    /// What a collision does. Default [`OnCollision::Stop`].
    pub on_collision: OnCollision,
    /// What an arrival at the goal does. Default [`OnGoal::Stay`].
    pub on_goal: OnGoal,
    /// What a planner failure does. Default [`OnPlannerError::Brake`].
    pub on_planner_error: OnPlannerError,
    /// Wall-clock budget of one plan (s): each planner then runs on a thread of its own,
    /// and a plan not back in time is a planner error (see [`crate::planner::Deadline`]).
    /// Default `None`: no budget (and no extra threads).
    pub plan_timeout: Option<f64>,
}

impl Default for SimSettings {
    fn default() -> Self {
        Self {
            dt: 0.1,
            max_steps: 400,
            on_collision: OnCollision::Stop,
            on_goal: OnGoal::Stay,
            on_planner_error: OnPlannerError::Brake,
            plan_timeout: None,
        }
    }
}
