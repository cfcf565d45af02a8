//! Learning: environments in which learners (`external` agents driven by a policy) meet
//! reactive agents, with the paper's observation and reward (its section "Learning to
//! Interact with Collaborative Agents using IPG" and Appendix C).
//!
//! [`NavigationEnv`] is one environment (one or several learners); [`BatchEnv`] steps many
//! in one call, in parallel, into caller-owned buffers, with automatic resets. The Python
//! package (`python/`) builds its Gymnasium and PettingZoo environments on these. Every
//! episode is a random interactive configuration drawn from the scene's zones with
//! [`crate::eval::sample()`], so `reset(seed)` gives the same episode as `ipgsim sample
//! SCENE --seed SEED --mix LEARNER,OTHERS...`.

mod batch;
mod config;
mod env;
mod observe;
mod reward;
#[cfg(test)]
mod tests;

pub use batch::{Autoreset, BatchBuffers, BatchEnv, TERMS};
pub use config::{EnvConfig, EnvConfigError, Frame, ObservationConfig, RewardConfig};
pub use env::{EnvError, EpisodeSummary, LearnerStep, NavigationEnv};
pub use observe::{
    AGENT_FEATURES, BOX_FEATURES, EGO_FEATURES, ObservationLayout, ObservationPart, Observed,
    encode,
};
pub use reward::{RewardTerms, StepFacts, step_reward};
