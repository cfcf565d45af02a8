//! Non-holonomic ORCA for unicycles (Alonso-Mora, Breitenmoser, Rufli, Beardsley,
//! Siegwart, "Optimal Reciprocal Collision Avoidance for Multiple Non-Holonomic Robots",
//! DARS 2010).
//!
//! The robot still plans a holonomic velocity `u`, but only among the velocities its
//! tracking controller follows to within `epsilon` (the trackable set, a convex polygon in
//! the robot frame), and it reasons with every radius enlarged by `epsilon`. ORCA then
//! keeps the enlarged holonomic discs apart, and the robots, each within `epsilon` of its
//! disc's centre, apart too: the failures left are deadlocks, not collisions.
//!
//! The controller (the paper's): turn at `w = theta_u / T_a` toward the heading of `u`,
//! where `T_a = max(T, |theta_u| / w_max)` is the time to align, and drive at the speed
//! `k(theta_u) |u|` that minimises the error at the end of the turn,
//! `k(theta) = (theta / 2) / tan(theta / 2)`.

use serde::{Deserialize, Serialize};

use super::lines::{Line, det};
use crate::dynamics::{Limits, State};
use crate::geometry::{Vec2, wrap_angle};
use crate::planner::ConfigError;

/// Parameters of the non-holonomic variant (`nonholonomic:` of an `orca` planner).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct NonholonomicConfig {
    /// Unicycle agents: plan among the trackable velocities with the radius enlarged by
    /// `tracking_error` and track with the paper's controller (true), or plan holonomically
    /// and track with the heading law (false). Default false.
    pub enabled: bool,
    /// `epsilon`, the largest tracking error allowed (m), finite and > 0: every radius the
    /// agent reasons with grows by it. Default 0.1.
    pub tracking_error: f64,
    /// `T`, the time the controller takes to turn onto the velocity's heading (s), finite
    /// and > 0; longer when `w_max` cannot turn that fast. Default 0.4.
    pub tracking_time: f64,
    /// Vertices of the polygon approximating the trackable set, at evenly spaced headings
    /// (one straight ahead), between 8 and 128. Default 32.
    pub polygon_vertices: usize,
}

impl Default for NonholonomicConfig {
    fn default() -> Self {
        Self {
            enabled: false,
            tracking_error: 0.1,
            tracking_time: 0.4,
            polygon_vertices: 32,
        }
    }
}

impl NonholonomicConfig {
    /// Checks `tracking_error` and `tracking_time` finite and > 0 and `polygon_vertices`
    /// in 8..=128; errors name the field as `nonholonomic.FIELD`.
    pub fn validate(&self) -> Result<(), ConfigError> {
        for (name, v) in [
            ("nonholonomic.tracking_error", self.tracking_error),
            ("nonholonomic.tracking_time", self.tracking_time),
        ] {
            if !(v > 0.0) || !v.is_finite() {
                return Err(ConfigError::new(
                    name,
                    format!("must be finite and > 0 (got {v})"),
                ));
            }
        }
        if !(8..=128).contains(&self.polygon_vertices) {
            return Err(ConfigError::new(
                "nonholonomic.polygon_vertices",
                format!("must be between 8 and 128 (got {})", self.polygon_vertices),
            ));
        }
        Ok(())
    }
}

/// `k(theta)`: the controller's speed over `|u|` while turning through `theta`, the speed
/// whose arc ends nearest the holonomic point (1 straight ahead, 0 straight behind).
fn speed_ratio(theta: f64) -> f64 {
    let half = 0.5 * theta.abs();
    if half < 1e-6 { 1.0 } else { half / half.tan() }
}

/// Time to align with heading difference `theta` (s): `T`, or longer when `w_max` is.
fn align_time(theta: f64, tracking_time: f64, w_max: f64) -> f64 {
    tracking_time.max(theta.abs() / w_max)
}

/// The largest tracking error per unit `|u|` (s) when the controller, replanning all the
/// while, tracks a fixed `u` at heading difference `theta` from the speed it asks for: the
/// closed loop integrated on fine steps (the paper's constant turn is not what a
/// replanning controller does: its heading error decays, and the error grows past the
/// paper's bound). The error is linear in `|u|`, so unit speed suffices.
fn unit_error(theta: f64, tracking_time: f64, w_max: f64) -> f64 {
    let h = 1e-3;
    let steps = ((8.0 * tracking_time + theta.abs() / w_max) / h) as usize;
    let (mut p, mut phi, mut worst) = (Vec2::zeros(), 0.0_f64, 0.0_f64);
    let u = Vec2::new(theta.cos(), theta.sin());
    for k in 1..=steps {
        let err = theta - phi;
        let v = speed_ratio(err);
        p += h * v * Vec2::new(phi.cos(), phi.sin());
        phi += h * err / align_time(err, tracking_time, w_max);
        worst = worst.max((u * (k as f64 * h) - p).norm());
    }
    worst
}

/// The trackable velocities of one robot: a convex polygon in its own frame (x ahead),
/// counter-clockwise, built once from its limits.
#[derive(Debug, Clone, PartialEq)]
pub struct Trackable {
    /// Vertices in the robot frame (m/s).
    vertices: Vec<Vec2>,
    tracking_time: f64,
    w_max: f64,
}

impl Trackable {
    /// The polygon for `cfg` and `limits`: at each of `polygon_vertices` headings the
    /// largest speed whose tracking error stays within `tracking_error` (at most `v_max`),
    /// then radii lowered where needed so the polygon is convex and inside that set.
    pub fn new(cfg: &NonholonomicConfig, limits: &Limits) -> Self {
        let n = cfg.polygon_vertices;
        let mut radius: Vec<f64> = (0..n)
            .map(|i| {
                let theta = wrap_angle(std::f64::consts::TAU * i as f64 / n as f64);
                let e = unit_error(theta, cfg.tracking_time, limits.w_max);
                if e <= 0.0 {
                    limits.v_max
                } else {
                    (cfg.tracking_error / e).min(limits.v_max)
                }
            })
            .collect();
        let dir = |i: usize| {
            let a = std::f64::consts::TAU * i as f64 / n as f64;
            Vec2::new(a.cos(), a.sin())
        };
        // A dent at vertex i (it lies inside the chord of its neighbours): lowering both
        // neighbours by the same factor moves the chord onto it. Radii only shrink, so
        // the polygon stays inside the trackable set; a few sweeps settle it.
        for _ in 0..200 {
            let mut dented = false;
            for i in 0..n {
                let (l, r) = ((i + n - 1) % n, (i + 1) % n);
                let (a, b) = (dir(l) * radius[l], dir(r) * radius[r]);
                let chord = det(a, b - a) / det(dir(i), b - a);
                if chord > radius[i] * (1.0 + 1e-12) {
                    let s = radius[i] / chord;
                    radius[l] *= s;
                    radius[r] *= s;
                    dented = true;
                }
            }
            if !dented {
                break;
            }
        }
        Self {
            vertices: (0..n).map(|i| dir(i) * radius[i]).collect(),
            tracking_time: cfg.tracking_time,
            w_max: limits.w_max,
        }
    }

    /// The polygon's vertices in the robot frame (m/s), counter-clockwise, the first
    /// straight ahead.
    pub fn vertices(&self) -> &[Vec2] {
        &self.vertices
    }

    /// How far the robot may stray from its holonomic disc's centre (m): `tracking_error`,
    /// or more when one step `dt` of explicit Euler, which moves the robot with its current
    /// velocity (forward, at most `v_max`) rather than the chosen one, strays farther.
    pub fn stray_bound(&self, tracking_error: f64, v_max: f64, dt: f64) -> f64 {
        let current = Vec2::new(v_max.max(0.0), 0.0);
        let one_step = self
            .vertices
            .iter()
            .map(|&u| (u - current).norm().max(u.norm()))
            .fold(0.0, f64::max);
        tracking_error.max(dt * one_step)
    }

    /// Appends the polygon's edges for a robot heading `theta` (rad) to `out` as lines
    /// (inside on the left, as ORCA's half-planes).
    pub fn push_lines(&self, theta: f64, out: &mut Vec<Line>) {
        let (s, c) = theta.sin_cos();
        let world = |v: Vec2| Vec2::new(c * v.x - s * v.y, s * v.x + c * v.y);
        let n = self.vertices.len();
        for i in 0..n {
            let (a, b) = (world(self.vertices[i]), world(self.vertices[(i + 1) % n]));
            out.push(Line {
                point: a,
                direction: (b - a).normalize(),
            });
        }
    }

    /// The paper's controller tracking the holonomic velocity `u` from `state`: `(a, w)`
    /// within the limits.
    pub fn control(&self, state: &State, u: Vec2, limits: &Limits, dt: f64) -> (f64, f64) {
        let speed = u.norm();
        let (theta, v_des) = if speed > 1e-9 {
            let theta = wrap_angle(u.y.atan2(u.x) - state.theta);
            (theta, speed_ratio(theta) * speed)
        } else {
            (0.0, 0.0)
        };
        let w = theta / align_time(theta, self.tracking_time, limits.w_max);
        (
            ((v_des - state.v) / dt).clamp(-limits.a_max, limits.a_max),
            w.clamp(-self.w_max, self.w_max),
        )
    }
}
