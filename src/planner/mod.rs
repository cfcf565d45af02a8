//! The planner interface: what an agent sees ([`Observation`]), what it decides
//! ([`Plan`]), and how a scene file names and builds planners ([`PlannerConfig`]).
//!
//! A program that embeds ipgsim adds its own planner type by implementing
//! [`PlannerConfig`] with `#[typetag::serde(name = "my_type")]` in its own crate;
//! scenes then use `planner: {type: my_type, ...}` exactly like a built-in.

mod blind;
mod deadline;
mod external;

pub use blind::{Blind, BlindConfig};
pub use deadline::Deadline;
pub use external::{External, ExternalConfig, WhenUnset};

use crate::agent::{AgentId, Goal, Perception};
use crate::dynamics::{Control, Dynamics, Limits, State};
use crate::geometry::Vec2;
use crate::map::Map;
use std::borrow::Cow;
use std::sync::Arc;

/// The ego agent as it knows itself.
#[derive(Debug, Clone, Copy)]
pub struct EgoView {
    /// The ego's index in the scene.
    pub id: AgentId,
    /// Its current state.
    pub state: State,
    /// Its velocity (m/s): `state.velocity()`, computed once per step.
    pub velocity: Vec2,
    /// Body radius (m).
    pub radius: f64,
    /// Its goal.
    pub goal: Goal,
    /// Its actuation limits.
    pub limits: Limits,
    /// Its motion model.
    pub dynamics: Dynamics,
}

/// Another agent as the ego perceives it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ObservedAgent {
    /// Its index in the scene.
    pub id: AgentId,
    /// Its current state.
    pub state: State,
    /// Its velocity (m/s): `state.velocity()`, computed once per step for all observers.
    pub velocity: Vec2,
    /// Body radius (m).
    pub radius: f64,
    /// The ego's estimate of its goal (the true goal, as the paper assumes).
    pub goal_estimate: Goal,
    /// True once it reached its goal or was frozen: it will not move again.
    pub is_static: bool,
    /// False when its planner is known not to react to others (a `blind` agent,
    /// [`PlannerConfig::reacts_to_others`]): it keeps to its own way whatever the ego does.
    pub reactive: bool,
}

/// What a planner gets each step: one consistent snapshot of the world.
#[derive(Debug, Clone, Copy)]
pub struct Observation<'a> {
    /// Step index (0 = first decision).
    pub step: u64,
    /// Simulated time (s).
    pub time: f64,
    /// Step length (s).
    pub dt: f64,
    /// The ego itself.
    pub ego: EgoView,
    /// Visible agents, nearest first (ties by id).
    pub others: &'a [ObservedAgent],
    /// The static map (boundary and obstacles).
    pub map: &'a Map,
}

/// A predicted trajectory of another agent, as the planner imagined it.
#[derive(Debug, Clone, PartialEq)]
pub struct Prediction {
    /// The agent predicted.
    pub agent: AgentId,
    /// Its predicted states, from the current one on, one per planner time step.
    pub states: Vec<State>,
}

/// What a planner decided.
#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    /// The control applied this step.
    pub control: Control,
    /// The ego's planned trajectory (may be empty).
    pub trajectory: Vec<State>,
    /// Trajectories the planner predicted for others (may be empty).
    pub predictions: Vec<Prediction>,
    /// Named numbers for diagnosis: cost terms, iterations, ... (static names: no
    /// allocation per name and step).
    pub diagnostics: Vec<(&'static str, f64)>,
    /// A solver status word, e.g. `converged`, `max_iterations` (borrowed when it is a fixed
    /// word, owned when composed).
    pub status: Option<Cow<'static, str>>,
}

impl Plan {
    /// A plan with only a control.
    pub fn control(control: Control) -> Self {
        Self {
            control,
            trajectory: Vec::new(),
            predictions: Vec::new(),
            diagnostics: Vec::new(),
            status: None,
        }
    }
    /// This plan with a status word.
    pub fn with_status(mut self, status: impl Into<Cow<'static, str>>) -> Self {
        self.status = Some(status.into());
        self
    }
    /// The named diagnostic value, if present.
    pub fn diagnostic(&self, name: &str) -> Option<f64> {
        self.diagnostics
            .iter()
            .find(|(n, _)| *n == name)
            .map(|(_, v)| *v)
    }
}

/// A planner could not decide. The simulation brakes the agent and records why.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct PlannerError(pub String);

/// A decision-maker for one agent. Only [`Planner::plan`] is required.
pub trait Planner: Send {
    /// Decides this step's control from one observation.
    fn plan(&mut self, obs: &Observation<'_>) -> Result<Plan, PlannerError>;

    /// Forgets any memory (warm starts, deadlock counters). Default: nothing to forget.
    fn reset(&mut self) {}

    /// At most how many of the observed agents (nearest first) this planner reads, if
    /// it reads only a prefix of [`Observation::others`]: the world then observes only
    /// those (a crowd planner needs ten, not hundreds). Default `None`: all.
    fn max_observed(&self) -> Option<usize> {
        None
    }

    /// Takes back this planner's plan of the step before, once a new one replaced it, so
    /// that its buffers (strings, vectors) can be reused. Default: dropped.
    fn recycle(&mut self, old: Plan) {
        drop(old);
    }

    /// The external-control hook, for planners an embedding program drives.
    fn as_external(&mut self) -> Option<&mut External> {
        None
    }
}

/// What a planner is built for.
#[derive(Debug, Clone, Copy)]
pub struct BuildContext<'a> {
    /// The agent's index in the scene.
    pub id: AgentId,
    /// The agent's name in the scene.
    pub name: &'a str,
    /// Body radius (m).
    pub radius: f64,
    /// Its motion model.
    pub dynamics: Dynamics,
    /// Its actuation limits.
    pub limits: Limits,
    /// Step length (s).
    pub dt: f64,
    /// A seed for this agent's randomness, derived from the scene seed and the agent id.
    pub seed: u64,
    /// What the agent can perceive (a planner's own ranges must fit inside it).
    pub perception: Perception,
}

/// A planner configuration that cannot be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{field}: {message}")]
pub struct ConfigError {
    /// The offending field inside the planner config, e.g. `heading_gain`.
    pub field: String,
    /// What is wrong with it.
    pub message: String,
}

impl ConfigError {
    /// An error at `field` (a path inside the planner config) saying `message`.
    pub fn new(field: impl Into<String>, message: impl Into<String>) -> Self {
        Self {
            field: field.into(),
            message: message.into(),
        }
    }
}

/// A planner type as a scene file names it (`planner: {type: NAME, ...}`).
///
/// Implementors derive `Serialize`/`Deserialize` with `#[serde(deny_unknown_fields)]`
/// and register with `#[typetag::serde(name = "NAME")]`.
#[typetag::serde(tag = "type")]
pub trait PlannerConfig: std::fmt::Debug + Send + Sync {
    /// Checks the parameters and makes a planner for one agent.
    fn build(&self, ctx: &BuildContext<'_>) -> Result<Box<dyn Planner>, ConfigError>;

    /// This configuration with the behaviour strategy `strategy` switched off (for
    /// ablations, `ipgsim eval --ablate`), or `None` when the planner has no such strategy.
    /// (The `ipg` planner has several; see [`PlannerConfig::strategies`].)
    fn without_strategy(&self, strategy: &str) -> Option<Arc<dyn PlannerConfig>> {
        let _ = strategy;
        None
    }

    /// The behaviour strategies [`without_strategy`](Self::without_strategy) can switch off
    /// (for ablations). Default: none.
    fn strategies(&self) -> &'static [&'static str] {
        &[]
    }

    /// Whether agents with this planner react to others. `false` (as for `blind`) lets
    /// planners that reason about others (the `ipg` planner's `predict_non_reactive`)
    /// expect the agent to keep to its own way whatever they do. Default: true.
    fn reacts_to_others(&self) -> bool {
        true
    }
}

/// The planner type names linked into this program (built-ins and types an embedding crate
/// registers with `#[typetag::serde(name = "...")]`), sorted. Fixed at link time; scenes
/// use them through a [`crate::registry::Registry`], which adds plugin types.
pub fn linked_planner_types() -> &'static [&'static str] {
    static NAMES: std::sync::OnceLock<Vec<&'static str>> = std::sync::OnceLock::new();
    NAMES.get_or_init(|| {
        // typetag has no public listing of the names it registered. `#[typetag::serde]` on
        // the trait above collects one registration per `impl` with `inventory` (the list
        // typetag builds its own registry from) and gives `typetag_register`, whose return
        // type names that collection's item: read the names from there. Tied to typetag
        // 0.2's generated items; a change there fails to compile here, not at run time.
        type Deserialize = fn(
            &mut dyn erased_serde::Deserializer,
        )
            -> erased_serde::Result<Box<dyn PlannerConfig + Send + Sync>>;
        fn collected<R: inventory::Collect>(
            _: fn(&'static str, Deserialize) -> R,
        ) -> inventory::iter<R> {
            inventory::iter::<R>
        }
        let mut names: Vec<&'static str> =
            collected(<dyn PlannerConfig>::typetag_register::<Deserialize>)
                .into_iter()
                .map(|r| r.name)
                .collect();
        names.sort_unstable();
        names.dedup();
        names
    })
}

/// The config a linked planner type reads from `{type: NAME}` alone (its defaults), or
/// `None` when the type has required parameters or is not linked.
pub fn linked_default_config(name: &str) -> Option<Box<dyn PlannerConfig>> {
    serde_json::from_value(serde_json::json!({ "type": name })).ok()
}

/// The behaviour strategies the linked planner types can switch off (for ablations), each
/// once, in the order the types (sorted) list them. Fixed at link time, like the types.
pub fn linked_strategies() -> &'static [&'static str] {
    static STRATEGIES: std::sync::OnceLock<Vec<&'static str>> = std::sync::OnceLock::new();
    STRATEGIES.get_or_init(|| {
        let mut out: Vec<&'static str> = Vec::new();
        for config in linked_planner_types()
            .iter()
            .filter_map(|n| linked_default_config(n))
        {
            for s in config.strategies() {
                if !out.contains(s) {
                    out.push(s);
                }
            }
        }
        out
    })
}

/// The message of a planner's panic (`catch_unwind`'s payload), as its planner error says.
pub(crate) fn panic_text(panic: &Box<dyn std::any::Any + Send>) -> String {
    let text = panic
        .downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| panic.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "unknown panic payload".into());
    format!("planner panicked: {text}")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn builtin_types_are_listed_sorted() {
        let names = linked_planner_types();
        for t in ["blind", "external", "ipg", "orca"] {
            assert!(names.contains(&t), "{names:?}");
        }
        assert!(names.windows(2).all(|w| w[0] < w[1]), "{names:?}");
    }
}
