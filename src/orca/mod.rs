//! `orca`: optimal reciprocal collision avoidance (van den Berg et al. 2011), the paper's
//! baseline, as the reference library RVO2 computes it.
//!
//! Each step an agent builds half-planes of admissible velocities ([`lines`]): obstacle
//! lines first (kept hard), then one per neighbour (each side takes half the avoidance),
//! and picks the admissible velocity nearest its preferred one: by default with clarabel
//! ([`socp`]), or with RVO2's exact incremental 2-D programs ([`lp2d`]). When the lines
//! conflict it takes the velocity that least violates the agent lines.
//!
//! Holonomic agents apply the velocity directly. Unicycle agents (the paper's baseline)
//! prefer the first velocity of a single-agent trajectory optimisation to their goal (the
//! `ipg` planner's iLQR with nobody else) and track the ORCA velocity with `(a, w)`; with
//! `nonholonomic` ([`nonholonomic`]) they choose it among the velocities they can track
//! within a bound, with radii enlarged by that bound (Alonso-Mora et al. 2010).

pub mod lines;
pub mod lp2d;
pub mod nonholonomic;
pub mod socp;

use serde::{Deserialize, Serialize};

use crate::dynamics::{Control, Dynamics};
use crate::geometry::{Vec2, wrap_angle};
use crate::planner::{
    BuildContext, ConfigError, Observation, Plan, Planner, PlannerConfig, PlannerError,
};
use crate::route::plan_route;
use crate::steering::track;
pub use lines::{Body, Horizons, Line, Obstacles};
pub use nonholonomic::{NonholonomicConfig, Trackable};
pub use socp::{Disc, SolverCache};

/// Which solver picks the velocity.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Solver {
    /// The convex program on clarabel (supports the reachability cone).
    #[default]
    Clarabel,
    /// RVO2's exact incremental 2-D linear programs: fastest, for large crowds.
    Lp2d,
}

/// How the velocity was found.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Selection {
    /// The preferred velocity already satisfied every line.
    Preferred,
    /// The nearest admissible velocity.
    Solved,
    /// No admissible velocity: the least-violating one.
    Fallback,
    /// Neither solve gave a velocity: stand still.
    Failed,
}

impl Selection {
    /// The name shown as the plan's status (`preferred`, `solved`, `fallback`, `failed`).
    pub fn name(self) -> &'static str {
        match self {
            Selection::Preferred => "preferred",
            Selection::Solved => "solved",
            Selection::Fallback => "fallback",
            Selection::Failed => "failed",
        }
    }
}

/// Picks the new velocity from the lines (`n_obstacle` obstacle lines first). `reach`
/// (clarabel only) additionally bounds the change from the current velocity.
pub fn select_velocity(
    solver: Solver,
    lines: &[Line],
    n_obstacle: usize,
    max_speed: f64,
    preferred: Vec2,
    reach: Option<Disc>,
) -> (Vec2, Selection, Option<String>) {
    select_velocity_cached(solver, lines, n_obstacle, max_speed, preferred, reach, None)
}

/// [`select_velocity`] with clarabel solvers kept in `cache` between calls (one cache per
/// agent: see [`SolverCache`]).
pub fn select_velocity_cached(
    solver: Solver,
    lines: &[Line],
    n_obstacle: usize,
    max_speed: f64,
    preferred: Vec2,
    reach: Option<Disc>,
    mut cache: Option<&mut SolverCache>,
) -> (Vec2, Selection, Option<String>) {
    let within_reach = |v: Vec2| reach.is_none_or(|d| (v - d.centre).norm() <= d.radius);
    if preferred.norm_squared() <= max_speed * max_speed
        && lines.iter().all(|l| l.violation(preferred) <= 0.0)
        && within_reach(preferred)
    {
        return (preferred, Selection::Preferred, None);
    }
    match solver {
        Solver::Lp2d => {
            let (v, fallback) = lp2d::select(lines, n_obstacle, max_speed, preferred);
            if v.iter().all(|c| c.is_finite()) {
                let s = if fallback {
                    Selection::Fallback
                } else {
                    Selection::Solved
                };
                (v, s, None)
            } else {
                let why = "lp2d gave a non-finite velocity".to_string();
                (Vec2::zeros(), Selection::Failed, Some(why))
            }
        }
        Solver::Clarabel => {
            let speed = Disc {
                centre: Vec2::zeros(),
                radius: max_speed,
            };
            // Proving infeasibility costs clarabel as many iterations as solving; when the
            // lines clearly conflict, go straight to the fallback.
            let nearest = if clearly_conflicting(lines, n_obstacle, max_speed, preferred) {
                Err(socp::SolveError::Infeasible)
            } else {
                socp::nearest(
                    lines,
                    &speed,
                    reach.as_ref(),
                    preferred,
                    cache.as_deref_mut(),
                )
            };
            match nearest {
                Ok(v) => (v, Selection::Solved, None),
                Err(first) => {
                    match socp::least_violation(lines, n_obstacle, &speed, reach.as_ref(), cache) {
                        Ok((v, _)) => (v, Selection::Fallback, Some(first.to_string())),
                        Err(e) => (
                            Vec2::zeros(),
                            Selection::Failed,
                            Some(format!("{first}; fallback: {e}")),
                        ),
                    }
                }
            }
        }
    }
}

/// Least violation (relative to the lines' largest offset, at least 1 m/s) above which no
/// velocity satisfies the lines for clarabel either: 10 times its loosest feasibility
/// tolerance (`reduced_tol_feas` 1e-4, for `AlmostSolved`). Checked on the dense Circle
/// (190 000 such cases): clarabel proved every one infeasible.
const CLEAR_CONFLICT: f64 = 1e-3;

/// True when the lines leave no velocity inside the speed disc by a clear margin, by RVO2's
/// exact programs (microseconds): the obstacle lines can be kept and the agent lines then
/// still cannot all be met within `CLEAR_CONFLICT`.
fn clearly_conflicting(lines: &[Line], n_obstacle: usize, max_speed: f64, preferred: Vec2) -> bool {
    let (v, satisfied) = lp2d::program2(lines, max_speed, preferred, false);
    if satisfied == lines.len() || satisfied < n_obstacle {
        return false;
    }
    let v = lp2d::program3(lines, n_obstacle, satisfied, max_speed, v);
    let (obstacle, agent) = lines.split_at(n_obstacle);
    let scale = lines
        .iter()
        .map(|l| lines::det(l.direction, l.point).abs())
        .fold(1.0, f64::max);
    let worst = agent.iter().map(|l| l.violation(v)).fold(0.0, f64::max);
    obstacle.iter().all(|l| l.violation(v) <= 1e-9) && worst > CLEAR_CONFLICT * scale
}

/// The reference library's preferred velocity: toward `target`, shortened to `speed`.
pub fn preferred_velocity(position: Vec2, target: Vec2, speed: f64) -> Vec2 {
    at_most(target - position, speed)
}

/// `v` shortened to length `speed` when longer.
fn at_most(v: Vec2, speed: f64) -> Vec2 {
    let n = v.norm();
    if n > speed { v * (speed / n) } else { v }
}

/// Parameters of the `orca` planner. Defaults are those of RVO2's examples.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OrcaConfig {
    /// Look-ahead for agents (s), > 0. Default 10 (RVO2 `timeHorizon`).
    pub time_horizon: f64,
    /// Look-ahead for obstacles (s), > 0. Default 10 (RVO2 `timeHorizonObst`).
    pub time_horizon_obst: f64,
    /// Neighbours farther than this (centre to centre, m) are ignored, > 0. Default 15
    /// (RVO2 `neighborDist`). The agent's perception range should be at least this.
    pub neighbor_dist: f64,
    /// At most this many nearest neighbours, >= 1. Default 10 (RVO2 `maxNeighbors`).
    pub max_neighbors: usize,
    /// Preferred speed (m/s), > 0. Default: the agent's `v_max`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub pref_speed: Option<f64>,
    /// `clarabel` (default) or `lp2d`.
    pub solver: Solver,
    /// Unicycle agents, clarabel only: also require `||v - v_now|| <= a_max dt`, so the
    /// chosen velocity is reachable this step. Default false.
    pub reachable: bool,
    /// Holonomic agents: head for the next visible waypoint of a route around obstacles
    /// (true) or straight at the goal as RVO2's examples do (false). Default true; on open
    /// maps both are the same.
    pub follow_route: bool,
    /// Unicycle tracking without `nonholonomic`: turn-rate gain on heading error (1/s),
    /// > 0. Default 2.
    pub heading_gain: f64,
    /// Extra radius the ego reasons with (m), >= 0: room for a unicycle that cannot follow
    /// the ORCA velocity exactly. Default 0 (RVO2).
    pub radius_margin: f64,
    /// Unicycle agents: non-holonomic ORCA (trackable velocities, radii enlarged by the
    /// tracking error). Default off.
    pub nonholonomic: NonholonomicConfig,
}

/// The defaults, in one place (serde fills missing fields from here): RVO2's examples'.
impl Default for OrcaConfig {
    fn default() -> Self {
        Self {
            time_horizon: 10.0,
            time_horizon_obst: 10.0,
            neighbor_dist: 15.0,
            max_neighbors: 10,
            pref_speed: None,
            solver: Solver::default(),
            reachable: false,
            follow_route: true,
            heading_gain: 2.0,
            radius_margin: 0.0,
            nonholonomic: NonholonomicConfig::default(),
        }
    }
}

impl OrcaConfig {
    /// Checks the parameters: horizons, `neighbor_dist`, `heading_gain` and `pref_speed`
    /// finite and > 0, `radius_margin` finite and >= 0, `max_neighbors` at least 1, and
    /// `reachable` only with `solver: clarabel`, and [`NonholonomicConfig::validate`].
    /// [`PlannerConfig::build`] calls it first.
    ///
    /// [`PlannerConfig::build`]: crate::planner::PlannerConfig::build
    pub fn validate(&self) -> Result<(), ConfigError> {
        for (name, v) in [
            ("time_horizon", self.time_horizon),
            ("time_horizon_obst", self.time_horizon_obst),
            ("neighbor_dist", self.neighbor_dist),
            ("heading_gain", self.heading_gain),
        ] {
            if !(v > 0.0) || !v.is_finite() {
                return Err(ConfigError::new(
                    name,
                    format!("must be finite and > 0 (got {v})"),
                ));
            }
        }
        if !(self.radius_margin >= 0.0) || !self.radius_margin.is_finite() {
            return Err(ConfigError::new(
                "radius_margin",
                format!("must be finite and >= 0 (got {})", self.radius_margin),
            ));
        }
        if self.max_neighbors == 0 {
            return Err(ConfigError::new("max_neighbors", "must be at least 1"));
        }
        if let Some(s) = self.pref_speed
            && (!(s > 0.0) || !s.is_finite())
        {
            return Err(ConfigError::new(
                "pref_speed",
                format!("must be finite and > 0 (got {s})"),
            ));
        }
        if self.reachable && self.solver == Solver::Lp2d {
            return Err(ConfigError::new(
                "reachable",
                "needs `solver: clarabel` (lp2d has no second cone)",
            ));
        }
        self.nonholonomic.validate()
    }
}

#[typetag::serde(name = "orca")]
impl PlannerConfig for OrcaConfig {
    fn build(&self, ctx: &BuildContext<'_>) -> Result<Box<dyn Planner>, ConfigError> {
        self.validate()?;
        if self.neighbor_dist > ctx.perception.range {
            return Err(ConfigError::new(
                "neighbor_dist",
                format!(
                    "{} m is beyond the agent's perception range ({} m): ORCA only sees the agents \
                     it perceives; lower neighbor_dist or raise perception.range",
                    self.neighbor_dist, ctx.perception.range
                ),
            ));
        }
        let reference = match ctx.dynamics {
            Dynamics::Holonomic => None,
            Dynamics::Unicycle => {
                // The single-agent trajectory optimisation: the ipg planner alone.
                let mut cfg = crate::ipg::IpgConfig {
                    neighbours: 0,
                    track_when_alone: false,
                    ..Default::default()
                };
                cfg.multiple_solutions.enabled = false;
                Some(cfg.build(ctx)?)
            }
        };
        if self.reachable && ctx.dynamics == Dynamics::Holonomic {
            return Err(ConfigError::new(
                "reachable",
                "applies to unicycle agents; holonomic ones change velocity at once",
            ));
        }
        if self.nonholonomic.enabled && ctx.dynamics == Dynamics::Holonomic {
            return Err(ConfigError::new(
                "nonholonomic.enabled",
                "applies to unicycle agents; holonomic ones follow any velocity",
            ));
        }
        let trackable = self
            .nonholonomic
            .enabled
            .then(|| Trackable::new(&self.nonholonomic, &ctx.limits));
        // Non-holonomic ORCA: every robot may stray `stray` from its holonomic disc, the
        // others (taken to be alike) as well as the ego, so a moving pair keeps both
        // strays apart and a standing agent the ego's. Walls get the tracking error alone:
        // with the one-step term as well a 1.2 m passage leaves almost no room, and fewer
        // episodes succeed with no fewer wall contacts (docs/planners.md).
        let tracking_margins = match &trackable {
            Some(t) => {
                let e = self.nonholonomic.tracking_error;
                (e, t.stray_bound(e, ctx.limits.v_max, ctx.dt))
            }
            None => (0.0, 0.0),
        };
        Ok(Box::new(Orca {
            cfg: self.clone(),
            pref_speed: self
                .pref_speed
                .unwrap_or(ctx.limits.v_max)
                .min(ctx.limits.v_max),
            reference,
            trackable,
            tracking_margins,
            obstacles: None,
            route: Vec::new(),
            next: 0,
            edges: Vec::new(),
            statics: Vec::new(),
            neighbours: Vec::new(),
            lines: Vec::new(),
            polygon: Vec::new(),
            solvers: SolverCache::default(),
            spare: None,
        }))
    }
}

/// The `orca` planner of one agent.
pub struct Orca {
    cfg: OrcaConfig,
    pref_speed: f64,
    /// Unicycle agents: the single-agent trajectory optimiser giving the preferred velocity.
    reference: Option<Box<dyn Planner>>,
    /// Non-holonomic ORCA: the velocities this unicycle tracks within the tracking error.
    trackable: Option<Trackable>,
    /// Non-holonomic ORCA's (wall margin, stray bound) (m); zeros without it.
    tracking_margins: (f64, f64),
    /// The map's obstacles as vertex chains, built on the first step.
    obstacles: Option<Obstacles>,
    route: Vec<Vec2>,
    next: usize,
    /// Per-step buffers, kept to avoid allocating in the step.
    edges: Vec<(f64, usize)>,
    statics: Vec<Body>,
    neighbours: Vec<Body>,
    lines: Vec<Line>,
    /// The trackable polygon's edges this step.
    polygon: Vec<Line>,
    /// This agent's clarabel solvers, kept between steps.
    solvers: SolverCache,
    /// The plan of the step before, handed back by the world for reuse.
    spare: Option<Plan>,
}

impl Orca {
    /// Holonomic preferred velocity: toward the next visible route waypoint (or the goal).
    fn holonomic_preference(&mut self, obs: &Observation<'_>) -> Vec2 {
        let p = obs.ego.state.position();
        let goal = obs.ego.goal.position();
        if !self.cfg.follow_route {
            return preferred_velocity(p, goal, self.pref_speed);
        }
        if self.route.last() != Some(&goal) {
            let r = obs.ego.radius;
            self.route = plan_route(obs.map, p, goal, r + 0.1, r);
            if self.route.is_empty() {
                self.route.push(goal);
            }
            self.next = 0;
        }
        while self.next + 1 < self.route.len()
            && obs.map.segment_clearance(p, self.route[self.next + 1]) >= obs.ego.radius
        {
            self.next += 1;
        }
        preferred_velocity(p, self.route[self.next], self.pref_speed)
    }

    /// Unicycle preferred velocity: the first planned velocity of the reference plan; the
    /// route direction when the optimiser offers none (no plan, or stuck far from the goal
    /// in a local minimum against a wall).
    fn unicycle_preference(&mut self, obs: &Observation<'_>) -> Vec2 {
        let p = obs.ego.state.position();
        let far = (obs.ego.goal.position() - p).norm() > 2.0 * obs.ego.radius;
        let alone = Observation {
            others: &[],
            ..*obs
        };
        let planned = self
            .reference
            .as_mut()
            .and_then(|r| r.plan(&alone).ok())
            .filter(|plan| plan.trajectory.len() >= 2)
            .map(|plan| plan.trajectory[1].velocity())
            .filter(|v| !far || v.norm() > 0.05 * self.pref_speed);
        match planned {
            Some(v) => at_most(v, self.pref_speed),
            None => self.holonomic_preference(obs),
        }
    }
}

impl Planner for Orca {
    fn plan(&mut self, obs: &Observation<'_>) -> Result<Plan, PlannerError> {
        let ego = &obs.ego;
        let obstacles = self
            .obstacles
            .get_or_insert_with(|| Obstacles::from_map(obs.map));
        let (wall_margin, stray) = self.tracking_margins;
        let body = Body {
            position: ego.state.position(),
            velocity: ego.velocity,
            radius: ego.radius + self.cfg.radius_margin + wall_margin,
        };
        let max_speed = ego.limits.v_max;
        let obst_range = self.cfg.time_horizon_obst * max_speed + ego.radius;
        lines::obstacle_neighbours(obstacles, body.position, obst_range, &mut self.edges);
        // Others arrive nearest first; static ones will not reciprocate, so the ego avoids
        // them alone.
        self.neighbours.clear();
        self.statics.clear();
        // Squared distances, as RVO2 compares them (no square root per neighbour).
        let range_sq = self.cfg.neighbor_dist * self.cfg.neighbor_dist;
        for o in obs
            .others
            .iter()
            .filter(|o| (o.state.position() - body.position).norm_squared() < range_sq)
            .take(self.cfg.max_neighbors)
        {
            let (list, velocity) = if o.is_static {
                (&mut self.statics, Vec2::zeros())
            } else {
                (&mut self.neighbours, o.velocity)
            };
            list.push(Body {
                position: o.state.position(),
                velocity,
                // The ego's body already carries `wall_margin`.
                radius: o.radius - wall_margin + if o.is_static { stray } else { 2.0 * stray },
            });
        }
        let h = Horizons {
            agents: self.cfg.time_horizon,
            obstacles: self.cfg.time_horizon_obst,
            step: obs.dt,
        };
        let n_obst = lines::build_lines(
            &body,
            obstacles,
            &self.edges,
            &self.statics,
            &self.neighbours,
            &h,
            &mut self.lines,
        );
        // The trackable polygon goes first and is kept hard, as obstacle lines are: a
        // velocity the robot cannot track is no way out of a conflict.
        let n_hard = match &self.trackable {
            Some(t) => {
                self.polygon.clear();
                t.push_lines(ego.state.theta, &mut self.polygon);
                self.lines.splice(0..0, self.polygon.iter().copied());
                n_obst + self.polygon.len()
            }
            None => n_obst,
        };

        let preferred = match ego.dynamics {
            Dynamics::Holonomic => self.holonomic_preference(obs),
            Dynamics::Unicycle => self.unicycle_preference(obs),
        };
        let reach = (self.cfg.reachable && ego.dynamics == Dynamics::Unicycle).then_some(Disc {
            centre: body.velocity,
            radius: ego.limits.a_max * obs.dt,
        });
        let (v, how, why) = select_velocity_cached(
            self.cfg.solver,
            &self.lines,
            n_hard,
            max_speed,
            preferred,
            reach,
            Some(&mut self.solvers),
        );
        if let Some(why) = &why {
            tracing::debug!(agent = ego.id.0, "orca: {why}");
        }
        let control = match (ego.dynamics, &self.trackable) {
            (Dynamics::Holonomic, _) => Control::Velocity { vx: v.x, vy: v.y },
            (Dynamics::Unicycle, Some(t)) => {
                let (a, w) = t.control(&ego.state, v, &ego.limits, obs.dt);
                Control::Unicycle { a, w }
            }
            (Dynamics::Unicycle, None) => {
                let speed = v.norm();
                let (heading, v_des) = if speed > 1e-9 {
                    let h = v.y.atan2(v.x);
                    (h, speed * wrap_angle(h - ego.state.theta).cos().max(0.0))
                } else {
                    (ego.state.theta, 0.0)
                };
                let (a, w) = track(
                    &ego.state,
                    heading,
                    v_des,
                    self.cfg.heading_gain,
                    &ego.limits,
                    obs.dt,
                );
                Control::Unicycle { a, w }
            }
        };
        // The previous plan's strings are reused: allocating them was a quarter of a
        // crowd step.
        let mut plan = self.spare.take().unwrap_or_else(|| Plan::control(control));
        plan.control = control;
        plan.trajectory.clear();
        plan.predictions.clear();
        plan.status = Some(match &why {
            Some(w) if how == Selection::Failed => format!("failed: {w}").into(),
            _ => how.name().into(),
        });
        let diagnostics = [
            ("lines", self.lines.len() as f64),
            ("obstacle_lines", n_obst as f64),
            ("fallback", f64::from(how == Selection::Fallback)),
            ("vx", v.x),
            ("vy", v.y),
        ];
        let same_names = plan.diagnostics.len() == diagnostics.len()
            && plan
                .diagnostics
                .iter()
                .zip(&diagnostics)
                .all(|(a, b)| a.0 == b.0);
        if same_names {
            for (slot, (_, value)) in plan.diagnostics.iter_mut().zip(diagnostics) {
                slot.1 = value;
            }
        } else {
            plan.diagnostics.clear();
            plan.diagnostics.extend(diagnostics);
        }
        Ok(plan)
    }

    fn recycle(&mut self, old: Plan) {
        self.spare = Some(old);
    }

    fn max_observed(&self) -> Option<usize> {
        // Only the `max_neighbors` nearest (within `neighbor_dist`) are used.
        Some(self.cfg.max_neighbors)
    }

    fn reset(&mut self) {
        self.route.clear();
        self.next = 0;
        self.solvers.clear();
        if let Some(r) = self.reference.as_mut() {
            r.reset();
        }
    }
}
