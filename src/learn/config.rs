//! What a learning environment is made of: the scene and its agents, the observation,
//! the reward and the action scaling. One `Default` each, checked by `validate`.

use serde::{Deserialize, Serialize};

/// The frame the observation's offsets are expressed in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Frame {
    /// Offsets along the world axes, as the paper's Appendix C writes them (default).
    #[default]
    World,
    /// Offsets rotated into the learner's heading frame (x forward, y left); boundary and
    /// obstacle offsets stay along the world axes.
    Ego,
}

/// What a learner observes (the paper's Appendix C, "Observations").
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ObservationConfig {
    /// How many observed agents the observation has room for, nearest first (the rest are
    /// dropped; empty slots are zero with mask 0). Default `None`: every other agent of the
    /// episode.
    pub max_agents: Option<usize>,
    /// The frame of the offsets. Default [`Frame::World`].
    pub frame: Frame,
    /// Include the boundary as `(x - x_min, x - x_max, y - y_min, y - y_max)`. Default true.
    pub boundary: bool,
    /// Include each obstacle's bounding box as `(x - right, x - left, y - top, y - bottom)`
    /// (exact for the paper's axis-aligned rectangles). Default true.
    pub obstacles: bool,
}

impl Default for ObservationConfig {
    fn default() -> Self {
        Self {
            max_agents: None,
            frame: Frame::World,
            boundary: true,
            obstacles: true,
        }
    }
}

/// The reward (the paper's section "Reinforcement learning setting" and Appendix C).
///
/// Per step and learner, with `r_g = |x(t-1) - x_g|^2 - |x(t) - x_g|^2` (m^2) and
/// `r_e = -(|a| + |w|)` (unicycle; `-|v|` for a holonomic learner):
/// `r = goal_weight * r_g + energy_weight * r_e`; then, when `r_g > 0`, `r = max(r,
/// hierarchy_floor)` (moving toward the goal always pays more than it costs); then, while
/// the learner is alive, `r = max(r, survival_floor)`; then `+ goal_reward` on the step it
/// reaches its goal and `- collision_penalty` on the step it collides.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RewardConfig {
    /// Weight of the goal-reaching term `r_g` (1/m^2). Default 1.
    pub goal_weight: f64,
    /// Weight of the energy term `r_e`. Default 1.
    pub energy_weight: f64,
    /// The hierarchy rule's floor when moving toward the goal; `None` switches it off.
    /// Default 0.01.
    pub hierarchy_floor: Option<f64>,
    /// The survival floor: a living learner's step reward is at least this; `None`
    /// switches it off. Default 0.01.
    pub survival_floor: Option<f64>,
    /// Added on the step the learner reaches its goal. Default 10.
    pub goal_reward: f64,
    /// Subtracted on the step the learner collides (with an agent, obstacle or the
    /// boundary). Default 5.
    pub collision_penalty: f64,
}

impl Default for RewardConfig {
    fn default() -> Self {
        Self {
            goal_weight: 1.0,
            energy_weight: 1.0,
            hierarchy_floor: Some(0.01),
            survival_floor: Some(0.01),
            goal_reward: 10.0,
            collision_penalty: 5.0,
        }
    }
}

/// A learning environment: a scene, its learners and reactive agents, and what the
/// learners observe and are rewarded for.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EnvConfig {
    /// A built-in scene's name or a scene file. Default `t_intersection`.
    pub scene: String,
    /// Draw a random interactive configuration from the scene's zones on every reset
    /// (default true). When false, every episode is the scene's own: its `external`
    /// agents are the learners and `learners`, `learner` and `others` are not used.
    pub sample: bool,
    /// How many learners (each an agent of profile `learner`). Default 1.
    pub learners: usize,
    /// The learners' agent profile; its planner must be `external`. Default `external`.
    pub learner: String,
    /// The reactive agents' profiles (names in `agents/` or paths), one agent each.
    /// Default `["ipg"]`.
    pub others: Vec<String>,
    /// Strategies switched off in every reactive planner that has them (as `eval
    /// --ablate`). Default none.
    pub ablate: Vec<String>,
    /// Plugin libraries to load before the scene is read. Default none.
    pub plugins: Vec<String>,
    /// Episode length in steps (truncation). Default `None`: the scene's `max_steps`.
    pub max_steps: Option<u64>,
    /// Actions in `[-1, 1]` scaled to the learner's limits (true) or in physical units
    /// (false, default).
    pub normalize_actions: bool,
    /// What learners observe.
    pub observation: ObservationConfig,
    /// What learners are rewarded for.
    pub reward: RewardConfig,
}

impl Default for EnvConfig {
    fn default() -> Self {
        Self {
            scene: "t_intersection".into(),
            sample: true,
            learners: 1,
            learner: "external".into(),
            others: vec!["ipg".into()],
            ablate: Vec::new(),
            plugins: Vec::new(),
            max_steps: None,
            normalize_actions: false,
            observation: ObservationConfig::default(),
            reward: RewardConfig::default(),
        }
    }
}

/// A parameter of an [`EnvConfig`] that is out of range: its name and what is allowed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{field}: {message}")]
pub struct EnvConfigError {
    /// The parameter, e.g. `reward.goal_weight`.
    pub field: String,
    /// What is wrong and what is allowed.
    pub message: String,
}

fn finite(field: &str, v: f64) -> Result<(), EnvConfigError> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(EnvConfigError {
            field: field.into(),
            message: format!("must be a finite number (got {v})"),
        })
    }
}

impl EnvConfig {
    /// Checks every parameter that does not need the scene (the scene, profiles and
    /// strategies are checked when the environment is made).
    pub fn validate(&self) -> Result<(), EnvConfigError> {
        let r = &self.reward;
        finite("reward.goal_weight", r.goal_weight)?;
        finite("reward.energy_weight", r.energy_weight)?;
        finite("reward.goal_reward", r.goal_reward)?;
        finite("reward.collision_penalty", r.collision_penalty)?;
        if let Some(f) = r.hierarchy_floor {
            finite("reward.hierarchy_floor", f)?;
        }
        if let Some(f) = r.survival_floor {
            finite("reward.survival_floor", f)?;
        }
        if self.sample && self.learners == 0 {
            return Err(EnvConfigError {
                field: "learners".into(),
                message: "must be at least 1".into(),
            });
        }
        if self.max_steps == Some(0) {
            return Err(EnvConfigError {
                field: "max_steps".into(),
                message: "must be at least 1".into(),
            });
        }
        if self.scene.trim().is_empty() {
            return Err(EnvConfigError {
                field: "scene".into(),
                message: "must name a built-in scene or a scene file".into(),
            });
        }
        Ok(())
    }
}
