//! Helbing's social force pedestrian model as an ipgsim planner plugin.
//!
//! Each step the agent feels (Helbing & Molnár 1995; Helbing, Farkas & Vicsek 2000):
//!
//! - a **driving force** relaxing its velocity toward the desired velocity
//!   `v0 * e_goal` within `relaxation_time`: `(v0 e - v) / tau`, with `v0` reduced
//!   linearly inside `slowing_distance` of the goal so it arrives instead of orbiting;
//! - a **repulsion from every visible agent**, the gradient of the potential
//!   `A B exp((r_ij - b_ij) / B)` with the elliptical, velocity-dependent `b_ij` of
//!   Johansson, Helbing & Shukla (2007, "specification II"): with `d = x_i - x_j` and
//!   `y = (v_j - v_i) dt_a`, `2 b = sqrt((|d| + |d - y|)^2 - |y|^2)`, so agents on a
//!   collision course push earlier than agents that pass by; for `dt_a = 0` it is the
//!   circular `A exp((r_ij - d_ij) / B) n_ij`. It is weighted by the anisotropy
//!   `lambda + (1 - lambda) (1 + cos phi) / 2` (agents ahead count more than behind);
//! - a **repulsion from every obstacle and boundary side** `A_w exp((r_i - d_iW) / B_w)
//!   n_iW` from its nearest point.
//!
//! The forces (per unit mass) change the velocity over one step; the result is capped at
//! the agent's `v_max`. Holonomic agents take that velocity as their control; unicycle
//! agents steer toward its direction (`heading_gain`) and accelerate toward its forward
//! component, within their limits. The plan carries the straight-line trajectory of the
//! new velocity over `horizon` steps.

use ipgsim_plugin_sdk::{
    AgentState, Control, DYNAMICS_HOLONOMIC, Plan, Planner, PlannerType, View, declare_plugin,
    parse_config,
};
use serde::Deserialize;

fn d_relaxation_time() -> f64 {
    0.5
}
fn d_agent_strength() -> f64 {
    5.0
}
fn d_agent_range() -> f64 {
    0.4
}
fn d_anticipation_time() -> f64 {
    1.0
}
fn d_anisotropy() -> f64 {
    0.5
}
fn d_obstacle_strength() -> f64 {
    10.0
}
fn d_obstacle_range() -> f64 {
    0.2
}
fn d_cutoff() -> f64 {
    3.0
}
fn d_slowing_distance() -> f64 {
    1.0
}
fn d_heading_gain() -> f64 {
    3.0
}
fn d_horizon() -> usize {
    10
}

/// The `social_force` planner's parameters (all optional).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SocialForceConfig {
    /// Desired walking speed `v0` (m/s). Default: the agent's `v_max`.
    #[serde(default)]
    pub desired_speed: Option<f64>,
    /// Relaxation time `tau` of the driving force (s). Default 0.5.
    #[serde(default = "d_relaxation_time")]
    pub relaxation_time: f64,
    /// Agent repulsion strength `A` (m/s^2). Default 5.
    #[serde(default = "d_agent_strength")]
    pub agent_strength: f64,
    /// Agent repulsion range `B` (m). Default 0.4.
    #[serde(default = "d_agent_range")]
    pub agent_range: f64,
    /// Anticipation time `dt_a` of the elliptical agent potential (s); 0 = circular.
    /// Default 1.
    #[serde(default = "d_anticipation_time")]
    pub anticipation_time: f64,
    /// Anisotropy `lambda` in [0, 1]: weight of agents straight behind (1 = isotropic).
    /// Default 0.5.
    #[serde(default = "d_anisotropy")]
    pub anisotropy: f64,
    /// Obstacle repulsion strength `A_w` (m/s^2). Default 10.
    #[serde(default = "d_obstacle_strength")]
    pub obstacle_strength: f64,
    /// Obstacle repulsion range `B_w` (m). Default 0.2.
    #[serde(default = "d_obstacle_range")]
    pub obstacle_range: f64,
    /// Surface distance beyond which agents and obstacles are ignored (m). Default 3.
    #[serde(default = "d_cutoff")]
    pub cutoff: f64,
    /// Distance to the goal inside which the desired speed falls linearly to 0 (m).
    /// Default 1.
    #[serde(default = "d_slowing_distance")]
    pub slowing_distance: f64,
    /// Turn-rate gain toward the new velocity's direction, unicycle agents (1/s).
    /// Default 3.
    #[serde(default = "d_heading_gain")]
    pub heading_gain: f64,
    /// Steps of the returned trajectory. Default 10.
    #[serde(default = "d_horizon")]
    pub horizon: usize,
}

impl SocialForceConfig {
    fn check(&self) -> Result<(), String> {
        let positive = [
            ("relaxation_time", self.relaxation_time),
            ("agent_range", self.agent_range),
            ("obstacle_range", self.obstacle_range),
            ("slowing_distance", self.slowing_distance),
            ("heading_gain", self.heading_gain),
        ];
        for (name, v) in positive {
            if !(v > 0.0 && v.is_finite()) {
                return Err(format!("{name} must be > 0 (got {v})"));
            }
        }
        for (name, v) in [
            ("agent_strength", self.agent_strength),
            ("obstacle_strength", self.obstacle_strength),
            ("cutoff", self.cutoff),
            ("anticipation_time", self.anticipation_time),
        ] {
            if !(v >= 0.0 && v.is_finite()) {
                return Err(format!("{name} must be >= 0 (got {v})"));
            }
        }
        if let Some(v) = self.desired_speed
            && !(v > 0.0 && v.is_finite())
        {
            return Err(format!("desired_speed must be > 0 (got {v})"));
        }
        if !(0.0..=1.0).contains(&self.anisotropy) {
            return Err(format!(
                "anisotropy must be in [0, 1] (got {})",
                self.anisotropy
            ));
        }
        if self.horizon > 200 {
            return Err(format!(
                "horizon must be at most 200 (got {})",
                self.horizon
            ));
        }
        Ok(())
    }
}

fn schema() -> serde_json::Value {
    let num = |desc: &str, default: f64| serde_json::json!({"type": "number", "description": desc, "default": default});
    serde_json::json!({
        "type": "object",
        "additionalProperties": false,
        "properties": {
            "desired_speed": {"type": "number", "exclusiveMinimum": 0,
                "description": "desired walking speed v0 (m/s); default the agent's v_max"},
            "relaxation_time": num("relaxation time tau of the driving force (s)", d_relaxation_time()),
            "agent_strength": num("agent repulsion strength A (m/s^2)", d_agent_strength()),
            "agent_range": num("agent repulsion range B (m)", d_agent_range()),
            "anticipation_time": num("anticipation time of the elliptical agent potential (s); 0 = circular", d_anticipation_time()),
            "anisotropy": num("weight lambda in [0, 1] of agents straight behind", d_anisotropy()),
            "obstacle_strength": num("obstacle repulsion strength A_w (m/s^2)", d_obstacle_strength()),
            "obstacle_range": num("obstacle repulsion range B_w (m)", d_obstacle_range()),
            "cutoff": num("surface distance beyond which others are ignored (m)", d_cutoff()),
            "slowing_distance": num("the desired speed falls to 0 within this distance of the goal (m)", d_slowing_distance()),
            "heading_gain": num("turn-rate gain toward the new velocity, unicycle (1/s)", d_heading_gain()),
            "horizon": {"type": "integer", "minimum": 0, "maximum": 200, "default": d_horizon(),
                "description": "steps of the returned trajectory"},
        }
    })
}

/// One agent's social force planner (stateless between steps).
#[derive(Debug, Clone)]
pub struct SocialForce {
    cfg: SocialForceConfig,
}

fn wrap(a: f64) -> f64 {
    let mut r = a % std::f64::consts::TAU;
    if r > std::f64::consts::PI {
        r -= std::f64::consts::TAU;
    } else if r < -std::f64::consts::PI {
        r += std::f64::consts::TAU;
    }
    r
}

impl SocialForce {
    /// The total force (m/s^2) on the ego in this observation.
    pub fn force(&self, obs: &View<'_>) -> [f64; 2] {
        let c = &self.cfg;
        let (px, py) = (obs.ego.x, obs.ego.y);
        let (vx, vy) = (obs.ego_vx, obs.ego_vy);
        let (gx, gy) = (obs.goal.x - px, obs.goal.y - py);
        let dist = gx.hypot(gy);
        let e = if dist > 1e-9 {
            [gx / dist, gy / dist]
        } else {
            [0.0, 0.0]
        };
        let v0 = c
            .desired_speed
            .unwrap_or(obs.limits.v_max)
            .min(obs.limits.v_max)
            * (dist / c.slowing_distance).min(1.0);
        let mut f = [
            (v0 * e[0] - vx) / c.relaxation_time,
            (v0 * e[1] - vy) / c.relaxation_time,
        ];
        // The direction the agent is heading for: its motion, or the goal when standing.
        let speed = vx.hypot(vy);
        let dir = if speed > 1e-6 {
            [vx / speed, vy / speed]
        } else {
            e
        };
        for a in obs.others {
            let (dx, dy) = (px - a.state.x, py - a.state.y);
            let d = dx.hypot(dy);
            let r = obs.radius + a.radius;
            if d - r > c.cutoff || d < 1e-9 {
                continue;
            }
            let n = [dx / d, dy / d];
            // cos of the angle between the ego's direction and the direction to the other.
            let cos_phi = -(n[0] * dir[0] + n[1] * dir[1]);
            let w = c.anisotropy + (1.0 - c.anisotropy) * 0.5 * (1.0 + cos_phi);
            // Elliptical b and its gradient: db/dd = s / (4 b) (d/|d| + (d - y)/|d - y|).
            let y = [
                (a.vx - vx) * c.anticipation_time,
                (a.vy - vy) * c.anticipation_time,
            ];
            let (ex, ey) = (dx - y[0], dy - y[1]);
            let e_len = ex.hypot(ey);
            let s = d + e_len;
            let b = (0.5 * (s * s - y[0] * y[0] - y[1] * y[1]).max(0.0).sqrt()).max(1e-6);
            let grad = if e_len > 1e-9 {
                let k = s / (4.0 * b);
                [k * (n[0] + ex / e_len), k * (n[1] + ey / e_len)]
            } else {
                n
            };
            let m = c.agent_strength * ((r - b) / c.agent_range).exp() * w;
            f[0] += m * grad[0];
            f[1] += m * grad[1];
        }
        for o in obs.obstacles {
            if o.distance - obs.radius > c.cutoff {
                continue;
            }
            let (dx, dy) = (px - o.x, py - o.y);
            let d = dx.hypot(dy);
            if d < 1e-9 {
                continue;
            }
            // Away from the surface; inside an obstacle, out through the nearest point.
            let s = if o.distance < 0.0 { -1.0 } else { 1.0 };
            let n = [s * dx / d, s * dy / d];
            let m = c.obstacle_strength * ((obs.radius - o.distance) / c.obstacle_range).exp();
            f[0] += m * n[0];
            f[1] += m * n[1];
        }
        f
    }
}

impl Planner for SocialForce {
    fn plan(&mut self, obs: &View<'_>) -> Result<Plan, String> {
        let dt = obs.dt;
        let f = self.force(obs);
        if !(f[0].is_finite() && f[1].is_finite()) {
            return Err(format!("non-finite force {f:?}"));
        }
        let mut v = [obs.ego_vx + dt * f[0], obs.ego_vy + dt * f[1]];
        let speed = v[0].hypot(v[1]);
        let v_max = obs.limits.v_max;
        if speed > v_max {
            v = [v[0] * v_max / speed, v[1] * v_max / speed];
        }
        let control = if obs.dynamics == DYNAMICS_HOLONOMIC {
            Control::velocity(v[0], v[1])
        } else {
            let speed = v[0].hypot(v[1]);
            let err = if speed > 1e-6 {
                wrap(v[1].atan2(v[0]) - obs.ego.theta)
            } else {
                0.0
            };
            // Forward component of the new velocity; turn on the spot when it points back.
            let target = (speed * err.cos()).max(0.0);
            let a = ((target - obs.ego.v) / dt).clamp(-obs.limits.a_max, obs.limits.a_max);
            let w = (self.cfg.heading_gain * err).clamp(-obs.limits.w_max, obs.limits.w_max);
            Control::unicycle(a, w)
        };
        let mut trajectory = Vec::with_capacity(self.cfg.horizon);
        let theta = if v[0].hypot(v[1]) > 1e-6 {
            v[1].atan2(v[0])
        } else {
            obs.ego.theta
        };
        for k in 1..=self.cfg.horizon {
            let t = k as f64 * dt;
            trajectory.push(AgentState {
                x: obs.ego.x + v[0] * t,
                y: obs.ego.y + v[1] * t,
                theta,
                v: v[0].hypot(v[1]),
            });
        }
        Ok(Plan {
            control,
            trajectory,
        })
    }
}

fn create(config_json: &str) -> Result<Box<dyn Planner>, String> {
    let cfg: SocialForceConfig = parse_config(config_json)?;
    cfg.check()?;
    Ok(Box::new(SocialForce { cfg }))
}

declare_plugin! {
    name: "social_force",
    version: env!("CARGO_PKG_VERSION"),
    planners: [PlannerType {
        name: "social_force",
        description: "Helbing's social force pedestrian model: driving force to the goal, \
                      exponential repulsion from agents (anisotropic) and obstacles",
        config_schema: schema,
        create,
    }],
}
