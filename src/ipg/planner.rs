//! The `ipg` planner: each step the ego imagines a potential game with its k nearest
//! observed agents (assumed to share its interaction parameters and to head for their
//! estimated goals), solves it with iLQR from several initialisations, and applies only
//! its own first control. Agents never share plans.
//!
//! The paper's practical techniques are all here and all switchable: multiple solutions,
//! adaptive safety distance, conservative assumption, deadlock resolution (raising the
//! safety distance, or aggressive goal estimation), parameter randomisation.

// Index loops mirror the matrix formulas they implement.
#![allow(clippy::needless_range_loop)]

use std::collections::BTreeMap;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::game::{Game, GameAgent, InputBounds, ObstacleShape, ObstacleTerm, Walls};
use crate::agent::AgentId;
use crate::dynamics::{Control, Dynamics as Model, Limits, State};
use crate::geometry::{Shape, Vec2};
use crate::ilqr::{self, Settings, Status, Workspace};
use crate::planner::{
    BlindConfig, BuildContext, ConfigError, Observation, ObservedAgent, Plan, Planner,
    PlannerConfig, PlannerError, Prediction,
};
use crate::route::CostToGo;

fn d_horizon() -> usize {
    20
}
fn d_neighbours() -> usize {
    3
}
fn d_q() -> [f64; 4] {
    [0.01, 0.01, 0.0, 0.0]
}
fn d_r() -> [f64; 2] {
    [1.0, 1.0]
}
fn d_safety_weight() -> f64 {
    40.0
}
fn d_reverse_weight() -> f64 {
    10.0
}
fn d_safety_distance() -> f64 {
    1.5
}
fn d_obstacle_weight() -> f64 {
    40.0
}
fn d_obstacle_margin() -> f64 {
    0.1
}
fn d_bounds_weight() -> f64 {
    10.0
}
fn d_solver() -> Settings {
    Settings {
        max_iterations: 30,
        gradient_tolerance: 1e-3,
        ..Settings::default()
    }
}

/// Parameters of the `ipg` planner (paper, Appendix A table for the defaults).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IpgConfig {
    /// Planning horizon (steps of `plan_dt`). Default 20 (2 s at dt = 0.1).
    #[serde(default = "d_horizon")]
    pub horizon: usize,
    /// Time step of the imagined game (s); the first control is applied for the scene's
    /// dt. Default: the scene's dt. A coarser step looks further ahead at the same cost.
    /// The previous plan, shifted by one of its steps, still warm-starts the next solve
    /// (only a starting point: near enough when the two steps are close).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub plan_dt: Option<f64>,
    /// How many nearest observed agents join the imagined game. Default 3.
    #[serde(default = "d_neighbours")]
    pub neighbours: usize,
    /// Q: stage weights on `(px, py, theta, v) - goal`. Default [0.01, 0.01, 0, 0].
    #[serde(default = "d_q", alias = "Q")]
    pub goal_weights: [f64; 4],
    /// Qf: terminal weights. Default: `goal_weights`.
    #[serde(default, alias = "Qf", skip_serializing_if = "Option::is_none")]
    pub terminal_weights: Option<[f64; 4]>,
    /// R: weights on `(a, w)`. Default [1, 1].
    #[serde(default = "d_r", alias = "R")]
    pub input_weights: [f64; 2],
    /// D: pair safety weight. Default 40.
    #[serde(default = "d_safety_weight", alias = "D")]
    pub safety_weight: f64,
    /// B: reverse-driving weight. Default 10.
    #[serde(default = "d_reverse_weight", alias = "B")]
    pub reverse_weight: f64,
    /// d_safe: centre distance below which the pair penalty acts (m). Default 1.5
    /// (the paper's 1.2-2.0 range).
    #[serde(default = "d_safety_distance")]
    pub safety_distance: f64,
    /// Weight of obstacle and boundary penalties. Default 40.
    #[serde(default = "d_obstacle_weight")]
    pub obstacle_weight: f64,
    /// Obstacle penalties start this far beyond the body radius (m). Default 0.1.
    #[serde(default = "d_obstacle_margin")]
    pub obstacle_margin: f64,
    /// Weight of the soft input and speed limits. Default 10.
    #[serde(default = "d_bounds_weight")]
    pub bounds_weight: f64,
    /// iLQR settings. Defaults: 30 iterations, gradient tolerance 1e-3.
    #[serde(default = "d_solver")]
    pub solver: Settings,
    #[serde(default)]
    pub multiple_solutions: MultipleSolutions,
    #[serde(default)]
    pub adaptive_safety: AdaptiveSafety,
    #[serde(default)]
    pub conservative: Conservative,
    #[serde(default)]
    pub deadlock: DeadlockConfig,
    /// Per-agent parameter ranges sampled once from the agent's seed.
    #[serde(default)]
    pub randomize: Randomize,
    /// Estimated goals of others are set to where they are (they are assumed to yield)
    /// from the start. Default false.
    #[serde(default)]
    pub aggressive: bool,
    /// Within this distance of its goal (m), with nobody moving within `safety_distance`,
    /// the agent docks with a tracking law instead of planning: the paper's weak goal
    /// weights make the last metre not worth a turn. 0 switches docking off. Default 1.0.
    #[serde(default = "d_arrival")]
    pub arrival_distance: f64,
    /// Solve with hard constraints (pairs at least the sum of radii plus `margin` apart,
    /// bodies `margin` clear of obstacles) by the augmented-Lagrangian outer loop, as the
    /// paper's predecessor did. Off by default (several times slower).
    #[serde(default)]
    pub hard_constraints: HardConstraints,
    /// Replace the plan's first control when it would leave the ego unable to brake to a
    /// stop clear of walls, obstacles and others (assumed to brake too): by braking while
    /// turning as planned, straight, or fully to either side, whichever first can (not in
    /// the paper). Default true.
    #[serde(default = "yes")]
    pub safety_filter: bool,
    /// With nobody to play with, follow the route to the goal with the `blind` tracking
    /// law (true) or still solve the single-agent problem (false). Default true.
    #[serde(default = "yes")]
    pub track_when_alone: bool,
    /// Pull every player toward its goal along the shortest route around obstacles
    /// (toward the farthest route point in view) instead of the straight line, which
    /// in T-junctions and U-turns leads into walls. Not in the paper. Default true.
    #[serde(default = "yes")]
    pub route_guidance: bool,
    /// Agents that drop out of sight (behind a corner, behind the ego) are remembered
    /// standing where they were last seen for this long (s): without it an agent that
    /// steps aside behind a corner forgets whom it makes way for and steps back. 0
    /// forgets at once. Not in the paper. Default 2.0.
    #[serde(default = "d_memory")]
    pub memory: f64,
    /// A solve whose cost fell by less than this fraction over its last 3 iterations
    /// stops (status `stalled`): without it 79% of closed-loop solves grind to the
    /// iteration limit, and half their iterations come after the cost is within 1e-4 of
    /// where it ends. 0 switches this off (every solve runs to the gradient tolerance or
    /// `solver.max_iterations`). Not in the paper. Default 1e-3: 2-2.6x less time per
    /// step, success within the noise of 360 evaluation episodes (docs/results.md).
    #[serde(default = "d_stall")]
    pub stall_tolerance: f64,
}

fn d_stall() -> f64 {
    1e-3
}
fn d_memory() -> f64 {
    2.0
}

fn yes() -> bool {
    true
}
fn d_arrival() -> f64 {
    1.0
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
    /// Standard deviation of the noise: `[a, w]`. Default [0.3, 0.3].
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
    pub outer: crate::ilqr::AugmentedSettings,
}

impl Default for HardConstraints {
    fn default() -> Self {
        Self {
            enabled: false,
            margin: 0.05,
            outer: crate::ilqr::AugmentedSettings {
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

/// Uniform ranges `[low, high]` sampled once per agent.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Randomize {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub safety_distance: Option<[f64; 2]>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub safety_weight: Option<[f64; 2]>,
    /// Scales both position entries of `goal_weights`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub goal_weight_scale: Option<[f64; 2]>,
}

fn err(field: &str, msg: impl Into<String>) -> ConfigError {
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
    fn validate(&self) -> Result<(), ConfigError> {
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

/// The strategies of the `ipg` planner that `ipgsim eval --ablate` can switch off
/// (paper, Appendix B): `multiple_solutions`, `adaptive_safety`, `conservative`,
/// `deadlock` (detection and resolution), `randomize` (per-agent parameter ranges), and
/// two of ours: `safety_filter` (the braking check on the first control) and `memory`
/// (others remembered out of sight).
pub const STRATEGIES: &[&str] = &[
    "multiple_solutions",
    "adaptive_safety",
    "conservative",
    "deadlock",
    "randomize",
    "safety_filter",
    "memory",
];

#[typetag::serde(name = "ipg")]
impl PlannerConfig for IpgConfig {
    fn without_strategy(&self, strategy: &str) -> Option<std::sync::Arc<dyn PlannerConfig>> {
        let mut c = self.clone();
        match strategy {
            "multiple_solutions" => c.multiple_solutions.enabled = false,
            "adaptive_safety" => c.adaptive_safety.enabled = false,
            "conservative" => c.conservative.enabled = false,
            "deadlock" => c.deadlock.enabled = false,
            "randomize" => c.randomize = Randomize::default(),
            "safety_filter" => c.safety_filter = false,
            "memory" => c.memory = 0.0,
            _ => return None,
        }
        Some(std::sync::Arc::new(c))
    }

    fn build(&self, ctx: &BuildContext<'_>) -> Result<Box<dyn Planner>, ConfigError> {
        self.validate()?;
        if ctx.dynamics != Model::Unicycle {
            return Err(err(
                "type",
                "ipg plans for unicycle agents; this agent is holonomic",
            ));
        }
        let mut rng = ChaCha8Rng::seed_from_u64(ctx.seed);
        let mut p = self.clone();
        if let Some([lo, hi]) = p.randomize.safety_distance {
            p.safety_distance = rng.random_range(lo..=hi);
        }
        if let Some([lo, hi]) = p.randomize.safety_weight {
            p.safety_weight = rng.random_range(lo..=hi);
        }
        if let Some([lo, hi]) = p.randomize.goal_weight_scale {
            let s = rng.random_range(lo..=hi);
            p.goal_weights[0] *= s;
            p.goal_weights[1] *= s;
        }
        Ok(Box::new(IpgPlanner {
            radius: ctx.radius,
            cfg: p,
            rng,
            previous: BTreeMap::new(),
            workspaces: Vec::new(),
            single: None,
            history: Vec::new(),
            raised_until: None,
            yielding: BTreeMap::new(),
            fields: BTreeMap::new(),
            solo: BlindConfig::default().build(ctx)?,
            was_alone: false,
            seen: BTreeMap::new(),
        }))
    }
}

/// (step, ego position, neighbour positions): one entry of the deadlock window.
type Snapshot = (u64, Vec2, Vec<(AgentId, Vec2)>);

/// The `ipg` planner of one agent.
pub struct IpgPlanner {
    cfg: IpgConfig,
    radius: f64,
    rng: ChaCha8Rng,
    /// Last chosen plan's controls per agent id (for the warm start).
    previous: BTreeMap<AgentId, Vec<[f64; 2]>>,
    /// One workspace per initialisation, for the current game size.
    workspaces: Vec<Workspace>,
    /// Workspace of single-agent solves.
    single: Option<Workspace>,
    /// (step, ego position, neighbour positions) over the deadlock window.
    history: Vec<Snapshot>,
    /// Step until which the raised safety distance holds.
    raised_until: Option<u64>,
    /// Agents assumed to yield (aggressive planning): id -> step since.
    yielding: BTreeMap<AgentId, u64>,
    /// Route fields of the goals seen so far, by goal coordinates.
    fields: BTreeMap<(u64, u64), CostToGo>,
    /// The route follower used while nobody is around.
    solo: Box<dyn Planner>,
    was_alone: bool,
    /// Others last seen: id -> (step, what was seen).
    seen: BTreeMap<AgentId, (u64, ObservedAgent)>,
}

impl IpgPlanner {
    /// The agents in view plus those seen within `memory` seconds, standing where they
    /// were last seen; nearest first, ties by id (as observations are).
    fn remember(&mut self, obs: &Observation<'_>) -> Vec<ObservedAgent> {
        let keep = (self.cfg.memory / obs.dt).round() as u64;
        for o in obs.others {
            self.seen.insert(o.id, (obs.step, *o));
        }
        self.seen
            .retain(|_, (step, _)| obs.step.saturating_sub(*step) <= keep && keep > 0);
        let mut all: Vec<ObservedAgent> = obs.others.to_vec();
        for (step, o) in self.seen.values() {
            if *step != obs.step {
                let mut o = *o;
                o.state.v = 0.0;
                all.push(o);
            }
        }
        let p = obs.ego.state.position();
        all.sort_by(|a, b| {
            let da = (a.state.position() - p).norm();
            let db = (b.state.position() - p).norm();
            da.total_cmp(&db).then(a.id.cmp(&b.id))
        });
        all
    }

    /// The effective parameters after randomisation.
    pub fn config(&self) -> &IpgConfig {
        &self.cfg
    }

    /// Where each player (ego first, then `neighbours`) is pulled: its (estimated) goal,
    /// or with route guidance a stand-in goal along its route.
    fn goals(&mut self, obs: &Observation<'_>, neighbours: &[usize]) -> Vec<Vec2> {
        let mut players = vec![(obs.ego.state.position(), obs.ego.goal.position())];
        for &k in neighbours {
            let o = &obs.others[k];
            let goal = if self.cfg.aggressive || self.yielding.contains_key(&o.id) {
                o.state.position()
            } else {
                o.goal_estimate.position()
            };
            players.push((o.state.position(), goal));
        }
        if !self.cfg.route_guidance {
            return players.into_iter().map(|(_, g)| g).collect();
        }
        let clearance = self.radius + self.cfg.obstacle_margin;
        players
            .into_iter()
            .map(|(p, g)| {
                if (p - g).norm() < 0.5
                    || crate::route::segment_is_clear(obs.map, p, g, self.radius)
                {
                    return g;
                }
                let field = self
                    .fields
                    .entry((g.x.to_bits(), g.y.to_bits()))
                    .or_insert_with(|| CostToGo::build(obs.map, g, clearance));
                field.steer(obs.map, p, self.radius)
            })
            .collect()
    }

    fn game(&self, obs: &Observation<'_>, neighbours: &[usize], goals: &[Vec2]) -> (Game, f64) {
        let cfg = &self.cfg;
        let ego = &obs.ego;
        let qf = cfg.terminal_weights.unwrap_or(cfg.goal_weights);
        let ego_bounds = bounds(&ego.limits, 1.0);
        let factor = if cfg.conservative.enabled {
            cfg.conservative.factor
        } else {
            1.0
        };
        let goal_state =
            |s: State, g: Vec2, heading: Option<f64>| [g.x, g.y, heading.unwrap_or(s.theta), 0.0];
        let mut agents = vec![GameAgent {
            x0: to4(ego.state),
            goal: goal_state(ego.state, goals[0], ego.goal.heading),
            q: cfg.goal_weights,
            r: cfg.input_weights,
            qf,
            bounds: ego_bounds,
        }];
        for (n, &k) in neighbours.iter().enumerate() {
            let o = &obs.others[k];
            agents.push(GameAgent {
                x0: to4(o.state),
                goal: goal_state(o.state, goals[n + 1], o.goal_estimate.heading),
                q: cfg.goal_weights,
                r: cfg.input_weights,
                qf,
                // Others are imagined with the ego's limits, shrunk when conservative.
                bounds: bounds(&ego.limits, factor),
            });
        }
        // Safety distance: the ego's, raised by deadlock resolution, adapted to speed.
        let mut d_safe = cfg.safety_distance;
        if self.raised_until.is_some_and(|s| obs.step < s) {
            d_safe += cfg.deadlock.raise;
        }
        if cfg.adaptive_safety.enabled && !neighbours.is_empty() {
            let slowest = agents
                .iter()
                .map(|a| a.x0[3].abs())
                .fold(f64::INFINITY, f64::min);
            let r_max = neighbours
                .iter()
                .map(|&k| obs.others[k].radius)
                .fold(0.0f64, f64::max);
            // The default floor scales with the agent's own d_safe, so that agents that
            // differ in caution still differ when traffic is slow.
            let floor = cfg
                .adaptive_safety
                .min_distance
                .unwrap_or((0.75 * d_safe).max(self.radius + r_max + 0.2))
                .min(d_safe);
            let s = (slowest / cfg.adaptive_safety.full_speed).clamp(0.0, 1.0);
            d_safe = floor + (d_safe - floor) * s;
        }
        let clearance = self.radius + cfg.obstacle_margin;
        let mut obstacles: Vec<ObstacleTerm> = obs
            .map
            .obstacles
            .iter()
            .map(|o| ObstacleTerm {
                shape: ObstacleShape::from_shape(o.shape()),
                weight: cfg.obstacle_weight,
                clearance,
            })
            .collect();
        // Agents that will not move again are obstacles, not players.
        for o in obs.others.iter().filter(|o| o.is_static) {
            obstacles.push(ObstacleTerm {
                shape: ObstacleShape::from_shape(&Shape::Circle {
                    center: [o.state.x, o.state.y],
                    radius: o.radius,
                }),
                weight: cfg.obstacle_weight,
                clearance,
            });
        }
        let b = obs.map.boundary;
        let game = Game {
            dt: cfg.plan_dt.unwrap_or(obs.dt),
            agents,
            pair_weight: cfg.safety_weight,
            safety_distance: d_safe,
            reverse_weight: cfg.reverse_weight,
            obstacles,
            walls: Some(Walls {
                x_min: Some(b.min[0]),
                x_max: Some(b.max[0]),
                y_min: Some(b.min[1]),
                y_max: Some(b.max[1]),
                weight: cfg.obstacle_weight,
                clearance,
            }),
            bounds_weight: cfg.bounds_weight,
        };
        (game, d_safe)
    }

    /// Near the goal with nobody moving close by: drive onto it with a tracking law.
    fn dock(&mut self, obs: &Observation<'_>) -> Option<Plan> {
        let ego = &obs.ego;
        let to_goal = ego.goal.position() - ego.state.position();
        let dist = to_goal.norm();
        if dist > self.cfg.arrival_distance {
            return None;
        }
        let crowded = obs.others.iter().any(|o| {
            !o.is_static
                && (o.state.position() - ego.state.position()).norm() < self.cfg.safety_distance
        });
        if crowded {
            return None;
        }
        let s = ego.state;
        let (heading, v) = if dist <= 0.5 * ego.goal.tolerance {
            (ego.goal.heading.unwrap_or(s.theta), 0.0)
        } else {
            let h = to_goal.y.atan2(to_goal.x);
            let err = crate::geometry::wrap_angle(h - s.theta);
            (
                h,
                crate::planner::approach_speed(ego.limits.v_max, dist, err, ego.limits.a_max),
            )
        };
        let (a, w) = crate::planner::track(&s, heading, v, 3.0, &ego.limits, obs.dt);
        self.previous.clear();
        let mut plan = Plan::control(Control::Unicycle { a, w }).with_status("arrival");
        plan.diagnostics = vec![("distance_to_goal".into(), dist)];
        Some(plan)
    }

    /// Watches progress and starts a resolution when ego and neighbours are stuck.
    fn update_deadlock(&mut self, obs: &Observation<'_>, neighbours: &[usize]) -> bool {
        let d = self.cfg.deadlock;
        // Agents assumed to yield that move again get their real goals back.
        self.yielding.retain(|id, since| {
            let moving = obs
                .others
                .iter()
                .find(|o| o.id == *id)
                .is_some_and(|o| o.state.v.abs() > d.revert_speed);
            !(moving && obs.step > *since + 5) && obs.step < *since + d.hold as u64
        });
        if !d.enabled {
            return false;
        }
        let p = obs.ego.state.position();
        let near: Vec<(AgentId, Vec2)> = neighbours
            .iter()
            .map(|&k| (obs.others[k].id, obs.others[k].state.position()))
            .collect();
        self.history.push((obs.step, p, near));
        if self.history.len() > d.window {
            self.history.remove(0);
        }
        if self.history.len() < d.window || neighbours.is_empty() {
            return false;
        }
        let at_goal = (p - obs.ego.goal.position()).norm() <= 2.0 * obs.ego.goal.tolerance;
        let (_, p0, near0) = &self.history[0];
        let ego_stuck = (p - p0).norm() < d.displacement;
        let others_stuck = self.history.last().is_some_and(|(_, _, now)| {
            now.iter().all(|(id, q)| {
                near0
                    .iter()
                    .find(|(i, _)| i == id)
                    .is_none_or(|(_, q0)| (q - q0).norm() < d.displacement)
            })
        });
        if at_goal || !ego_stuck || !others_stuck {
            return false;
        }
        self.history.clear();
        if self.rng.random::<f64>() >= d.probability {
            return false;
        }
        let strategy = match d.strategy {
            DeadlockStrategy::Either => {
                if self.rng.random::<bool>() {
                    DeadlockStrategy::RaiseSafety
                } else {
                    DeadlockStrategy::Aggressive
                }
            }
            s => s,
        };
        match strategy {
            DeadlockStrategy::RaiseSafety => self.raised_until = Some(obs.step + d.hold as u64),
            _ => {
                for &k in neighbours {
                    self.yielding.insert(obs.others[k].id, obs.step);
                }
            }
        }
        true
    }

    /// Initial control sequences (flattened, `T x 2N`) to solve from.
    fn initialisations(
        &mut self,
        game: &Game,
        ids: &[AgentId],
        limits: &Limits,
        quiet_gap: f64,
    ) -> Vec<(&'static str, Vec<f64>)> {
        let n = game.n();
        let t_len = self.cfg.horizon;
        let nu = 2 * n;
        // The previous plan shifted by one step, per agent (zeros for newcomers).
        let mut warm = vec![0.0; t_len * nu];
        let mut have_warm = false;
        for (i, id) in ids.iter().enumerate() {
            if let Some(prev) = self.previous.get(id) {
                have_warm = true;
                for t in 0..t_len {
                    let src = prev.get(t + 1).or(prev.last()).copied().unwrap_or([0.0; 2]);
                    warm[t * nu + 2 * i] = src[0];
                    warm[t * nu + 2 * i + 1] = src[1];
                }
            }
        }
        let mut inits = vec![if have_warm {
            ("warm", warm)
        } else {
            ("zero", vec![0.0; t_len * nu])
        }];
        let m = self.cfg.multiple_solutions;
        // Far from everyone along the warm-started plan, the game is not yet an
        // interaction: one solve from the previous plan is as good as many.
        if !m.enabled || (have_warm && quiet(game, &inits[0].1, quiet_gap)) {
            return inits;
        }
        if have_warm {
            inits.push(("zero", vec![0.0; t_len * nu]));
        }
        let biases = [
            ("accelerate", [m.bias[0], 0.0]),
            ("decelerate", [-m.bias[0], 0.0]),
            ("left", [0.0, m.bias[1]]),
            ("right", [0.0, -m.bias[1]]),
        ];
        let na = Normal::new(0.0, m.std[0].max(1e-12)).expect("finite std");
        let nw = Normal::new(0.0, m.std[1].max(1e-12)).expect("finite std");
        for s in 0..m.noise_samples {
            let (name, bias) = biases[s % biases.len()];
            let mut u = vec![0.0; t_len * nu];
            for t in 0..t_len {
                for i in 0..n {
                    // Everyone gets the same bias (in a head-on meeting "all turn left"
                    // is the passing manoeuvre), plus independent noise.
                    u[t * nu + 2 * i] = bias[0] + na.sample(&mut self.rng);
                    u[t * nu + 2 * i + 1] = bias[1] + nw.sample(&mut self.rng);
                }
            }
            inits.push((name, u));
        }
        if m.single_agent {
            inits.push(("single_agent", self.single_agent_solutions(game)));
        }
        // Only from (near) standstill, where iLQR cannot find a turn by itself; in motion
        // it would mostly add plans that count on others to clear the way.
        if m.goal_directed && game.agents[0].x0[3].abs() < 0.1 {
            inits.push(("goal_directed", goal_directed(game, limits, t_len)));
        }
        inits
    }

    /// Each agent's plan alone (goal, input, obstacles; nobody else), stacked.
    fn single_agent_solutions(&mut self, game: &Game) -> Vec<f64> {
        let t_len = self.cfg.horizon;
        let n = game.n();
        let ws = self
            .single
            .get_or_insert_with(|| Workspace::new(4, 2, t_len));
        let mut out = vec![0.0; t_len * 2 * n];
        for i in 0..n {
            let solo = Game {
                agents: vec![game.agents[i].clone()],
                ..game.clone()
            };
            ws.us.fill(0.0);
            let x0 = solo.x0();
            let _ = ilqr::solve(&solo, &solo, &x0, &self.cfg.solver, ws);
            for t in 0..t_len {
                out[t * 2 * n + 2 * i] = ws.us[2 * t];
                out[t * 2 * n + 2 * i + 1] = ws.us[2 * t + 1];
            }
        }
        out
    }
}

/// Controls that turn the ego (agent 0) toward its goal and drive there, others idle.
fn goal_directed(game: &Game, limits: &Limits, t_len: usize) -> Vec<f64> {
    let n = game.n();
    let a0 = &game.agents[0];
    let mut s = State::new(a0.x0[0], a0.x0[1], a0.x0[2], a0.x0[3]);
    let goal = Vec2::new(a0.goal[0], a0.goal[1]);
    let mut u = vec![0.0; t_len * 2 * n];
    for t in 0..t_len {
        let d = goal - s.position();
        let heading = d.y.atan2(d.x);
        let err = crate::geometry::wrap_angle(heading - s.theta);
        let v = crate::planner::approach_speed(limits.v_max, d.norm(), err, limits.a_max);
        let (a, w) = crate::planner::track(&s, heading, v, 3.0, limits, game.dt);
        u[t * 2 * n] = a;
        u[t * 2 * n + 1] = w;
        s = Model::Unicycle
            .step(&s, &Control::Unicycle { a, w }, limits, game.dt)
            .unwrap_or(s);
    }
    u
}

/// Direction of the ego's first route leg (or of its goal when route guidance is off).
fn goals_direction(obs: &Observation<'_>, routed: bool) -> Option<Vec2> {
    let p = obs.ego.state.position();
    let g = obs.ego.goal.position();
    let target = if routed {
        let r = obs.ego.radius;
        *crate::route::plan_route(obs.map, p, g, r + 0.1, r).first()?
    } else {
        g
    };
    Some(target - p)
}

fn to4(s: State) -> [f64; 4] {
    [s.x, s.y, s.theta, s.v]
}

fn bounds(l: &Limits, factor: f64) -> InputBounds {
    InputBounds {
        a_max: l.a_max * factor,
        w_max: l.w_max * factor,
        v_max: l.v_max,
        v_min: Some(l.v_min),
    }
}

/// True when rolling out controls `u` keeps every pair of players at least `gap` apart.
fn quiet(game: &Game, u: &[f64], gap: f64) -> bool {
    let n = game.n();
    let horizon = u.len() / (2 * n);
    let mut x = game.x0();
    let mut next = x.clone();
    for t in 0..=horizon {
        for i in 0..n {
            for j in i + 1..n {
                let d = (x[4 * i] - x[4 * j]).hypot(x[4 * i + 1] - x[4 * j + 1]);
                if d < gap {
                    return false;
                }
            }
        }
        if t < horizon {
            ilqr::Dynamics::step(game, &x, &u[t * 2 * n..(t + 1) * 2 * n], &mut next);
            std::mem::swap(&mut x, &mut next);
        }
    }
    true
}

/// Iterations between duplicate checks of [`solve_merging`].
const MERGE_ROUND: usize = 3;

/// Solves every initialisation (in parallel, one workspace each) in rounds of
/// [`MERGE_ROUND`] iterations. After each round, of two solves whose controls are within
/// `tolerance` of each other at every step (they are descending into the same local
/// minimum), the costlier stops and is dropped (the earlier one on a tie): most
/// initialisations of a closed-loop game end in the same plan, and most of them used to
/// run to the iteration limit. Returns the reports and which solves were dropped.
/// A solve whose cost fell by less than the fraction `stall` over a round stops.
/// With both at 0 nothing is dropped or stopped: every solve runs to its end, bit for bit
/// as `ilqr::solve` would.
fn solve_merging(
    game: &Game,
    x0: &[f64],
    settings: &Settings,
    inits: &[(&'static str, Vec<f64>)],
    wss: &mut [Workspace],
    tolerance: f64,
    stall: f64,
) -> (Vec<ilqr::Report>, Vec<bool>) {
    let mut solves: Vec<ilqr::Solve> = wss
        .par_iter_mut()
        .zip(inits.par_iter())
        .map(|(ws, (_, u0))| {
            ws.us.copy_from_slice(u0);
            ilqr::Solve::start(game, game, x0, settings, ws)
        })
        .collect();
    let n = solves.len();
    let mut dropped = vec![false; n];
    let round = if tolerance > 0.0 || stall > 0.0 {
        MERGE_ROUND
    } else {
        settings.max_iterations
    };
    loop {
        let running = (0..n).filter(|&k| !dropped[k] && !solves[k].done()).count();
        if running == 0 {
            break;
        }
        wss.par_iter_mut()
            .zip(solves.par_iter_mut())
            .zip(dropped.par_iter())
            .filter(|((_, s), d)| !**d && !s.done())
            .for_each(|((ws, s), _)| {
                let before = s.report().cost;
                s.run(game, game, x0, settings, ws, round);
                if (before - s.report().cost) < stall * s.report().cost.abs() {
                    s.stop();
                }
            });
        if tolerance <= 0.0 {
            continue;
        }
        for a in 0..n {
            for b in a + 1..n {
                if dropped[a] || dropped[b] || (solves[a].done() && solves[b].done()) {
                    continue;
                }
                let close = wss[a]
                    .us
                    .iter()
                    .zip(&wss[b].us)
                    .all(|(p, q)| (p - q).abs() <= tolerance);
                if close {
                    let (ca, cb) = (solves[a].report().cost, solves[b].report().cost);
                    // NaN costs never merge (not close in any useful sense).
                    if cb >= ca {
                        dropped[b] = true;
                    } else if ca > cb {
                        dropped[a] = true;
                    }
                }
            }
        }
    }
    (solves.iter().map(|s| s.report()).collect(), dropped)
}

/// True when no two agents overlap and no agent is inside an obstacle along the plan.
fn collision_free(game: &Game, xs: &[f64], radii: &[f64]) -> bool {
    let n = game.n();
    let nx = 4 * n;
    let steps = xs.len() / nx;
    for t in 1..steps {
        let x = &xs[t * nx..(t + 1) * nx];
        for i in 0..n {
            let pi = Vec2::new(x[4 * i], x[4 * i + 1]);
            for j in i + 1..n {
                let pj = Vec2::new(x[4 * j], x[4 * j + 1]);
                if (pi - pj).norm() < radii[i] + radii[j] {
                    return false;
                }
            }
            for o in &game.obstacles {
                if o.shape.signed_distance(pi).0 < radii[i] {
                    return false;
                }
            }
        }
    }
    true
}

impl Planner for IpgPlanner {
    fn plan(&mut self, obs: &Observation<'_>) -> Result<Plan, PlannerError> {
        let remembered = self.remember(obs);
        let with_memory = Observation {
            others: &remembered,
            ..*obs
        };
        let obs = &with_memory;
        let neighbours: Vec<usize> = obs
            .others
            .iter()
            .enumerate()
            .filter(|(_, o)| !o.is_static)
            .map(|(k, _)| k)
            .take(self.cfg.neighbours)
            .collect();
        let deadlock = self.update_deadlock(obs, &neighbours);
        if let Some(plan) = self.dock(obs) {
            return Ok(plan);
        }
        // Hand over to the route follower only when it can take over smoothly: slow, or
        // already heading the way it would go (it brakes hard otherwise, and momentum
        // from the last interaction could carry the agent into a wall).
        let smooth = || {
            let s = obs.ego.state;
            let to = goals_direction(obs, self.cfg.route_guidance).unwrap_or(Vec2::zeros());
            s.v.abs() < 0.3 || crate::geometry::wrap_angle(to.y.atan2(to.x) - s.theta).abs() < 0.5
        };
        // The route follower ignores agents, so agents standing at their goals nearby
        // make the ego plan (they are obstacles of its game) rather than follow it.
        let p = obs.ego.state.position();
        let static_near = obs.others.iter().any(|o| {
            o.is_static && (o.state.position() - p).norm() < STATIC_NEAR + obs.ego.radius + o.radius
        });
        if neighbours.is_empty()
            && !static_near
            && self.cfg.track_when_alone
            && (self.was_alone || smooth())
        {
            if !self.was_alone {
                self.solo.reset(); // re-plan the route from where the interaction left us
                self.was_alone = true;
            }
            self.previous.clear();
            let mut plan = self.solo.plan(obs)?;
            if let Control::Unicycle { a, w } = plan.control
                && self.cfg.safety_filter
            {
                let (fa, fw) = safe_control(obs, (a, w));
                plan.control = Control::Unicycle { a: fa, w: fw };
            }
            return Ok(plan.with_status("alone"));
        }
        self.was_alone = false;
        let goals = self.goals(obs, &neighbours);
        let (game, d_safe) = self.game(obs, &neighbours, &goals);
        let ids: Vec<AgentId> = std::iter::once(obs.ego.id)
            .chain(neighbours.iter().map(|&k| obs.others[k].id))
            .collect();
        let radii: Vec<f64> = std::iter::once(obs.ego.radius)
            .chain(neighbours.iter().map(|&k| obs.others[k].radius))
            .collect();
        let (nx, nu, t_len) = (4 * game.n(), 2 * game.n(), self.cfg.horizon);
        let inits = self.initialisations(&game, &ids, &obs.ego.limits, d_safe + 1.0);
        if self.workspaces.len() < inits.len() || !self.workspaces[0].fits(nx, nu, t_len) {
            self.workspaces = (0..inits.len())
                .map(|_| Workspace::new(nx, nu, t_len))
                .collect();
        }
        let x0 = game.x0();
        let settings = self.cfg.solver;
        let hard = self.cfg.hard_constraints;
        let r_max = radii.iter().copied().fold(0.0f64, f64::max);
        let cons = super::GameConstraints {
            game: &game,
            pair_distance: 2.0 * r_max + hard.margin,
            obstacle_distance: self.radius + hard.margin,
        };
        let wss = &mut self.workspaces[..inits.len()];
        let (results, dropped) = if hard.enabled {
            let results: Vec<ilqr::Report> = wss
                .par_iter_mut()
                .zip(inits.par_iter())
                .map(|(ws, (_, u0))| {
                    ws.us.copy_from_slice(u0);
                    ilqr::solve_constrained(&game, &game, &cons, &x0, &settings, &hard.outer, ws)
                        .inner
                })
                .collect();
            let n = results.len();
            (results, vec![false; n])
        } else {
            let merge = self.cfg.multiple_solutions.merge_tolerance;
            solve_merging(
                &game,
                &x0,
                &settings,
                &inits,
                wss,
                merge,
                self.cfg.stall_tolerance,
            )
        };
        // Cheapest collision-free solution; the cheapest of all if none is.
        let usable = |k: usize| {
            !dropped[k] && results[k].status != Status::NonFinite && results[k].cost.is_finite()
        };
        let cheapest = |feasible_only: bool| {
            (0..results.len())
                .filter(|&k| usable(k))
                .filter(|&k| {
                    !feasible_only || collision_free(&game, &self.workspaces[k].xs, &radii)
                })
                .min_by(|&a, &b| results[a].cost.total_cmp(&results[b].cost).then(a.cmp(&b)))
        };
        let (best, feasible) = match cheapest(true) {
            Some(k) => (k, true),
            None => match cheapest(false) {
                Some(k) => (k, false),
                None => {
                    self.previous.clear();
                    return Err(PlannerError(format!(
                        "ipg: every iLQR solve failed ({})",
                        results[0].status.name()
                    )));
                }
            },
        };
        let ws = &self.workspaces[best];
        let report = results[best];
        let (mut a, mut w) = (ws.us[0], ws.us[1]);
        // Safety filter: soft penalties can lose against momentum, so the first control
        // must leave the ego able to brake to a stop clear of walls and of the others.
        let mut filtered = false;
        if self.cfg.safety_filter && a.is_finite() && w.is_finite() {
            let (fa, fw) = safe_control(obs, (a, w));
            filtered = (fa, fw) != (a, w);
            (a, w) = (fa, fw);
        }
        if !(a.is_finite() && w.is_finite()) {
            self.previous.clear();
            return Err(PlannerError(
                "ipg: solver returned a non-finite control".into(),
            ));
        }
        // Remember every agent's planned controls for the next warm start.
        self.previous.clear();
        for (i, id) in ids.iter().enumerate() {
            let seq = (0..t_len)
                .map(|t| [ws.us[t * nu + 2 * i], ws.us[t * nu + 2 * i + 1]])
                .collect();
            self.previous.insert(*id, seq);
        }
        let states = |i: usize| -> Vec<State> {
            (0..=t_len)
                .map(|t| {
                    let x = &ws.xs[t * nx + 4 * i..t * nx + 4 * i + 4];
                    State::new(x[0], x[1], x[2], x[3])
                })
                .collect()
        };
        let terms = game.trajectory_terms(&ws.xs, &ws.us);
        let mut plan = Plan::control(Control::Unicycle { a, w });
        plan.trajectory = states(0);
        plan.predictions = (1..game.n())
            .map(|i| Prediction {
                agent: ids[i],
                states: states(i),
            })
            .collect();
        plan.diagnostics = vec![
            ("cost".into(), report.cost),
            ("Q_term".into(), terms.ego_goal),
            ("D_term".into(), terms.safety),
            ("iterations".into(), report.iterations as f64),
            ("gradient_norm".into(), report.gradient_norm),
            ("candidates".into(), results.len() as f64),
            ("chosen".into(), best as f64),
            ("d_safe".into(), d_safe),
            ("neighbours".into(), neighbours.len() as f64),
            ("feasible".into(), if feasible { 1.0 } else { 0.0 }),
            ("deadlock".into(), if deadlock { 1.0 } else { 0.0 }),
            ("safety_filter".into(), if filtered { 1.0 } else { 0.0 }),
            ("yielding_assumed".into(), self.yielding.len() as f64),
        ];
        // e.g. "converged,from=warm" or "max_iterations,infeasible,from=left".
        plan.status = Some(format!(
            "{}{},from={}",
            report.status.name(),
            if feasible { "" } else { ",infeasible" },
            inits[best].0
        ));
        Ok(plan)
    }

    fn reset(&mut self) {
        self.seen.clear();
        self.previous.clear();
        self.history.clear();
        self.raised_until = None;
        self.yielding.clear();
    }
}

/// An agent standing at its goal closer than this (m, surface to surface) makes an agent
/// with nobody else around plan instead of following its route.
const STATIC_NEAR: f64 = 1.0;
/// Clearance kept by [`safe_control`] beyond touching (m).
const SAFE_MARGIN: f64 = 0.005;
/// Others farther than this (m, centre to centre) cannot meet the ego while both brake.
const SAFE_RANGE: f64 = 4.0;

/// The smallest clearance (body surface to walls, obstacles and the `others`) along one
/// step of the ego under `(a, w)` and then full braking without turning, while every
/// other brakes too (with the ego's acceleration bound, as the game assumes): what the
/// ego can still guarantee if everyone reacts.
fn stopping_clearance(
    map: &crate::map::Map,
    s: &State,
    c: (f64, f64),
    r: f64,
    others: &[(State, f64)],
    l: &Limits,
    dt: f64,
) -> f64 {
    let model = Model::Unicycle;
    let step = |s: &State, a: f64, w: f64| {
        model
            .step(s, &Control::Unicycle { a, w }, l, dt)
            .unwrap_or(*s)
    };
    let brake = |s: &State| step(s, (-s.v / dt).clamp(-l.a_max, l.a_max), 0.0);
    let clear = |x: &State, others: &[(State, f64)]| {
        let p = x.position();
        let walls = map.obstacle_distance(p).0.min(map.boundary_clearance(p)) - r;
        others
            .iter()
            .map(|(o, ro)| (o.position() - p).norm() - r - ro)
            .fold(walls, f64::min)
    };
    let mut x = step(s, c.0, c.1);
    let mut them: Vec<(State, f64)> = others.iter().map(|(o, ro)| (brake(o), *ro)).collect();
    let mut worst = clear(&x, &them);
    // At most as many steps as stopping from the top speed takes.
    let steps = ((l.v_max.max(-l.v_min) / (l.a_max * dt)).ceil() as usize).clamp(1, 200) + 1;
    for _ in 0..steps {
        if x.v == 0.0 && them.iter().all(|(o, _)| o.v == 0.0) {
            break;
        }
        x = brake(&x);
        for (o, _) in them.iter_mut() {
            *o = brake(o);
        }
        worst = worst.min(clear(&x, &them));
    }
    worst
}

/// `plan` if after it the ego can still come to a stop clear of walls and of the others
/// (all braking); else the first of braking with the planned turn, straight, fully
/// left, fully right that can; else whichever of them keeps the most clearance.
fn safe_control(obs: &Observation<'_>, plan: (f64, f64)) -> (f64, f64) {
    let (s, r, l, dt) = (&obs.ego.state, obs.ego.radius, &obs.ego.limits, obs.dt);
    let others: Vec<(State, f64)> = obs
        .others
        .iter()
        .filter(|o| (o.state.position() - s.position()).norm() < SAFE_RANGE + r + o.radius)
        .map(|o| (o.state, o.radius))
        .collect();
    let brake = (-s.v / dt).clamp(-l.a_max, l.a_max);
    let candidates = [
        plan,
        (brake, plan.1),
        (brake, 0.0),
        (brake, l.w_max),
        (brake, -l.w_max),
    ];
    let mut best = (f64::NEG_INFINITY, plan);
    for c in candidates {
        let clearance = stopping_clearance(obs.map, s, c, r, &others, l, dt);
        if clearance >= SAFE_MARGIN {
            return c;
        }
        if clearance > best.0 {
            best = (clearance, c);
        }
    }
    best.1
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two agents head-on in a 3 m wide corridor, each with a box to pass.
    fn head_on() -> Game {
        let agent = |x0: [f64; 4], gx: f64| GameAgent {
            x0,
            goal: [gx, 0.0, 0.0, 0.0],
            q: [0.05, 0.05, 0.0, 0.0],
            r: [0.5, 0.5],
            qf: [1.0, 1.0, 0.0, 0.5],
            bounds: InputBounds {
                a_max: 1.0,
                w_max: 1.5,
                v_max: 1.2,
                v_min: Some(-0.5),
            },
        };
        Game {
            dt: 0.1,
            agents: vec![
                agent([-2.0, 0.1, 0.0, 1.0], 4.0),
                agent([2.0, -0.1, std::f64::consts::PI, 1.0], -4.0),
            ],
            pair_weight: 40.0,
            safety_distance: 1.5,
            reverse_weight: 2.0,
            obstacles: vec![ObstacleTerm {
                shape: ObstacleShape::from_shape(&Shape::Rectangle {
                    center: [0.0, 1.2],
                    size: [1.0, 0.6],
                    angle: 0.0,
                }),
                weight: 200.0,
                clearance: 0.4,
            }],
            walls: Some(Walls {
                x_min: None,
                x_max: None,
                y_min: Some(-1.5),
                y_max: Some(1.5),
                weight: 200.0,
                clearance: 0.4,
            }),
            bounds_weight: 10.0,
        }
    }

    fn inits(nu: usize, t_len: usize) -> Vec<(&'static str, Vec<f64>)> {
        let biased = |a: f64, w: f64| {
            (0..t_len * nu)
                .map(|k| if k % 2 == 0 { a } else { w })
                .collect::<Vec<_>>()
        };
        vec![
            ("zero", vec![0.0; t_len * nu]),
            ("left", biased(0.0, 0.8)),
            ("right", biased(0.0, -0.8)),
            ("decelerate", biased(-0.8, 0.0)),
        ]
    }

    const NX: usize = 8;
    const NU: usize = 4;
    const T_LEN: usize = 20;

    /// `solve_merging` of the head-on game from [`inits`] with no merging and this stall
    /// tolerance: the reports, which were dropped, and the workspaces.
    fn solve_all(
        stall: f64,
        settings: &Settings,
    ) -> (Vec<ilqr::Report>, Vec<bool>, Vec<Workspace>) {
        let game = head_on();
        let inits = inits(NU, T_LEN);
        let mut wss: Vec<Workspace> = (0..inits.len())
            .map(|_| Workspace::new(NX, NU, T_LEN))
            .collect();
        let (reports, dropped) =
            solve_merging(&game, &game.x0(), settings, &inits, &mut wss, 0.0, stall);
        (reports, dropped, wss)
    }

    #[test]
    fn without_tolerances_every_solve_is_ilqr_solve_bit_for_bit() {
        let game = head_on();
        let (nx, nu, t_len) = (NX, NU, T_LEN);
        let x0 = game.x0();
        let settings = d_solver();
        let inits = inits(nu, t_len);
        let (reports, dropped, wss) = solve_all(0.0, &settings);
        assert!(dropped.iter().all(|d| !d));
        for (k, (_, u0)) in inits.iter().enumerate() {
            let mut ws = Workspace::new(nx, nu, t_len);
            ws.us.copy_from_slice(u0);
            let r = ilqr::solve(&game, &game, &x0, &settings, &mut ws);
            assert_eq!(r.cost.to_bits(), reports[k].cost.to_bits(), "init {k}");
            assert_eq!(r.iterations, reports[k].iterations);
            assert_eq!(ws.us, wss[k].us);
        }
    }

    #[test]
    fn stopping_stalled_solves_saves_iterations_and_keeps_the_best_plan_close() {
        let game = head_on();
        let x0 = game.x0();
        let start: Vec<f64> = inits(NU, T_LEN)
            .iter()
            .map(|(_, u)| ilqr::rollout(&game, &game, &x0, u, &mut vec![0.0; (T_LEN + 1) * NX]))
            .collect();
        // Gauss-Newton only: its linear convergence is what the stall rule cuts short (with
        // Newton steps, this game converges before the rule could act).
        let settings = Settings {
            newton_switch: 0.0,
            ..d_solver()
        };
        let (full, _, _) = solve_all(0.0, &settings);
        let (stalled, _, _) = solve_all(d_stall(), &settings);
        let its = |r: &[ilqr::Report]| r.iter().map(|r| r.iterations).sum::<usize>();
        assert!(
            its(&stalled) < its(&full),
            "{} iterations with the stall rule, {} without",
            its(&stalled),
            its(&full)
        );
        for (k, r) in stalled.iter().enumerate() {
            assert!(r.cost < start[k], "init {k} did not descend: {r:?}");
            assert!(r.iterations <= full[k].iterations);
        }
        let best = |r: &[ilqr::Report]| r.iter().map(|r| r.cost).fold(f64::INFINITY, f64::min);
        let (b_full, b_stalled) = (best(&full), best(&stalled));
        assert!(
            b_stalled <= b_full * 1.02,
            "best cost {b_stalled} with the stall rule, {b_full} without"
        );
    }
}
