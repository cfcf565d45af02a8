//! Agent state, controls, limits and the two motion models.
//!
//! One state layout serves both models: position, heading and signed speed.
//! For a holonomic agent heading is the direction of its velocity and speed its
//! magnitude, so [`State::velocity`] is exact for both.

use crate::geometry::Vec2;
use serde::{Deserialize, Serialize};

/// Kinematic state of one agent.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct State {
    /// Position x (m).
    pub x: f64,
    /// Position y (m).
    pub y: f64,
    /// Heading (rad).
    pub theta: f64,
    /// Signed forward speed (m/s); negative is reversing (unicycle only).
    pub v: f64,
}

impl State {
    /// A state at `(x, y)` (m) with heading `theta` (rad) and signed speed `v` (m/s).
    pub fn new(x: f64, y: f64, theta: f64, v: f64) -> Self {
        Self { x, y, theta, v }
    }
    /// Position (m).
    pub fn position(&self) -> Vec2 {
        Vec2::new(self.x, self.y)
    }
    /// Velocity vector (m/s).
    pub fn velocity(&self) -> Vec2 {
        let (s, c) = self.theta.sin_cos();
        Vec2::new(self.v * c, self.v * s)
    }
    /// A state moving with velocity `vel`; keeps `heading` when `vel` is zero.
    pub fn with_velocity(x: f64, y: f64, vel: Vec2, heading: f64) -> Self {
        let speed = vel.norm();
        let theta = if speed > 0.0 {
            vel.y.atan2(vel.x)
        } else {
            heading
        };
        Self::new(x, y, theta, speed)
    }
    /// True when no component is NaN or infinite.
    pub fn is_finite(&self) -> bool {
        self.x.is_finite() && self.y.is_finite() && self.theta.is_finite() && self.v.is_finite()
    }
}

/// A control input. Which variant an agent takes depends on its [`Dynamics`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Control {
    /// Unicycle input: acceleration `a` (m/s^2) and turn rate `w` (rad/s).
    Unicycle {
        /// Acceleration (m/s^2).
        a: f64,
        /// Turn rate (rad/s).
        w: f64,
    },
    /// Holonomic input: the new velocity (m/s).
    Velocity {
        /// Velocity, x component (m/s).
        vx: f64,
        /// Velocity, y component (m/s).
        vy: f64,
    },
}

impl Control {
    /// True when no component is NaN or infinite.
    pub fn is_finite(&self) -> bool {
        match *self {
            Control::Unicycle { a, w } => a.is_finite() && w.is_finite(),
            Control::Velocity { vx, vy } => vx.is_finite() && vy.is_finite(),
        }
    }
}

/// The motion model of an agent.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Dynamics {
    /// `x+ = x + dt*[v cos theta, v sin theta, w, a]` (explicit Euler, as in the paper).
    #[default]
    Unicycle,
    /// The control is the new velocity, capped at `v_max`; `position += velocity*dt`.
    Holonomic,
}

impl Dynamics {
    /// The name scene files use: `unicycle` or `holonomic`.
    pub fn name(self) -> &'static str {
        match self {
            Dynamics::Unicycle => "unicycle",
            Dynamics::Holonomic => "holonomic",
        }
    }
}

/// Actuation limits of an agent.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Limits {
    /// Lowest speed (m/s); negative allows reversing (unicycle). Default -0.5.
    pub v_min: f64,
    /// Highest speed (m/s). Default 1.5.
    pub v_max: f64,
    /// Largest |acceleration| (m/s^2). Default 1.5. Unicycle only.
    pub a_max: f64,
    /// Largest |turn rate| (rad/s). Default pi/2. Unicycle only.
    pub w_max: f64,
}

impl Default for Limits {
    fn default() -> Self {
        Self {
            v_min: -0.5,
            v_max: 1.5,
            a_max: 1.5,
            w_max: std::f64::consts::FRAC_PI_2,
        }
    }
}

/// Why a set of limits is unusable.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LimitsError {
    /// `v_max`, `a_max` or `w_max` is not positive (or is NaN).
    #[error("{field} must be > 0 (got {value})")]
    NonPositive {
        /// The limit's name (`v_max`, `a_max` or `w_max`).
        field: &'static str,
        /// Its value.
        value: f64,
    },
    /// `v_min` is above `v_max`.
    #[error("v_min ({v_min}) must not exceed v_max ({v_max})")]
    MinAboveMax {
        /// Lowest speed (m/s).
        v_min: f64,
        /// Highest speed (m/s).
        v_max: f64,
    },
}

impl Limits {
    /// Checks `v_max, a_max, w_max > 0` and `v_min <= v_max`.
    pub fn validate(&self) -> Result<(), (&'static str, LimitsError)> {
        for (field, value) in [
            ("v_max", self.v_max),
            ("a_max", self.a_max),
            ("w_max", self.w_max),
        ] {
            if !(value > 0.0) {
                return Err((field, LimitsError::NonPositive { field, value }));
            }
        }
        if self.v_min > self.v_max {
            return Err((
                "v_min",
                LimitsError::MinAboveMax {
                    v_min: self.v_min,
                    v_max: self.v_max,
                },
            ));
        }
        Ok(())
    }
}

/// Why a control cannot be applied.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ControlError {
    /// The control has a NaN or infinite component.
    #[error("control has non-finite values: {0:?}")]
    NonFinite(Control),
    /// The control's variant does not fit the agent's motion model.
    #[error("a {dynamics} agent cannot take a {got} control")]
    WrongKind {
        /// The agent's motion model ([`Dynamics::name`]).
        dynamics: &'static str,
        /// The kind of control it got, e.g. `unicycle (a, w)`.
        got: &'static str,
    },
}

impl Dynamics {
    /// Advances `state` by one step of `dt` seconds under `control`, clamped to `limits`.
    pub fn step(
        self,
        state: &State,
        control: &Control,
        limits: &Limits,
        dt: f64,
    ) -> Result<State, ControlError> {
        if !control.is_finite() {
            return Err(ControlError::NonFinite(*control));
        }
        match (self, *control) {
            (Dynamics::Unicycle, Control::Unicycle { a, w }) => {
                let a = a.clamp(-limits.a_max, limits.a_max);
                let w = w.clamp(-limits.w_max, limits.w_max);
                let (s, c) = state.theta.sin_cos();
                Ok(State {
                    x: state.x + dt * state.v * c,
                    y: state.y + dt * state.v * s,
                    theta: state.theta + dt * w,
                    v: (state.v + dt * a).clamp(limits.v_min, limits.v_max),
                })
            }
            (Dynamics::Holonomic, Control::Velocity { vx, vy }) => {
                let mut vel = Vec2::new(vx, vy);
                let speed = vel.norm();
                if speed > limits.v_max {
                    vel *= limits.v_max / speed;
                }
                Ok(State::with_velocity(
                    state.x + dt * vel.x,
                    state.y + dt * vel.y,
                    vel,
                    state.theta,
                ))
            }
            (d, c) => Err(ControlError::WrongKind {
                dynamics: d.name(),
                got: match c {
                    Control::Unicycle { .. } => "unicycle (a, w)",
                    Control::Velocity { .. } => "velocity",
                },
            }),
        }
    }

    /// The control that slows the agent to a stop as fast as its limits allow,
    /// without turning. Used when a planner fails.
    pub fn brake(self, state: &State, limits: &Limits, dt: f64) -> Control {
        match self {
            Dynamics::Unicycle => Control::Unicycle {
                a: (-state.v / dt).clamp(-limits.a_max, limits.a_max),
                w: 0.0,
            },
            Dynamics::Holonomic => Control::Velocity { vx: 0.0, vy: 0.0 },
        }
    }

    /// A control that leaves a resting agent at rest.
    pub fn zero_control(self) -> Control {
        match self {
            Dynamics::Unicycle => Control::Unicycle { a: 0.0, w: 0.0 },
            Dynamics::Holonomic => Control::Velocity { vx: 0.0, vy: 0.0 },
        }
    }
}

#[cfg(test)]
mod tests;
