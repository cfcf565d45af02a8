//! The safety filter of the `ipg` planner: the first control of a plan is kept only if
//! the ego can still brake to a stop clear of walls, obstacles and others braking too;
//! otherwise the first of a few braking manoeuvres that can ([`safe_control`]).

use crate::dynamics::{Control, Dynamics as Model, Limits, State};
use crate::planner::Observation;

/// Clearance kept by [`safe_control`] beyond touching (m).
const SAFE_MARGIN: f64 = 0.005;
/// Others farther than this (m, centre to centre) cannot meet the ego while both brake.
const SAFE_RANGE: f64 = 4.0;

/// The smallest clearance (body surface to walls, obstacles and the `others`) along one
/// step of the ego under `(a, w)` and then full braking without turning, while every
/// other brakes too (with the ego's acceleration bound, as the game assumes): what the
/// ego can still guarantee if everyone reacts.
fn stopping_clearance(
    map: &crate::map::Map,
    s: &State,
    c: (f64, f64),
    r: f64,
    others: &[(State, f64)],
    l: &Limits,
    dt: f64,
) -> f64 {
    let model = Model::Unicycle;
    let step = |s: &State, a: f64, w: f64| {
        model
            .step(s, &Control::Unicycle { a, w }, l, dt)
            .unwrap_or(*s)
    };
    let brake = |s: &State| step(s, (-s.v / dt).clamp(-l.a_max, l.a_max), 0.0);
    let clear = |x: &State, others: &[(State, f64)]| {
        let p = x.position();
        let walls = map.obstacle_distance(p).0.min(map.boundary_clearance(p)) - r;
        others
            .iter()
            .map(|(o, ro)| (o.position() - p).norm() - r - ro)
            .fold(walls, f64::min)
    };
    let mut x = step(s, c.0, c.1);
    let mut them: Vec<(State, f64)> = others.iter().map(|(o, ro)| (brake(o), *ro)).collect();
    let mut worst = clear(&x, &them);
    // At most as many steps as stopping from the top speed takes.
    let steps = ((l.v_max.max(-l.v_min) / (l.a_max * dt)).ceil() as usize).clamp(1, 200) + 1;
    for _ in 0..steps {
        if x.v == 0.0 && them.iter().all(|(o, _)| o.v == 0.0) {
            break;
        }
        x = brake(&x);
        for (o, _) in them.iter_mut() {
            *o = brake(o);
        }
        worst = worst.min(clear(&x, &them));
    }
    worst
}

/// `plan` if after it the ego can still come to a stop clear of walls and of the others
/// (all braking); else the first of braking with the planned turn, straight, fully
/// left, fully right that can; else whichever of them keeps the most clearance.
pub(super) fn safe_control(obs: &Observation<'_>, plan: (f64, f64)) -> (f64, f64) {
    let (s, r, l, dt) = (&obs.ego.state, obs.ego.radius, &obs.ego.limits, obs.dt);
    let others: Vec<(State, f64)> = obs
        .others
        .iter()
        .filter(|o| (o.state.position() - s.position()).norm() < SAFE_RANGE + r + o.radius)
        .map(|o| (o.state, o.radius))
        .collect();
    let brake = (-s.v / dt).clamp(-l.a_max, l.a_max);
    let candidates = [
        plan,
        (brake, plan.1),
        (brake, 0.0),
        (brake, l.w_max),
        (brake, -l.w_max),
    ];
    let mut best = (f64::NEG_INFINITY, plan);
    for c in candidates {
        let clearance = stopping_clearance(obs.map, s, c, r, &others, l, dt);
        if clearance >= SAFE_MARGIN {
            return c;
        }
        if clearance > best.0 {
            best = (clearance, c);
        }
    }
    best.1
}
