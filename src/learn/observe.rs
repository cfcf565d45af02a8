//! The learner's observation (the paper's Appendix C): agent-centric features of the
//! learner, of each agent it perceives (nearest first, within its perception rules), of
//! the boundary and of the obstacles, written into one flat `f32` row.

use crate::agent::Goal;
use crate::dynamics::State;
use crate::geometry::{Aabb, Vec2};
use crate::map::Map;
use crate::planner::ObservedAgent;

use super::config::{Frame, ObservationConfig};

/// Features of the learner itself: goal offset `(x_g - x, y_g - y)`, heading difference
/// `theta_g - theta` with its cosine and sine, speed `v`, distance to the goal.
pub const EGO_FEATURES: usize = 7;
/// Features of one observed agent: its offset, heading difference (angle, cos, sin),
/// speed, its goal's offset from the learner, its goal heading's difference (angle, cos,
/// sin), its goal speed and its distance to its goal.
pub const AGENT_FEATURES: usize = 13;
/// Features of the boundary or of one obstacle.
pub const BOX_FEATURES: usize = 4;

/// Where each part of the observation lies in the flat row.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ObservationLayout {
    /// Slots for observed agents (`k`).
    pub agents: usize,
    /// Whether the boundary's four offsets are present.
    pub boundary: bool,
    /// How many obstacles' four offsets are present.
    pub obstacles: usize,
}

impl ObservationLayout {
    /// The layout for `config` in a scene with `others` other agents and `obstacles`.
    pub fn new(config: &ObservationConfig, others: usize, obstacles: usize) -> Self {
        Self {
            agents: config.max_agents.unwrap_or(others),
            boundary: config.boundary,
            obstacles: if config.obstacles { obstacles } else { 0 },
        }
    }
    /// Length of the flat row.
    pub fn dim(&self) -> usize {
        self.parts().iter().map(|p| p.len).sum()
    }
    /// The parts in order: `ego` `[7]`, `agents` `[k, 13]`, `agents_mask` `[k]`,
    /// `boundary` `[4]` (if on), `obstacles` `[m, 4]` (if any).
    pub fn parts(&self) -> Vec<ObservationPart> {
        let mut parts = Vec::new();
        let mut offset = 0;
        let mut push = |name, shape: Vec<usize>| {
            let len = shape.iter().product();
            parts.push(ObservationPart {
                name,
                offset,
                len,
                shape,
            });
            offset += len;
        };
        push("ego", vec![EGO_FEATURES]);
        push("agents", vec![self.agents, AGENT_FEATURES]);
        push("agents_mask", vec![self.agents]);
        if self.boundary {
            push("boundary", vec![BOX_FEATURES]);
        }
        if self.obstacles > 0 {
            push("obstacles", vec![self.obstacles, BOX_FEATURES]);
        }
        parts
    }
}

/// One named part of the flat observation row.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ObservationPart {
    /// `ego`, `agents`, `agents_mask`, `boundary` or `obstacles`.
    pub name: &'static str,
    /// First index in the row.
    pub offset: usize,
    /// Number of entries.
    pub len: usize,
    /// Its shape as an array.
    pub shape: Vec<usize>,
}

/// The learner's state and goal, what it sees, and the map.
pub struct Observed<'a> {
    /// The learner's state.
    pub state: &'a State,
    /// The learner's goal.
    pub goal: &'a Goal,
    /// The agents it perceives, nearest first.
    pub others: &'a [ObservedAgent],
    /// The map.
    pub map: &'a Map,
}

/// `b - a` wrapped to `(-pi, pi]`.
fn angle_diff(b: f64, a: f64) -> f64 {
    let d = (b - a).rem_euclid(std::f64::consts::TAU);
    if d > std::f64::consts::PI {
        d - std::f64::consts::TAU
    } else {
        d
    }
}

/// The heading a goal asks for: its own, or else the bearing from `p` to it (so the
/// heading difference says which way to turn).
fn goal_heading(goal: &Goal, p: Vec2, theta: f64) -> f64 {
    goal.heading.unwrap_or_else(|| {
        let d = goal.position() - p;
        if d.norm_squared() > 0.0 {
            d.y.atan2(d.x)
        } else {
            theta
        }
    })
}

/// Writes the observation of `o` into `out` (of length `layout.dim()`).
pub fn encode(o: &Observed<'_>, layout: &ObservationLayout, frame: Frame, out: &mut [f32]) {
    debug_assert_eq!(out.len(), layout.dim());
    let s = o.state;
    let p = s.position();
    let (sin, cos) = s.theta.sin_cos();
    // An offset in the chosen frame.
    let rel = |q: Vec2| -> [f64; 2] {
        let d = q - p;
        match frame {
            Frame::World => [d.x, d.y],
            Frame::Ego => [cos * d.x + sin * d.y, -sin * d.x + cos * d.y],
        }
    };
    let mut k = 0;
    let mut put = |v: f64| {
        out[k] = v as f32;
        k += 1;
    };
    let g = o.goal.position();
    let gd = rel(g);
    let dth = angle_diff(goal_heading(o.goal, p, s.theta), s.theta);
    for v in [gd[0], gd[1], dth, dth.cos(), dth.sin(), s.v, (g - p).norm()] {
        put(v);
    }
    let shown = o.others.len().min(layout.agents);
    for a in &o.others[..shown] {
        let q = a.state.position();
        let off = rel(q);
        let dth = angle_diff(a.state.theta, s.theta);
        let ag = a.goal_estimate.position();
        let goff = rel(ag);
        let gth = angle_diff(goal_heading(&a.goal_estimate, q, a.state.theta), s.theta);
        for v in [
            off[0],
            off[1],
            dth,
            dth.cos(),
            dth.sin(),
            a.state.v,
            goff[0],
            goff[1],
            gth,
            gth.cos(),
            gth.sin(),
            0.0, // goals are at rest
            (ag - q).norm(),
        ] {
            put(v);
        }
    }
    for _ in shown * AGENT_FEATURES..layout.agents * AGENT_FEATURES {
        put(0.0);
    }
    for slot in 0..layout.agents {
        put(if slot < shown { 1.0 } else { 0.0 });
    }
    let mut put_box = |b: &Aabb| {
        for v in [
            p.x - b.min[0],
            p.x - b.max[0],
            p.y - b.min[1],
            p.y - b.max[1],
        ] {
            put(v);
        }
    };
    if layout.boundary {
        put_box(&o.map.boundary);
    }
    for ob in o.map.obstacles().iter().take(layout.obstacles) {
        let b = ob.shape().bounding_box();
        // The paper's order: right edge, left edge, top edge, bottom edge.
        for v in [
            p.x - b.max[0],
            p.x - b.min[0],
            p.y - b.max[1],
            p.y - b.min[1],
        ] {
            out[k] = v as f32;
            k += 1;
        }
    }
    debug_assert_eq!(k, out.len());
}
