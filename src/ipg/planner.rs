//! The `ipg` planner: each step the ego imagines a potential game with its k nearest
//! observed agents (assumed to share its interaction parameters and to head for their
//! estimated goals), solves it with iLQR from several initialisations, and applies only
//! its own first control. Agents never share plans.
//!
//! The paper's practical techniques are all here and all switchable: multiple solutions,
//! adaptive safety distance, conservative assumption, deadlock resolution (raising the
//! safety distance, or aggressive goal estimation), parameter randomisation. Their
//! parts live beside this file: [`super::config`], `memory`, `deadlock`, `imagine` (the
//! game of one step), `init` (initialisations), `solve`, `safety_filter`.

use std::collections::BTreeMap;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::config::err;
pub use super::config::{
    AdaptiveSafety, Conservative, DeadlockConfig, DeadlockStrategy, GiveWayConfig, HardConstraints,
    IpgConfig, MultipleSolutions, Randomize,
};
use super::deadlock::Deadlock;
use super::game::Game;
use super::give_way::GiveWay;
use super::memory::Memory;
use super::safety_filter::safe_control;
use super::solve::{pick, solve_all};
use crate::agent::AgentId;
use crate::dynamics::{Control, Dynamics as Model, State};
use crate::geometry::Vec2;
use crate::ilqr::{self, Workspace};
use crate::planner::{
    BlindConfig, BuildContext, ConfigError, Observation, Plan, Planner, PlannerConfig,
    PlannerError, Prediction,
};
use crate::route::CostToGo;

/// The strategies of the `ipg` planner that `ipgsim eval --ablate` can switch off
/// (paper, Appendix B): `multiple_solutions`, `adaptive_safety`, `conservative`,
/// `deadlock` (detection and resolution), `randomize` (per-agent parameter ranges), and
/// four of ours: `safety_filter` (the braking check on the first control), `memory`
/// (others remembered out of sight), `predict_non_reactive` (agents known not to react
/// imagined keeping their way) and `give_way` (on a deadlock, who can clear the others'
/// routes soonest drives to a spot off them).
pub const STRATEGIES: &[&str] = &[
    "multiple_solutions",
    "adaptive_safety",
    "conservative",
    "deadlock",
    "randomize",
    "safety_filter",
    "memory",
    "predict_non_reactive",
    "give_way",
];

#[typetag::serde(name = "ipg")]
impl PlannerConfig for IpgConfig {
    fn strategies(&self) -> &'static [&'static str] {
        STRATEGIES
    }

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
            "predict_non_reactive" => c.predict_non_reactive = false,
            "give_way" => c.give_way.enabled = false,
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
            deadlock: Deadlock::default(),
            give_way: GiveWay::default(),
            fields: BTreeMap::new(),
            solo: BlindConfig::default().build(ctx)?,
            was_alone: false,
            memory: Memory::default(),
            explored: None,
        }))
    }
}

/// The `ipg` planner of one agent.
pub struct IpgPlanner {
    pub(super) cfg: IpgConfig,
    pub(super) radius: f64,
    pub(super) rng: ChaCha8Rng,
    /// Last chosen plan's controls per agent id (for the warm start).
    pub(super) previous: BTreeMap<AgentId, Vec<[f64; 2]>>,
    /// One workspace per initialisation, for the current game size.
    workspaces: Vec<Workspace>,
    /// Workspace of single-agent solves.
    pub(super) single: Option<Workspace>,
    /// Deadlock window and the resolutions in force.
    pub(super) deadlock: Deadlock,
    /// Who makes way on a deadlock, and where.
    pub(super) give_way: GiveWay,
    /// Route fields of the goals seen so far, by goal coordinates.
    pub(super) fields: BTreeMap<(u64, u64), CostToGo>,
    /// The route follower used while nobody is around.
    solo: Box<dyn Planner>,
    was_alone: bool,
    /// Others last seen.
    memory: Memory,
    /// When every initialisation was last solved (s) and with which players.
    explored: Option<(f64, Vec<AgentId>)>,
}

/// An agent standing at its goal closer than this (m, surface to surface) makes an agent
/// with nobody else around plan instead of following its route.
const STATIC_NEAR: f64 = 1.0;

/// What the diagnostics and status of a solved step report.
struct Outcome {
    /// The chosen solve's report.
    report: ilqr::Report,
    /// How many initialisations were solved.
    candidates: usize,
    /// Which of them was chosen.
    chosen: usize,
    /// Its initialisation's name.
    from: &'static str,
    /// Whether its plan was collision-free.
    feasible: bool,
    d_safe: f64,
    neighbours: usize,
    /// Whether a deadlock resolution started this step.
    deadlock: bool,
    /// Whether the safety filter replaced the first control.
    filtered: bool,
}

impl IpgPlanner {
    /// The effective parameters after randomisation.
    pub fn config(&self) -> &IpgConfig {
        &self.cfg
    }

    /// The players besides the ego: the `neighbours` nearest moving others (indices into
    /// `obs.others`, nearest first).
    fn neighbours(&self, obs: &Observation<'_>) -> Vec<usize> {
        obs.others
            .iter()
            .enumerate()
            .filter(|(_, o)| !o.is_static)
            .map(|(k, _)| k)
            .take(self.cfg.neighbours)
            .collect()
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
        // The tracking law drives straight at the goal: not past a wall corner (a goal just
        // around the end of a wall is left to the game, which keeps off walls).
        let p = ego.state.position();
        if crowded || !crate::route::segment_is_clear(obs.map, p, ego.goal.position(), ego.radius) {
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
                crate::steering::approach_speed(ego.limits.v_max, dist, err, ego.limits.a_max),
            )
        };
        let (mut a, mut w) = crate::steering::track(&s, heading, v, 3.0, &ego.limits, obs.dt);
        if self.cfg.safety_filter {
            (a, w) = safe_control(obs, (a, w));
        }
        self.previous.clear();
        let mut plan = Plan::control(Control::Unicycle { a, w }).with_status("arrival");
        plan.diagnostics = vec![("distance_to_goal", dist)];
        Some(plan)
    }

    /// With nobody to play with (and no agent standing at its goal nearby), whether the
    /// route follower takes over (or keeps going).
    fn hands_over(&self, obs: &Observation<'_>, neighbours: &[usize]) -> bool {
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
        neighbours.is_empty()
            && !static_near
            && self.cfg.track_when_alone
            && (self.was_alone || smooth())
    }

    /// The route follower's plan, its control through the safety filter.
    fn follow_route(&mut self, obs: &Observation<'_>) -> Result<Plan, PlannerError> {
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
        Ok(plan.with_status("alone"))
    }

    /// Enough workspaces of the game's size for `count` initialisations.
    fn fit_workspaces(&mut self, game: &Game, count: usize) {
        let (nx, nu, t_len) = (4 * game.n(), 2 * game.n(), self.cfg.horizon);
        if self.workspaces.len() < count || !self.workspaces[0].fits(nx, nu, t_len) {
            self.workspaces = (0..count).map(|_| Workspace::new(nx, nu, t_len)).collect();
        }
    }

    /// The first control of solve `best`, through the safety filter (and whether the
    /// filter replaced it); an error when it is not finite.
    fn first_control(
        &mut self,
        obs: &Observation<'_>,
        best: usize,
    ) -> Result<((f64, f64), bool), PlannerError> {
        let ws = &self.workspaces[best];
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
        Ok(((a, w), filtered))
    }

    /// Remembers every player's (`ids`) planned controls of solve `best` for the next
    /// warm start.
    fn keep_for_warm_start(&mut self, ids: &[AgentId], best: usize) {
        let ws = &self.workspaces[best];
        let (nu, t_len) = (2 * ids.len(), self.cfg.horizon);
        self.previous.clear();
        for (i, id) in ids.iter().enumerate() {
            let seq = (0..t_len)
                .map(|t| [ws.us[t * nu + 2 * i], ws.us[t * nu + 2 * i + 1]])
                .collect();
            self.previous.insert(*id, seq);
        }
    }

    /// The plan of solve `best` applying `control`: the ego's trajectory, the others'
    /// predictions, diagnostics and status.
    fn output(&self, game: &Game, ids: &[AgentId], (a, w): (f64, f64), o: &Outcome) -> Plan {
        let ws = &self.workspaces[o.chosen];
        let (nx, t_len) = (4 * game.n(), self.cfg.horizon);
        let states = |i: usize| -> Vec<State> {
            (0..=t_len)
                .map(|t| {
                    let x = &ws.xs[t * nx + 4 * i..t * nx + 4 * i + 4];
                    State::new(x[0], x[1], x[2], x[3])
                })
                .collect()
        };
        let terms = game.trajectory_terms(&ws.xs, &ws.us);
        let report = o.report;
        let mut plan = Plan::control(Control::Unicycle { a, w });
        plan.trajectory = states(0);
        plan.predictions = (1..game.n())
            .map(|i| Prediction {
                agent: ids[i],
                states: states(i),
            })
            .collect();
        plan.diagnostics = vec![
            ("cost", report.cost),
            ("Q_term", terms.ego_goal),
            ("D_term", terms.safety),
            ("iterations", report.iterations as f64),
            ("gradient_norm", report.gradient_norm),
            ("candidates", o.candidates as f64),
            ("chosen", o.chosen as f64),
            ("d_safe", o.d_safe),
            ("neighbours", o.neighbours as f64),
            ("feasible", if o.feasible { 1.0 } else { 0.0 }),
            ("deadlock", if o.deadlock { 1.0 } else { 0.0 }),
            ("safety_filter", if o.filtered { 1.0 } else { 0.0 }),
            ("yielding_assumed", self.deadlock.yielding.len() as f64),
            (
                "giving_way",
                if self.give_way.own.is_some() {
                    1.0
                } else {
                    0.0
                },
            ),
        ];
        // e.g. "converged,from=warm" or "max_iterations,infeasible,from=left".
        plan.status = Some(
            format!(
                "{}{},from={}",
                report.status.name(),
                if o.feasible { "" } else { ",infeasible" },
                o.from
            )
            .into(),
        );
        plan
    }

    /// Whether this step solves every initialisation (else the warm start alone): see
    /// [`MultipleSolutions::interval`].
    fn explores(&self, obs: &Observation<'_>, ids: &[AgentId], deadlock: bool) -> bool {
        let interval = self.cfg.multiple_solutions.interval;
        let Some((time, players)) = &self.explored else {
            return true;
        };
        interval <= 0.0
            || self.previous.is_empty()
            || deadlock
            || players.as_slice() != ids
            // the goal-directed initialisation is for standstill, where iLQR cannot turn
            || obs.ego.state.v.abs() < 0.1
            // a step of rounding below the interval still counts as the interval
            || obs.time - time >= interval - 1e-6 * obs.dt
    }

    /// Solves the game from `inits` (one workspace each) and picks a plan (see
    /// [`pick`]): the reports and the pick.
    fn solve(
        &mut self,
        game: &Game,
        radii: &[f64],
        inits: &[(&'static str, Vec<f64>)],
    ) -> (Vec<ilqr::Report>, Option<(usize, bool)>) {
        self.fit_workspaces(game, inits.len());
        let wss = &mut self.workspaces[..inits.len()];
        let (results, dropped) = solve_all(&self.cfg, self.radius, game, radii, inits, wss);
        let picked = pick(game, &results, &dropped, &self.workspaces, radii);
        (results, picked)
    }

    /// Imagines the game with `neighbours`, solves it from every initialisation, and
    /// plans with the cheapest collision-free solution.
    fn play(
        &mut self,
        obs: &Observation<'_>,
        neighbours: &[usize],
        deadlock: bool,
    ) -> Result<Plan, PlannerError> {
        let goals = self.goals(obs, neighbours);
        let (game, d_safe) = self.game(obs, neighbours, &goals);
        let ids: Vec<AgentId> = std::iter::once(obs.ego.id)
            .chain(neighbours.iter().map(|&k| obs.others[k].id))
            .collect();
        let radii: Vec<f64> = std::iter::once(obs.ego.radius)
            .chain(neighbours.iter().map(|&k| obs.others[k].radius))
            .collect();
        let explore = self.explores(obs, &ids, deadlock);
        let gap = d_safe + 1.0;
        let mut inits = self.initialisations(&game, &ids, &obs.ego.limits, gap, explore);
        let (mut results, mut picked) = self.solve(&game, &radii, &inits);
        if !explore && !matches!(picked, Some((_, true))) {
            // The warm start alone found no collision-free plan: look everywhere now.
            inits = self.initialisations(&game, &ids, &obs.ego.limits, gap, true);
            (results, picked) = self.solve(&game, &radii, &inits);
        }
        if inits.len() > 1 {
            self.explored = Some((obs.time, ids.clone()));
        }
        let Some((best, feasible)) = picked else {
            self.previous.clear();
            return Err(PlannerError(format!(
                "ipg: every iLQR solve failed ({})",
                results[0].status.name()
            )));
        };
        let (control, filtered) = self.first_control(obs, best)?;
        self.keep_for_warm_start(&ids, best);
        let outcome = Outcome {
            report: results[best],
            candidates: results.len(),
            chosen: best,
            from: inits[best].0,
            feasible,
            d_safe,
            neighbours: neighbours.len(),
            deadlock,
            filtered,
        };
        Ok(self.output(&game, &ids, control, &outcome))
    }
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

impl Planner for IpgPlanner {
    /// Remembered agents joined to those in view; deadlock watch; docking near the goal;
    /// the route follower when alone; else the imagined game, solved.
    fn plan(&mut self, obs: &Observation<'_>) -> Result<Plan, PlannerError> {
        let mut remembered = self.memory.remember(self.cfg.memory, obs);
        // The players (the goals changed below do not change who they are) and the
        // deadlock watch, on what the ego sees.
        let (neighbours, deadlock) = {
            let seen = Observation {
                others: &remembered,
                ..*obs
            };
            let neighbours = self.neighbours(&seen);
            let gw = self.cfg.give_way;
            if gw.enabled {
                self.give_way.release(&gw, &seen);
            }
            let give_way = &mut self.give_way;
            let deadlock =
                self.deadlock
                    .update(self.cfg.deadlock, &mut self.rng, &seen, &neighbours, || {
                        gw.enabled && !give_way.active() && give_way.decide(&gw, &seen, &neighbours)
                    });
            (neighbours, deadlock)
        };
        // Whoever makes way heads for its spot, in the ego's plan and in its game.
        let mut ego = obs.ego;
        if let Some((spot, heading)) = self.give_way.own_spot() {
            ego.goal.position = [spot.x, spot.y];
            ego.goal.heading = heading;
        }
        for o in remembered.iter_mut() {
            if let Some(y) = self.give_way.others.get(&o.id) {
                o.goal_estimate.position = [y.spot.x, y.spot.y];
                o.goal_estimate.heading = None;
            }
        }
        let with_memory = Observation {
            ego,
            others: &remembered,
            ..*obs
        };
        let obs = &with_memory;
        if let Some(plan) = self.dock(obs) {
            return Ok(plan);
        }
        if self.hands_over(obs, &neighbours) {
            return self.follow_route(obs);
        }
        self.was_alone = false;
        self.play(obs, &neighbours, deadlock)
    }

    fn reset(&mut self) {
        self.memory.clear();
        self.previous.clear();
        self.deadlock.clear();
        self.give_way.clear();
        self.explored = None;
    }
}
