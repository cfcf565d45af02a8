//! The learner's step reward (see [`RewardConfig`] for the formula).

use serde::Serialize;

use crate::dynamics::Control;

use super::config::RewardConfig;

/// One learner's reward in one step, term by term.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct RewardTerms {
    /// `r_g = |x(t-1) - x_g|^2 - |x(t) - x_g|^2` (m^2), unweighted.
    pub goal: f64,
    /// `r_e = -(|a| + |w|)` of the applied control, unweighted.
    pub energy: f64,
    /// The weighted sum after the hierarchy rule and the survival floor.
    pub shaped: f64,
    /// `goal_reward` on the step of arrival, else 0.
    pub terminal: f64,
    /// `-collision_penalty` on the step of a collision, else 0.
    pub collision: f64,
    /// What the learner gets: `shaped + terminal + collision`.
    pub total: f64,
}

/// What happened to a learner in a step.
#[derive(Debug, Clone, Copy)]
pub struct StepFacts {
    /// Squared distance to the goal before the step (m^2).
    pub prev_d2: f64,
    /// Squared distance to the goal after the step (m^2).
    pub d2: f64,
    /// The control the learner applied.
    pub control: Control,
    /// It reached its goal in this step.
    pub reached: bool,
    /// It collided in this step.
    pub collided: bool,
}

/// The reward of one learner for one step.
pub fn step_reward(cfg: &RewardConfig, f: &StepFacts) -> RewardTerms {
    let goal = f.prev_d2 - f.d2;
    let energy = match f.control {
        Control::Unicycle { a, w } => -(a.abs() + w.abs()),
        Control::Velocity { vx, vy } => -(vx.abs() + vy.abs()),
    };
    let mut shaped = cfg.goal_weight * goal + cfg.energy_weight * energy;
    if goal > 0.0
        && let Some(floor) = cfg.hierarchy_floor
    {
        shaped = shaped.max(floor);
    }
    if !f.collided
        && let Some(floor) = cfg.survival_floor
    {
        shaped = shaped.max(floor);
    }
    let terminal = if f.reached { cfg.goal_reward } else { 0.0 };
    let collision = if f.collided {
        -cfg.collision_penalty
    } else {
        0.0
    };
    RewardTerms {
        goal,
        energy,
        shaped,
        terminal,
        collision,
        total: shaped + terminal + collision,
    }
}
