//! `blind`: drives straight at its goal and ignores every other agent.
//!
//! The paper's model of an extremely aggressive agent. It follows the shortest
//! route around static obstacles (planned once, see [`crate::route`]) and never
//! reacts to agents. Unicycle agents use a heading controller and a speed profile
//! that slows for corners and stops at the goal within `a_max`; holonomic agents
//! head along the route at `speed`, slowing to land on the goal.

use super::{BuildContext, ConfigError, Observation, Plan, Planner, PlannerConfig, PlannerError};
use crate::dynamics::{Control, Dynamics};
use crate::geometry::{Vec2, wrap_angle};
use crate::route::plan_route;
use crate::steering::track;
use serde::{Deserialize, Serialize};

/// Scene-file parameters of a `blind` planner.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BlindConfig {
    /// Cruise speed (m/s). Default: the agent's `v_max`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub speed: Option<f64>,
    /// Turn-rate gain on heading error (1/s). Default 2.0.
    pub heading_gain: f64,
    /// Follow a route around obstacles (true) or drive the straight line (false). Default true.
    pub follow_route: bool,
    /// Extra clearance the route keeps from obstacles beyond the body radius (m). Default 0.1.
    pub route_margin: f64,
}

/// The defaults, in one place (serde fills missing fields from here).
impl Default for BlindConfig {
    fn default() -> Self {
        Self {
            speed: None,
            heading_gain: 2.0,
            follow_route: true,
            route_margin: 0.1,
        }
    }
}

#[typetag::serde(name = "blind")]
impl PlannerConfig for BlindConfig {
    fn reacts_to_others(&self) -> bool {
        false
    }

    fn build(&self, ctx: &BuildContext<'_>) -> Result<Box<dyn Planner>, ConfigError> {
        if let Some(s) = self.speed
            && !(s > 0.0)
        {
            return Err(ConfigError::new("speed", format!("must be > 0 (got {s})")));
        }
        if !(self.heading_gain > 0.0) {
            return Err(ConfigError::new(
                "heading_gain",
                format!("must be > 0 (got {})", self.heading_gain),
            ));
        }
        if !(self.route_margin >= 0.0) {
            return Err(ConfigError::new(
                "route_margin",
                format!("must be >= 0 (got {})", self.route_margin),
            ));
        }
        Ok(Box::new(Blind {
            speed: self.speed.unwrap_or(ctx.limits.v_max).min(ctx.limits.v_max),
            heading_gain: self.heading_gain,
            follow_route: self.follow_route,
            clearance: ctx.radius + self.route_margin,
            radius: ctx.radius,
            route: Vec::new(),
            next: 0,
        }))
    }
}

/// The `blind` planner.
#[derive(Debug, Clone)]
pub struct Blind {
    speed: f64,
    heading_gain: f64,
    follow_route: bool,
    clearance: f64,
    radius: f64,
    /// Waypoints to the goal (the last is the goal); planned on the first step.
    route: Vec<Vec2>,
    next: usize,
}

impl Blind {
    /// The waypoint to head for and the route length left from `p` (m).
    fn target(&mut self, obs: &Observation<'_>) -> (Vec2, f64, Option<Vec2>) {
        let goal = obs.ego.goal.position();
        let p = obs.ego.state.position();
        if self.route.is_empty() || *self.route.last().unwrap_or(&goal) != goal {
            self.route = if self.follow_route {
                plan_route(obs.map, p, goal, self.clearance, self.radius)
            } else {
                vec![goal]
            };
            if self.route.is_empty() {
                self.route.push(goal);
            }
            self.next = 0;
        }
        // Head for the farthest waypoint in clear view (body-wide); re-plan when the
        // agent has lost sight of its route.
        if self.follow_route {
            // Half the route margin to spare: the unicycle does not drive exact lines.
            let c = (0.5 * (self.radius + self.clearance)).min(crate::route::clearance(obs.map, p));
            let visible = |q: Vec2| crate::route::segment_is_clear(obs.map, p, q, c);
            match (self.next..self.route.len())
                .rev()
                .find(|&k| visible(self.route[k]))
            {
                Some(k) => self.next = k,
                None if self.route.len() > 1 || !visible(goal) => {
                    self.route = plan_route(obs.map, p, goal, self.clearance, self.radius);
                    if self.route.is_empty() {
                        self.route.push(goal);
                    }
                    self.next = 0;
                }
                None => {}
            }
        }
        let target = self.route[self.next];
        let rest: f64 = self.route[self.next..]
            .windows(2)
            .map(|w| (w[1] - w[0]).norm())
            .sum();
        (
            target,
            (target - p).norm() + rest,
            self.route.get(self.next + 1).copied(),
        )
    }
}

impl Planner for Blind {
    fn plan(&mut self, obs: &Observation<'_>) -> Result<Plan, PlannerError> {
        let (target, remaining, after) = self.target(obs);
        let ego = &obs.ego;
        let s = ego.state;
        let to_target = target - s.position();
        let dist = to_target.norm();
        let control = match ego.dynamics {
            Dynamics::Holonomic => {
                let speed = self.speed.min(remaining / obs.dt);
                let vel = if dist > 0.0 {
                    to_target * (speed / dist)
                } else {
                    to_target
                };
                Control::Velocity {
                    vx: vel.x,
                    vy: vel.y,
                }
            }
            Dynamics::Unicycle => {
                let l = &ego.limits;
                let brake = 0.8 * l.a_max;
                // Inside the tolerance only the goal heading (if any) is left to fix.
                let (target_heading, v_des) = if after.is_none() && dist <= 0.5 * ego.goal.tolerance
                {
                    (ego.goal.heading.unwrap_or(s.theta), 0.0)
                } else {
                    // Where the body almost touches a wall, creep and lean away from it:
                    // turning arcs are wide and a line in view may still graze it.
                    let p = s.position();
                    let gap = crate::route::clearance(obs.map, p) - self.radius;
                    let mut dir = to_target / dist.max(1e-9);
                    if gap < 0.05 {
                        let h = 1e-3;
                        let c = |q: Vec2| crate::route::clearance(obs.map, q);
                        let grad = Vec2::new(
                            c(p + Vec2::new(h, 0.0)) - c(p - Vec2::new(h, 0.0)),
                            c(p + Vec2::new(0.0, h)) - c(p - Vec2::new(0.0, h)),
                        );
                        if grad.norm() > 0.0 {
                            dir += grad.normalize();
                        }
                    }
                    let heading = dir.y.atan2(dir.x);
                    let err = wrap_angle(heading - s.theta);
                    // Fastest speed from which the agent still stops at the goal ...
                    let mut v = self.speed.min((2.0 * brake * remaining).sqrt());
                    v = v.min((4.0 * gap).max(0.15));
                    // ... and slows enough for the coming corner.
                    if let Some(next) = after {
                        let turn = wrap_angle((next - target).y.atan2((next - target).x) - heading);
                        let v_corner = self.speed * turn.cos().max(0.25);
                        v = v.min((v_corner * v_corner + 2.0 * brake * dist).sqrt());
                    }
                    // Mostly turn first, then go: driving while far off heading cuts corners.
                    (heading, v * err.cos().max(0.0).powi(3))
                };
                let (a, w) = track(&s, target_heading, v_des, self.heading_gain, l, obs.dt);
                Control::Unicycle { a, w }
            }
        };
        let mut plan = Plan::control(control);
        plan.trajectory = std::iter::once(s)
            .chain(
                self.route[self.next..]
                    .iter()
                    .map(|w| crate::dynamics::State::new(w.x, w.y, 0.0, 0.0)),
            )
            .collect();
        Ok(plan)
    }

    fn reset(&mut self) {
        self.route.clear();
        self.next = 0;
    }
}
