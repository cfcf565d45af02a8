//! The imagined game of one step: where each player is pulled (its goal, or with route
//! guidance a stand-in along its route), the players (the ego and its neighbours, the
//! others with shrunk limits when conservative), d_safe (raised by deadlock resolution,
//! adapted to speed), and obstacles (the map's, and agents at their goals).

use super::game::{Game, GameAgent, InputBounds, ObstacleShape, ObstacleTerm, Walls};
use super::planner::IpgPlanner;
use crate::dynamics::{Limits, State};
use crate::geometry::{Shape, Vec2};
use crate::planner::{Observation, ObservedAgent};
use crate::route::CostToGo;
use crate::steering::{approach_speed, track};

/// Input weight of an agent known not to react, in the game (`predict_non_reactive`), on
/// the difference from its predicted inputs: against the safety weight (40) and goal
/// weights (0.05) of the profile, its imagined controls stay within about 1% of those.
pub const NON_REACTIVE_INPUT_WEIGHT: f64 = 1.0e4;

impl IpgPlanner {
    /// Where each player (ego first, then `neighbours`) is pulled: its (estimated) goal,
    /// or with route guidance a stand-in goal along its route.
    pub(super) fn goals(&mut self, obs: &Observation<'_>, neighbours: &[usize]) -> Vec<Vec2> {
        let mut players = vec![(obs.ego.state.position(), obs.ego.goal.position())];
        for &k in neighbours {
            let o = &obs.others[k];
            let goal = if self.cfg.aggressive || self.deadlock.yielding.contains_key(&o.id) {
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
                let key = (g.x.to_bits(), g.y.to_bits());
                if !self.fields.get(&key).is_some_and(|f| f.covers(p)) {
                    self.fields
                        .insert(key, CostToGo::build(obs.map, g, clearance, p));
                }
                self.fields[&key].steer(obs.map, p, self.radius)
            })
            .collect()
    }

    /// The game of the ego and `neighbours` (indices into `obs.others`) pulled toward
    /// `goals` (from [`IpgPlanner::goals`]), and its d_safe.
    pub(super) fn game(
        &self,
        obs: &Observation<'_>,
        neighbours: &[usize],
        goals: &[Vec2],
    ) -> (Game, f64) {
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
            u_ref: Vec::new(),
        }];
        let dt = cfg.plan_dt.unwrap_or(obs.dt);
        let known_not_to_react = |o: &ObservedAgent| cfg.predict_non_reactive && !o.reactive;
        for (n, &k) in neighbours.iter().enumerate() {
            let o = &obs.others[k];
            // An agent known not to react drives its own way, as predicted along its
            // route: inputs so costly that giving way is the ego's alone. Others are
            // imagined with the ego's limits, shrunk when conservative.
            let (r, u_ref, factor) = if known_not_to_react(o) {
                let u_ref = self.predicted_inputs(obs, o, &ego.limits, dt);
                ([NON_REACTIVE_INPUT_WEIGHT; 2], u_ref, 1.0)
            } else {
                (cfg.input_weights, Vec::new(), factor)
            };
            agents.push(GameAgent {
                x0: to4(o.state),
                goal: goal_state(o.state, goals[n + 1], o.goal_estimate.heading),
                q: cfg.goal_weights,
                r,
                qf,
                bounds: bounds(&ego.limits, factor),
                u_ref,
            });
        }
        // Safety distance: the ego's, raised by deadlock resolution, adapted to speed.
        let mut d_safe = cfg.safety_distance;
        if self.deadlock.raised(obs.step) {
            d_safe += cfg.deadlock.raise;
        }
        // Against an agent known not to react there is no imagined compromise to adapt:
        // it keeps its speed, so the distance kept from it stays the full one.
        if cfg.adaptive_safety.enabled
            && !neighbours.is_empty()
            && !neighbours
                .iter()
                .any(|&k| known_not_to_react(&obs.others[k]))
        {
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
            .obstacles()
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
            dt,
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
}

impl IpgPlanner {
    /// The inputs with which `o`, an agent known not to react, is predicted to drive over
    /// the horizon (steps of `dt`): along its route to its goal (the route field
    /// [`IpgPlanner::goals`] built, else the straight line), keeping its speed but
    /// slowing to turn and to stop at the goal, turning with the `blind` planner's
    /// default gain; within the ego's `limits` (its own are not observed).
    fn predicted_inputs(
        &self,
        obs: &Observation<'_>,
        o: &ObservedAgent,
        limits: &Limits,
        dt: f64,
    ) -> Vec<[f64; 2]> {
        const HEADING_GAIN: f64 = 2.0;
        let goal = o.goal_estimate.position();
        let field = self.fields.get(&(goal.x.to_bits(), goal.y.to_bits()));
        let speed = o.state.v.max(0.0);
        let mut s = o.state;
        let mut u = Vec::with_capacity(self.cfg.horizon);
        for _ in 0..self.cfg.horizon {
            let p = s.position();
            let (target, remaining) = match field {
                Some(f) => (f.steer(obs.map, p, o.radius), f.distance(p)),
                None => (goal, (goal - p).norm()),
            };
            let d = target - p;
            let (heading, v) = if d.norm() < 1e-6 {
                (s.theta, 0.0)
            } else {
                let heading = d.y.atan2(d.x);
                let err = crate::geometry::wrap_angle(heading - s.theta);
                let remaining = if remaining.is_finite() {
                    remaining
                } else {
                    d.norm()
                };
                (heading, approach_speed(speed, remaining, err, limits.a_max))
            };
            let (a, w) = track(&s, heading, v, HEADING_GAIN, limits, dt);
            u.push([a, w]);
            // The game's own (Euler) dynamics, so the reference is exactly drivable.
            let (sin, cos) = s.theta.sin_cos();
            s = State::new(
                s.x + dt * s.v * cos,
                s.y + dt * s.v * sin,
                s.theta + dt * w,
                s.v + dt * a,
            );
        }
        u
    }
}

/// A state as the game's `[px, py, theta, v]`.
fn to4(s: State) -> [f64; 4] {
    [s.x, s.y, s.theta, s.v]
}

/// The game's soft bounds from `l`, with `a_max` and `w_max` scaled by `factor`.
fn bounds(l: &Limits, factor: f64) -> InputBounds {
    InputBounds {
        a_max: l.a_max * factor,
        w_max: l.w_max * factor,
        v_max: l.v_max,
        v_min: Some(l.v_min),
    }
}
