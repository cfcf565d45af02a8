//! `external`: the embedding program (a learner, a user policy) sets the control.
//!
//! Before each [`Simulation::step`](crate::sim::Simulation::step) the program calls
//! [`Simulation::set_control`](crate::sim::Simulation::set_control); the command is
//! used for that one step.

use super::{BuildContext, ConfigError, Observation, Plan, Planner, PlannerConfig, PlannerError};
use crate::dynamics::Control;
use serde::{Deserialize, Serialize};

/// What an external agent does in a step for which no control was set.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum WhenUnset {
    /// Slow down to a stop within the limits (default).
    #[default]
    Brake,
    /// Repeat the last control set.
    Hold,
    /// Report a planner error (the scene's `on_planner_error` decides what follows).
    Error,
}

/// Scene-file parameters of an `external` planner.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExternalConfig {
    /// Behaviour when a step has no control set. Default `brake`.
    #[serde(default)]
    pub when_unset: WhenUnset,
}

#[typetag::serde(name = "external")]
impl PlannerConfig for ExternalConfig {
    fn build(&self, ctx: &BuildContext<'_>) -> Result<Box<dyn Planner>, ConfigError> {
        Ok(Box::new(External {
            when_unset: self.when_unset,
            pending: None,
            last: ctx.dynamics.zero_control(),
        }))
    }
}

/// The `external` planner: holds the control the program set for the next step.
#[derive(Debug, Clone)]
pub struct External {
    when_unset: WhenUnset,
    pending: Option<Control>,
    last: Control,
}

impl External {
    /// Sets the control for the next step.
    pub fn set(&mut self, control: Control) {
        self.pending = Some(control);
    }
}

impl Planner for External {
    fn plan(&mut self, obs: &Observation<'_>) -> Result<Plan, PlannerError> {
        if let Some(c) = self.pending.take() {
            self.last = c;
            return Ok(Plan::control(c).with_status("commanded"));
        }
        let e = &obs.ego;
        match self.when_unset {
            WhenUnset::Brake => {
                let c = e.dynamics.brake(&e.state, &e.limits, obs.dt);
                Ok(Plan::control(c).with_status("unset_brake"))
            }
            WhenUnset::Hold => Ok(Plan::control(self.last).with_status("unset_hold")),
            WhenUnset::Error => Err(PlannerError(format!(
                "no control was set for external agent {} at step {}",
                e.id, obs.step
            ))),
        }
    }

    fn reset(&mut self) {
        self.pending = None;
    }

    fn as_external(&mut self) -> Option<&mut External> {
        Some(self)
    }
}
