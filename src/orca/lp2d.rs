//! The exact incremental 2-D linear programs of the reference library RVO2
//! (`linearProgram1-3`): randomisation-free Seidel-style solves over the ORCA lines inside
//! the speed disc. Fast enough for crowds of thousands.

use super::lines::{EPSILON, Line, det};
use crate::geometry::Vec2;

/// Optimises on line `k` subject to lines `0..k` and the disc of radius `radius`.
/// `direction_opt`: maximise along `opt` (a unit vector); otherwise the point nearest `opt`.
/// `None` when lines `0..k` and the disc leave nothing of line `k`.
fn program1(lines: &[Line], k: usize, radius: f64, opt: Vec2, direction_opt: bool) -> Option<Vec2> {
    let line = &lines[k];
    let dot = line.point.dot(&line.direction);
    let disc = dot * dot + radius * radius - line.point.norm_squared();
    if disc < 0.0 {
        return None; // the speed disc misses line k entirely
    }
    let sq = disc.sqrt();
    let (mut t_left, mut t_right) = (-dot - sq, -dot + sq);
    for other in &lines[..k] {
        let denom = det(line.direction, other.direction);
        let numer = det(other.direction, line.point - other.point);
        if denom.abs() <= EPSILON {
            // (Nearly) parallel: line k is either wholly admissible or wholly not.
            if numer < 0.0 {
                return None;
            }
            continue;
        }
        let t = numer / denom;
        if denom >= 0.0 {
            t_right = t_right.min(t); // `other` bounds line k on the right
        } else {
            t_left = t_left.max(t);
        }
        if t_left > t_right {
            return None;
        }
    }
    let t = if direction_opt {
        if opt.dot(&line.direction) > 0.0 {
            t_right
        } else {
            t_left
        }
    } else {
        // Not `clamp`: it panics on NaN bounds.
        let t = line.direction.dot(&(opt - line.point));
        if t < t_left {
            t_left
        } else if t > t_right {
            t_right
        } else {
            t
        }
    };
    Some(line.point + t * line.direction)
}

/// Seeks the velocity nearest `opt` (or, with `direction_opt`, farthest along the unit
/// vector `opt`) that satisfies every line inside the disc. Returns the result and the
/// number of lines satisfied: `lines.len()` on success, else the first line that could not
/// be met (the result then satisfies the lines before it).
pub fn program2(lines: &[Line], radius: f64, opt: Vec2, direction_opt: bool) -> (Vec2, usize) {
    let mut result = if direction_opt {
        opt * radius
    } else if opt.norm_squared() > radius * radius {
        opt.normalize() * radius
    } else {
        opt
    };
    for k in 0..lines.len() {
        if lines[k].violation(result) > 0.0 {
            match program1(lines, k, radius, opt, direction_opt) {
                Some(r) => result = r,
                None => return (result, k),
            }
        }
    }
    (result, lines.len())
}

/// The fallback when no velocity satisfies every line: keeps the first `n_obstacle` lines
/// hard and minimises the largest violation of the others, starting from `result` (which
/// satisfies the lines before `begin`).
pub fn program3(
    lines: &[Line],
    n_obstacle: usize,
    begin: usize,
    radius: f64,
    result: Vec2,
) -> Vec2 {
    let mut result = result;
    let mut distance = 0.0;
    let mut projected: Vec<Line> = Vec::with_capacity(lines.len());
    for i in begin..lines.len() {
        let li = &lines[i];
        if li.violation(result) <= distance {
            continue;
        }
        // Lines where violating li equals violating lj (their bisectors), plus the
        // obstacle lines, bound the region where li is the worst violated.
        projected.clear();
        projected.extend_from_slice(&lines[..n_obstacle]);
        for lj in &lines[n_obstacle..i] {
            let d = det(li.direction, lj.direction);
            let point = if d.abs() <= EPSILON {
                if li.direction.dot(&lj.direction) > 0.0 {
                    continue; // same direction: lj never dominates
                }
                0.5 * (li.point + lj.point)
            } else {
                li.point + (det(lj.direction, li.point - lj.point) / d) * li.direction
            };
            projected.push(Line {
                point,
                direction: (lj.direction - li.direction).normalize(),
            });
        }
        let previous = result;
        let (r, ok) = program2(
            &projected,
            radius,
            Vec2::new(-li.direction.y, li.direction.x),
            true,
        );
        // Failure can only come from rounding (the previous result is feasible): keep it.
        result = if ok < projected.len() { previous } else { r };
        distance = li.violation(result);
    }
    result
}

/// RVO2's velocity selection: the admissible velocity nearest `preferred`, or the
/// least-violating one when the lines conflict. Returns the velocity and whether the
/// fallback was needed.
pub fn select(lines: &[Line], n_obstacle: usize, max_speed: f64, preferred: Vec2) -> (Vec2, bool) {
    let (v, satisfied) = program2(lines, max_speed, preferred, false);
    if satisfied < lines.len() {
        (program3(lines, n_obstacle, satisfied, max_speed, v), true)
    } else {
        (v, false)
    }
}
