//! Steering laws shared by planners (the blind route follower, ORCA's unicycle tracking,
//! IPG's docking and route following): how a unicycle turns toward a heading and how fast
//! it may approach a point and still stop there.

use crate::dynamics::{Limits, State};
use crate::geometry::wrap_angle;

/// Unicycle tracking law: turn toward `heading` with gain `heading_gain` (1/s) and
/// reach speed `v_des`, within the limits. Returns `(a, w)`.
#[inline]
pub fn track(
    s: &State,
    heading: f64,
    v_des: f64,
    heading_gain: f64,
    l: &Limits,
    dt: f64,
) -> (f64, f64) {
    let err = wrap_angle(heading - s.theta);
    (
        ((v_des - s.v) / dt).clamp(-l.a_max, l.a_max),
        (heading_gain * err).clamp(-l.w_max, l.w_max),
    )
}

/// Speed for heading to a point `dist` metres away along a path of `remaining` metres:
/// at most `speed`, slow enough to stop at the end with 80% of `a_max`, and only when
/// roughly facing it (`heading_error`).
#[inline]
pub fn approach_speed(speed: f64, remaining: f64, heading_error: f64, a_max: f64) -> f64 {
    speed.min((2.0 * 0.8 * a_max * remaining).sqrt()) * heading_error.cos().max(0.0).powi(3)
}
