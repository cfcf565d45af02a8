//! Parameters of the `ipg` planner: [`IpgConfig`] and its sub-configurations, their
//! defaults (one `Default` impl per struct; serde fills missing fields from it) and the
//! parameter checks of [`IpgConfig::validate`].

use serde::{Deserialize, Serialize};

use crate::ilqr::{AugmentedSettings, Settings};
use crate::planner::ConfigError;

/// Parameters of the `ipg` planner (paper, Appendix A table for the defaults).
///
/// Every field may be left out of a scene file; it then takes its value from
/// [`IpgConfig::default`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct IpgConfig {
    /// Planning horizon (steps of `plan_dt`). Default 20 (2 s at dt = 0.1).
    pub horizon: usize,
    /// Time step of the imagined game (s); the first control is applied for the scene's
    /// dt. Default: the scene's dt. A coarser step looks further ahead at the same cost.
    /// The previous plan, shifted by one of its steps, still warm-starts the next solve
    /// (only a starting point: near enough when the two steps are close).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub plan_dt: Option<f64>,
    /// How many nearest observed agents join the imagined game. Default 3.
    pub neighbours: usize,
    /// Q: stage weights on `(px, py, theta, v) - goal`. Default [0.01, 0.01, 0, 0].
    #[serde(alias = "Q")]
    pub goal_weights: [f64; 4],
    /// Qf: terminal weights. Default: `goal_weights`.
    #[serde(alias = "Qf", skip_serializing_if = "Option::is_none")]
    pub terminal_weights: Option<[f64; 4]>,
    /// R: weights on `(a, w)`. Default [1, 1].
    #[serde(alias = "R")]
    pub input_weights: [f64; 2],
    /// D: pair safety weight. Default 40.
    #[serde(alias = "D")]
    pub safety_weight: f64,
    /// B: reverse-driving weight. Default 10.
    #[serde(alias = "B")]
    pub reverse_weight: f64,
    /// d_safe: centre distance below which the pair penalty acts (m). Default 1.5
    /// (the paper's 1.2-2.0 range).
    pub safety_distance: f64,
    /// Weight of obstacle and boundary penalties. Default 40.
    pub obstacle_weight: f64,
    /// Obstacle penalties start this far beyond the body radius (m). Default 0.1.
    pub obstacle_margin: f64,
    /// Weight of the soft input and speed limits. Default 10.
    pub bounds_weight: f64,
    /// iLQR settings. Defaults: 30 iterations, gradient tolerance 1e-3, the rest as
    /// [`Settings::default`].
    pub solver: Settings,
    /// Several initialisations solved in parallel (strategy `multiple_solutions`).
    /// Default: [`MultipleSolutions::default`].
    pub multiple_solutions: MultipleSolutions,
    /// d_safe adapted to the slowest involved agent (strategy `adaptive_safety`).
    /// Default: [`AdaptiveSafety::default`].
    pub adaptive_safety: AdaptiveSafety,
    /// Others' input limits shrunk (strategy `conservative`).
    /// Default: [`Conservative::default`].
    pub conservative: Conservative,
    /// Deadlock detection and resolution (strategy `deadlock`).
    /// Default: [`DeadlockConfig::default`].
    pub deadlock: DeadlockConfig,
    /// On a detected deadlock, the agent that can clear the others' routes soonest drives
    /// to the nearest spot off them and waits until they have passed (strategy
    /// `give_way`; the `deadlock` resolutions act when nobody can). Not in the paper.
    /// Default: [`GiveWayConfig::default`].
    pub give_way: GiveWayConfig,
    /// Per-agent parameter ranges sampled once from the agent's seed (strategy
    /// `randomize`). Default: none.
    pub randomize: Randomize,
    /// Estimated goals of others are set to where they are (they are assumed to yield)
    /// from the start. Default false.
    pub aggressive: bool,
    /// Within this distance of its goal (m), with nobody moving within `safety_distance`,
    /// the agent docks with a tracking law instead of planning: the paper's weak goal
    /// weights make the last metre not worth a turn. 0 switches docking off. Default 1.0.
    pub arrival_distance: f64,
    /// Solve with hard constraints (pairs at least the sum of radii plus `margin` apart,
    /// bodies `margin` clear of obstacles) by the augmented-Lagrangian outer loop, as the
    /// paper's predecessor did. Off by default (several times slower).
    pub hard_constraints: HardConstraints,
    /// Replace the plan's first control when it would leave the ego unable to brake to a
    /// stop clear of walls, obstacles and others (assumed to brake too): by braking while
    /// turning as planned, straight, or fully to either side, whichever first can (not in
    /// the paper). Default true.
    pub safety_filter: bool,
    /// Agents known not to react to others (`blind` ones: their planner says so) are
    /// imagined driving their own way: along their route to their goal at their speed
    /// (the difference from those predicted inputs weighs `NON_REACTIVE_INPUT_WEIGHT` in
    /// the game), so giving way is the ego's alone, and the distance kept while one is
    /// among the players is not shrunk by `adaptive_safety`. False
    /// plays them as cooperative players, as the paper does every agent. (The safety
    /// filter still expects everyone to brake: expecting them to keep going left the ego
    /// no safe manoeuvre more often, and the fallback then drove it into them.) Not in
    /// the paper. Default true.
    pub predict_non_reactive: bool,
    /// With nobody to play with, follow the route to the goal with the `blind` tracking
    /// law (true) or still solve the single-agent problem (false). Default true.
    pub track_when_alone: bool,
    /// Pull every player toward its goal along the shortest route around obstacles
    /// (toward the farthest route point in view) instead of the straight line, which
    /// in T-junctions and U-turns leads into walls. Not in the paper. Default true.
    pub route_guidance: bool,
    /// Agents that drop out of sight (behind a corner, behind the ego) are remembered
    /// standing where they were last seen for this long (s): without it an agent that
    /// steps aside behind a corner forgets whom it makes way for and steps back. 0
    /// forgets at once. Not in the paper. Default 2.0.
    pub memory: f64,
    /// A solve whose cost fell by less than this fraction over its last 3 iterations
    /// stops (status `stalled`): without it 79% of closed-loop solves grind to the
    /// iteration limit, and half their iterations come after the cost is within 1e-4 of
    /// where it ends. 0 switches this off (every solve runs to the gradient tolerance or
    /// `solver.max_iterations`). Not in the paper. Default 1e-3: 2-2.6x less time per
    /// step, success within the noise of 360 evaluation episodes (docs/results.md).
    pub stall_tolerance: f64,
}

impl Default for IpgConfig {
    fn default() -> Self {
        Self {
            horizon: 20,
            plan_dt: None,
            neighbours: 3,
            goal_weights: [0.01, 0.01, 0.0, 0.0],
            terminal_weights: None,
            input_weights: [1.0, 1.0],
            safety_weight: 40.0,
            reverse_weight: 10.0,
            safety_distance: 1.5,
            obstacle_weight: 40.0,
            obstacle_margin: 0.1,
            bounds_weight: 10.0,
            solver: Settings {
                max_iterations: 30,
                gradient_tolerance: 1e-3,
                ..Settings::default()
            },
            multiple_solutions: MultipleSolutions::default(),
            adaptive_safety: AdaptiveSafety::default(),
            conservative: Conservative::default(),
            deadlock: DeadlockConfig::default(),
            give_way: GiveWayConfig::default(),
            randomize: Randomize::default(),
            aggressive: false,
            arrival_distance: 1.0,
            hard_constraints: HardConstraints::default(),
            safety_filter: true,
            predict_non_reactive: true,
            track_when_alone: true,
            route_guidance: true,
            memory: 2.0,
            stall_tolerance: 1e-3,
        }
    }
}

/// Several initialisations solved in parallel; the cheapest collision-free plan wins.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MultipleSolutions {
    /// Default true. Off: one solve from the previous plan (or zeros), as the
    /// paper's "single solution" ablation.
    pub enabled: bool,
    /// Gaussian-noise initialisations, biased in turn to accelerate, decelerate, turn
    /// left, turn right. Default 4.
    pub noise_samples: usize,
    /// Bias of the noise means: `[a (m/s^2), w (rad/s)]`. Default [0.8, 0.8].
    pub bias: [f64; 2],
    /// Standard deviation of the noise: `[a (m/s^2), w (rad/s)]`. Default [0.3, 0.3].
    pub std: [f64; 2],
    /// Also start from every agent's single-agent solution. Default true.
    pub single_agent: bool,
    /// At standstill, also start from the ego turning toward its goal and driving there
    /// (a tracking law rolled out): iLQR cannot find a turn from standstill by itself, since
    /// at v = 0 the heading does not move the position to first order. Not in the paper.
    /// Default true.
    pub goal_directed: bool,
    /// Two initialisations whose iterates' controls agree within this (max over steps and
    /// entries, in m/s^2 and rad/s) are taken to descend into the same plan: the costlier
    /// is dropped (checked every 3 iterations). 0 solves every initialisation to its end.
    /// Not in the paper. Default 0: it saves iterations, but the plan then chosen among
    /// near-equal candidates differs in the last bits, and the chaotic three-agent hallway
    /// came out worse in measurements (README, Performance).
    pub merge_tolerance: f64,
    /// How often every initialisation is solved (s); in between, only the warm start.
    /// A new player, no previous plan, the ego at standstill, a deadlock resolution
    /// starting, or a warm-started plan that collides explores at once. Not in the paper.
    /// Default 0: explore every step, as the paper. It trades fidelity for speed: at 0.3
    /// the learning environment steps 1.7x faster, but the three-agent T-intersection
    /// succeeds in 39/60 episodes instead of 45/60 (docs/performance.md).
    pub interval: f64,
}

impl Default for MultipleSolutions {
    fn default() -> Self {
        Self {
            enabled: true,
            noise_samples: 4,
            bias: [0.8, 0.8],
            std: [0.3, 0.3],
            single_agent: true,
            goal_directed: true,
            merge_tolerance: 0.0,
            interval: 0.0,
        }
    }
}

/// d_safe from the slowest involved agent: small when traffic is slow.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AdaptiveSafety {
    /// Default true.
    pub enabled: bool,
    /// d_safe when the slowest agent stands still (m). Default: 0.75 of the agent's
    /// d_safe, but at least the sum of radii + 0.2.
    pub min_distance: Option<f64>,
    /// At or above this slowest speed d_safe is the full `safety_distance` (m/s). Default 0.6.
    pub full_speed: f64,
}

impl Default for AdaptiveSafety {
    fn default() -> Self {
        Self {
            enabled: true,
            min_distance: None,
            full_speed: 0.6,
        }
    }
}

/// Others' input limits shrunk: the ego expects no drastic moves from them.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Conservative {
    /// Default true.
    pub enabled: bool,
    /// Others' `a_max` and `w_max` are multiplied by this, in (0, 1]. Default 0.5.
    pub factor: f64,
}

impl Default for Conservative {
    fn default() -> Self {
        Self {
            enabled: true,
            factor: 0.5,
        }
    }
}

/// Settings of the augmented-Lagrangian outer loop.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct HardConstraints {
    /// Default false.
    pub enabled: bool,
    /// Extra distance beyond touching (m). Default 0.05.
    pub margin: f64,
    /// The outer loop's settings. Default: 5 outer iterations, the rest as
    /// [`AugmentedSettings::default`].
    pub outer: AugmentedSettings,
}

impl Default for HardConstraints {
    fn default() -> Self {
        Self {
            enabled: false,
            margin: 0.05,
            outer: AugmentedSettings {
                outer_iterations: 5,
                ..Default::default()
            },
        }
    }
}

/// How a detected deadlock is broken.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DeadlockStrategy {
    /// Raise the ego's safety distance (it yields more readily).
    RaiseSafety,
    /// Assume the others yield: their estimated goals become their positions until they move.
    Aggressive,
    /// Pick one of the two at random each time.
    Either,
}

/// Deadlock detection and resolution.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DeadlockConfig {
    /// Default true.
    pub enabled: bool,
    /// Steps over which progress is judged. Default 30.
    pub window: usize,
    /// Less displacement than this over the window (ego and neighbours) is no progress (m).
    /// Default 0.15.
    pub displacement: f64,
    /// Default `either`.
    pub strategy: DeadlockStrategy,
    /// Chance that this agent acts on a detected deadlock (so that not all do). Default 0.5.
    pub probability: f64,
    /// Safety distance added by `raise_safety` (m). Default 0.4.
    pub raise: f64,
    /// Steps a resolution stays active. Default 40.
    pub hold: usize,
    /// An agent assumed to yield counts as moving again above this speed (m/s). Default 0.15.
    pub revert_speed: f64,
}

impl Default for DeadlockConfig {
    fn default() -> Self {
        Self {
            enabled: true,
            window: 30,
            displacement: 0.15,
            strategy: DeadlockStrategy::Either,
            probability: 0.5,
            raise: 0.4,
            hold: 40,
            revert_speed: 0.15,
        }
    }
}

/// Giving way on a deadlock (see [`IpgConfig::give_way`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GiveWayConfig {
    /// Default true.
    pub enabled: bool,
    /// A body this close to another's route (m, surface to route, beyond both radii) is
    /// in its way; the spot keeps this far off. Default 0.1.
    pub margin: f64,
    /// The spot keeps this far from the others' routes (m, centre to route) where some
    /// spot within `max_distance` can, else only the bodies and `margin`: the others'
    /// games keep about a safety distance and would stop short of a spot closer than it.
    /// The same for every agent of a profile (not its own randomised safety distance), so
    /// that all agree on who makes way. Default 1.5.
    pub clearance: f64,
    /// Longest drive to a spot (m, along the way); no spot within it, no giving way.
    /// Default 30.
    pub max_distance: f64,
    /// Steps a yielding holds at most, whether or not the others have passed.
    /// Default 200 (20 s at dt 0.1).
    pub hold: usize,
}

impl Default for GiveWayConfig {
    fn default() -> Self {
        Self {
            enabled: true,
            margin: 0.1,
            clearance: 1.5,
            max_distance: 30.0,
            hold: 200,
        }
    }
}

/// Uniform ranges `[low, high]` sampled once per agent.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Randomize {
    /// Range of `safety_distance` (m). Default: none (not randomised).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub safety_distance: Option<[f64; 2]>,
    /// Range of `safety_weight`. Default: none (not randomised).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub safety_weight: Option<[f64; 2]>,
    /// Scales both position entries of `goal_weights`. Default: none (not randomised).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub goal_weight_scale: Option<[f64; 2]>,
}

/// A configuration error of `field`.
pub(super) fn err(field: &str, msg: impl Into<String>) -> ConfigError {
    ConfigError::new(field, msg)
}

fn nonneg(field: &str, v: f64) -> Result<(), ConfigError> {
    if v >= 0.0 && v.is_finite() {
        Ok(())
    } else {
        Err(err(field, format!("must be finite and >= 0 (got {v})")))
    }
}

fn positive(field: &str, v: f64) -> Result<(), ConfigError> {
    if v > 0.0 && v.is_finite() {
        Ok(())
    } else {
        Err(err(field, format!("must be finite and > 0 (got {v})")))
    }
}

fn range(field: &str, r: Option<[f64; 2]>) -> Result<(), ConfigError> {
    if let Some([lo, hi]) = r
        && !(lo >= 0.0 && lo <= hi && hi.is_finite())
    {
        return Err(err(
            field,
            format!("needs 0 <= low <= high (got [{lo}, {hi}])"),
        ));
    }
    Ok(())
}

impl IpgConfig {
    /// Checks every parameter (the first bad one is reported, named by its path, e.g.
    /// `deadlock.window`): sizes within bounds (`horizon` in 1..=1000, `neighbours` at
    /// most 16, `multiple_solutions.noise_samples` at most 64, `deadlock.window` in
    /// 1..=100000, at least one outer iteration), weights, tolerances and distances
    /// finite and non-negative (input weights, `safety_distance`, `plan_dt`,
    /// `adaptive_safety.min_distance` and `full_speed` positive), `conservative.factor`
    /// in (0, 1], `deadlock.probability` in [0, 1], the solver's own settings, and the
    /// `randomize` ranges `0 <= low <= high`. [`PlannerConfig::build`] calls it first.
    ///
    /// [`PlannerConfig::build`]: crate::planner::PlannerConfig::build
    pub fn validate(&self) -> Result<(), ConfigError> {
        // Upper bounds keep a typo from allocating gigabytes.
        if !(1..=1000).contains(&self.horizon) {
            return Err(err(
                "horizon",
                format!("must be in 1..=1000 (got {})", self.horizon),
            ));
        }
        if let Some(dt) = self.plan_dt {
            positive("plan_dt", dt)?;
        }
        if self.neighbours > 16 {
            return Err(err(
                "neighbours",
                format!("must be at most 16 (got {})", self.neighbours),
            ));
        }
        if self.multiple_solutions.noise_samples > 64 {
            return Err(err(
                "multiple_solutions.noise_samples",
                format!(
                    "must be at most 64 (got {})",
                    self.multiple_solutions.noise_samples
                ),
            ));
        }
        for (k, w) in self.goal_weights.iter().enumerate() {
            nonneg(&format!("goal_weights[{k}]"), *w)?;
        }
        if let Some(qf) = &self.terminal_weights {
            for (k, w) in qf.iter().enumerate() {
                nonneg(&format!("terminal_weights[{k}]"), *w)?;
            }
        }
        for (k, w) in self.input_weights.iter().enumerate() {
            positive(&format!("input_weights[{k}]"), *w)?;
        }
        nonneg("safety_weight", self.safety_weight)?;
        nonneg("reverse_weight", self.reverse_weight)?;
        positive("safety_distance", self.safety_distance)?;
        nonneg("obstacle_weight", self.obstacle_weight)?;
        nonneg("stall_tolerance", self.stall_tolerance)?;
        nonneg(
            "multiple_solutions.merge_tolerance",
            self.multiple_solutions.merge_tolerance,
        )?;
        nonneg(
            "multiple_solutions.interval",
            self.multiple_solutions.interval,
        )?;
        nonneg("obstacle_margin", self.obstacle_margin)?;
        nonneg("bounds_weight", self.bounds_weight)?;
        nonneg("arrival_distance", self.arrival_distance)?;
        nonneg("hard_constraints.margin", self.hard_constraints.margin)?;
        if self.hard_constraints.outer.outer_iterations == 0 {
            return Err(err(
                "hard_constraints.outer.outer_iterations",
                "must be at least 1",
            ));
        }
        self.solver
            .validate()
            .map_err(|(f, m)| err(&format!("solver.{f}"), m))?;
        let m = &self.multiple_solutions;
        for k in 0..2 {
            nonneg(&format!("multiple_solutions.bias[{k}]"), m.bias[k])?;
            nonneg(&format!("multiple_solutions.std[{k}]"), m.std[k])?;
        }
        if let Some(d) = self.adaptive_safety.min_distance {
            positive("adaptive_safety.min_distance", d)?;
        }
        positive(
            "adaptive_safety.full_speed",
            self.adaptive_safety.full_speed,
        )?;
        let f = self.conservative.factor;
        if !(f > 0.0 && f <= 1.0) {
            return Err(err(
                "conservative.factor",
                format!("must be in (0, 1] (got {f})"),
            ));
        }
        let d = &self.deadlock;
        if !(1..=100_000).contains(&d.window) {
            return Err(err(
                "deadlock.window",
                format!("must be in 1..=100000 (got {})", d.window),
            ));
        }
        nonneg("deadlock.displacement", d.displacement)?;
        if !(0.0..=1.0).contains(&d.probability) {
            return Err(err(
                "deadlock.probability",
                format!("must be in [0, 1] (got {})", d.probability),
            ));
        }
        nonneg("deadlock.raise", d.raise)?;
        nonneg("deadlock.revert_speed", d.revert_speed)?;
        nonneg("give_way.margin", self.give_way.margin)?;
        nonneg("give_way.clearance", self.give_way.clearance)?;
        nonneg("give_way.max_distance", self.give_way.max_distance)?;
        nonneg("memory", self.memory)?;
        range("randomize.safety_distance", self.randomize.safety_distance)?;
        range("randomize.safety_weight", self.randomize.safety_weight)?;
        range(
            "randomize.goal_weight_scale",
            self.randomize.goal_weight_scale,
        )?;
        Ok(())
    }
}

#[cfg(test)]
mod tests;
