//! What a fit is asked to do ([`FitOptions`], with one `Default` and `validate`), what
//! it minimises ([`Objective`]) and why it may not run ([`FitError`]).

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use super::BODY_PARAMETERS;
use crate::recording::compare::DisplacementErrors;
use crate::scene::SceneError;

/// What a fit minimises (m).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Objective {
    /// The average displacement error over every recorded (agent, step).
    #[default]
    Ade,
    /// The mean final displacement error.
    Fde,
    /// ADE + FDE.
    AdeFde,
}

impl Objective {
    /// The objective's value for `e`.
    pub fn of(self, e: &DisplacementErrors) -> f64 {
        match self {
            Objective::Ade => e.ade,
            Objective::Fde => e.fde,
            Objective::AdeFde => e.ade + e.fde,
        }
    }

    /// The objective's value for agent `i` of `e` alone.
    pub fn of_agent(self, e: &DisplacementErrors, i: usize) -> f64 {
        let Some(a) = e.agents.get(i) else {
            return f64::NAN;
        };
        match self {
            Objective::Ade => a.ade,
            Objective::Fde => a.fde,
            Objective::AdeFde => a.ade + a.fde,
        }
    }
}

/// How to fit. `Default` fits nothing until `params` names something.
#[derive(Debug, Clone, PartialEq)]
pub struct FitOptions {
    /// The parameters fitted for each agent (see [`BODY_PARAMETERS`]; planner ones by
    /// their path in the planner's configuration, e.g. `safety_distance`,
    /// `deadlock.raise`, `goal_weights.0`). Default: none.
    pub params: Vec<String>,
    /// Search ranges `[low, high]` by parameter name; a parameter without one is
    /// searched over its planner's or profile's `randomize` range, else from half to
    /// twice its value. Default: none.
    pub bounds: BTreeMap<String, [f64; 2]>,
    /// The recorded agents fitted (by label); the others keep their scene parameters.
    /// Default: empty, meaning all.
    pub agents: Vec<String>,
    /// One set of values for all fitted agents instead of one per agent. Default: false.
    pub shared: bool,
    /// What is minimised. Default: ADE.
    pub objective: Objective,
    /// Time alignment (s): each agent's simulation may be shifted by up to this much
    /// when it is compared ([`aligned_displacement_errors`](crate::recording::compare::aligned_displacement_errors)). Default: 0 (none).
    pub align: f64,
    /// Number of starts: the scene's values, then points drawn uniformly in the ranges.
    /// Default: 4.
    pub starts: usize,
    /// Nelder-Mead iterations per start (each simulates one to `n + 1` episodes).
    /// Default: 40.
    pub iterations: u64,
    /// A start stops when its simplex's costs have a standard deviation below this (m).
    /// Default: 0.0001 (0.1 mm).
    pub tolerance: f64,
    /// Seed of the random starts. Default: 0.
    pub seed: u64,
    /// Planner seeds (scene seeds) every candidate is simulated with; the errors are
    /// averaged over them, so that the fit does not hang on one draw of the planners'
    /// randomness (each seed multiplies the cost). Default: empty, meaning the scene's
    /// own seed.
    pub seeds: Vec<u64>,
    /// First fit each agent alone, the others walking as recorded (cheaper episodes,
    /// one agent's parameters at a time), then all together in closed loop from there.
    /// Default: true.
    pub decouple: bool,
}

impl Default for FitOptions {
    fn default() -> Self {
        FitOptions {
            params: Vec::new(),
            bounds: BTreeMap::new(),
            agents: Vec::new(),
            shared: false,
            objective: Objective::Ade,
            align: 0.0,
            starts: 4,
            iterations: 40,
            tolerance: 1e-4,
            seed: 0,
            seeds: Vec::new(),
            decouple: true,
        }
    }
}

impl FitOptions {
    /// Checks the options on their own: at least one parameter, no parameter twice,
    /// bounds finite with low <= high, at most 1000 distinct `seeds`, `starts` in
    /// 1..=1000, `iterations` at most 100000, `align` and `tolerance` finite and >= 0.
    pub fn validate(&self) -> Result<(), FitError> {
        let refuse = |option: &'static str, message: String| FitError::Option { option, message };
        if self.params.is_empty() {
            return Err(refuse(
                "params",
                format!(
                    "name at least one parameter to fit (body: {}; or a planner parameter by its path, e.g. safety_distance)",
                    BODY_PARAMETERS.join(", ")
                ),
            ));
        }
        for (i, p) in self.params.iter().enumerate() {
            if p.trim().is_empty() {
                return Err(refuse("params", "a parameter name is empty".into()));
            }
            if self.params[..i].contains(p) {
                return Err(refuse("params", format!("`{p}` is named twice")));
            }
        }
        for (name, [lo, hi]) in &self.bounds {
            if !(lo.is_finite() && hi.is_finite() && lo <= hi) {
                return Err(refuse(
                    "bounds",
                    format!("`{name}`: need two finite numbers, low <= high (got {lo}:{hi})"),
                ));
            }
            if !self.params.contains(name) {
                return Err(refuse(
                    "bounds",
                    format!(
                        "`{name}` has a range but is not fitted (params: {})",
                        self.params.join(", ")
                    ),
                ));
            }
        }
        if self.seeds.len() > 1000 {
            return Err(refuse(
                "seeds",
                format!("at most 1000 planner seeds (got {})", self.seeds.len()),
            ));
        }
        if let Some(s) = (1..self.seeds.len()).find(|&i| self.seeds[..i].contains(&self.seeds[i])) {
            return Err(refuse(
                "seeds",
                format!("seed {} is named twice", self.seeds[s]),
            ));
        }
        if !(1..=1000).contains(&self.starts) {
            return Err(refuse(
                "starts",
                format!("must be in 1..=1000 (got {})", self.starts),
            ));
        }
        if self.iterations > 100_000 {
            return Err(refuse(
                "iterations",
                format!("must be at most 100000 (got {})", self.iterations),
            ));
        }
        for (option, v) in [("align", self.align), ("tolerance", self.tolerance)] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(refuse(option, format!("must be finite and >= 0 (got {v})")));
            }
        }
        Ok(())
    }
}

/// Why a fit could not run. (A search that did not converge is not an error: see
/// [`StartStatus`](super::StartStatus).)
#[derive(Debug, thiserror::Error)]
pub enum FitError {
    /// The scene, or the recording against it.
    #[error(transparent)]
    Scene(#[from] SceneError),
    /// An option is out of range.
    #[error("fit option `{option}`: {message}")]
    Option {
        /// The option's name.
        option: &'static str,
        /// What is wrong, and what is allowed.
        message: String,
    },
    /// A parameter cannot be fitted for an agent.
    #[error("recorded agent `{agent}`: {message}")]
    Parameter {
        /// The recorded agent's label (or scene agent's name).
        agent: String,
        /// What is wrong, and what is allowed.
        message: String,
    },
}
