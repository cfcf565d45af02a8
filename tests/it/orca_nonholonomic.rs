//! Non-holonomic ORCA (the unicycle profile `orca`): the trackable polygon keeps the
//! tracking error within its bound, robots stay within that bound of their planned
//! holonomic discs, head-on pairs never overlap, and bad parameters name the field.

use crate::common::{open_scene, scene};
use ipgsim::dynamics::{Control, Dynamics, Limits, State};
use ipgsim::geometry::Vec2;
use ipgsim::orca::{NonholonomicConfig, Trackable};

/// The unicycle profile's limits, as agents/orca.yaml writes them (w_max 1.5708, not pi/2).
#[allow(clippy::approx_constant)]
const LIMITS: Limits = Limits {
    v_min: -0.5,
    v_max: 1.2,
    a_max: 1.0,
    w_max: 1.5708,
};

/// The default non-holonomic settings, switched on, and their polygon for [`LIMITS`].
fn profile_trackable() -> (NonholonomicConfig, Trackable) {
    let cfg = NonholonomicConfig {
        enabled: true,
        ..Default::default()
    };
    let t = Trackable::new(&cfg, &LIMITS);
    (cfg, t)
}

/// Largest distance between a unicycle tracking `u` with the paper's controller from
/// `state` and the holonomic point `p + u t`, over `seconds` of steps of `dt`.
fn tracking_error(t: &Trackable, state: State, u: Vec2, dt: f64, seconds: f64) -> f64 {
    let (mut s, start) = (state, state.position());
    let mut worst: f64 = 0.0;
    for k in 1..=(seconds / dt).round() as usize {
        let (a, w) = t.control(&s, u, &LIMITS, dt);
        s = Dynamics::Unicycle
            .step(&s, &Control::Unicycle { a, w }, &LIMITS, dt)
            .unwrap();
        worst = worst.max((s.position() - (start + u * (k as f64 * dt))).norm());
    }
    worst
}

#[test]
fn every_velocity_of_the_polygon_is_tracked_within_the_error_bound() {
    let (cfg, t) = profile_trackable();
    let vs = t.vertices();
    assert_eq!(vs.len(), cfg.polygon_vertices);
    // Straight ahead at full speed; convex, counter-clockwise.
    assert!((vs[0] - Vec2::new(LIMITS.v_max, 0.0)).norm() < 1e-12);
    for i in 0..vs.len() {
        let (a, b, c) = (vs[i], vs[(i + 1) % vs.len()], vs[(i + 2) % vs.len()]);
        let turn = (b - a).x * (c - b).y - (b - a).y * (c - b).x;
        assert!(turn >= -1e-12, "dent at vertex {}", (i + 1) % vs.len());
    }
    // The paper's model: the robot starts at the speed the controller asks for, so only
    // the turn makes an error. Vertices and edge midpoints, on fine steps.
    let mut checked = 0;
    for i in 0..vs.len() {
        for u in [vs[i], 0.5 * (vs[i] + vs[(i + 1) % vs.len()])] {
            let theta = u.y.atan2(u.x);
            let k = if theta.abs() < 1e-9 {
                1.0
            } else {
                (0.5 * theta.abs()) / (0.5 * theta.abs()).tan()
            };
            let start = State {
                x: 0.0,
                y: 0.0,
                theta: 0.0,
                v: k * u.norm(),
            };
            let e = tracking_error(&t, start, u, 1e-3, 4.0);
            assert!(
                e <= cfg.tracking_error * 1.05,
                "u = {u:?}: error {e} > {}",
                cfg.tracking_error
            );
            checked += 1;
        }
    }
    assert_eq!(checked, 2 * vs.len());
    // A velocity well outside (sideways at full speed) is not trackable within the bound.
    let start = State {
        x: 0.0,
        y: 0.0,
        theta: 0.0,
        v: 0.0,
    };
    assert!(tracking_error(&t, start, Vec2::new(0.0, 1.0), 1e-3, 4.0) > 3.0 * cfg.tracking_error);
}

/// The hallway of `orca_hallway` (1.2 m wide, 2 m long) with two unicycle ORCA agents
/// starting at heights `y0` and `y1`.
fn hallway_pair(y0: f64, y1: f64) -> String {
    let text = ipgsim::builtin::scenario("orca_hallway").unwrap();
    text.replace(
        "[-5.5, 0.0]}\n    goal",
        &format!("[-5.5, {y0}]}}\n    goal"),
    )
    .replace("[5.5, 0.0]}\n    goal", &format!("[5.5, {y1}]}}\n    goal"))
}

#[test]
fn a_head_on_unicycle_pair_in_a_hallway_never_overlaps() {
    for (y0, y1) in [
        (0.0, 0.0),
        (0.3, -0.3),
        (-1.0, 1.2),
        (0.8, 0.6),
        (-0.2, -1.5),
    ] {
        let text = hallway_pair(y0, y1);
        let s = scene(&text).unwrap();
        let mut sim = s.simulation().unwrap();
        sim.run(|_| {});
        assert!(
            sim.events().iter().all(|e| !e.kind.is_collision()),
            "starts at y {y0}, {y1}: {:?}",
            sim.events()
        );
        for m in sim.metrics() {
            assert!(m.min_agent_clearance > 0.0, "y {y0}, {y1}: {m:?}");
        }
    }
}

/// Each step an ORCA robot plans its holonomic disc (radius enlarged by the tracking
/// error) moving with the chosen velocity; the robot itself moves with its current
/// velocity (explicit Euler). Over the step it must stay within the error of that disc's
/// centre, or the enlarged discs being apart would not keep the robots apart.
#[test]
fn robots_stay_within_the_tracking_error_of_their_planned_discs() {
    let (cfg, trackable) = profile_trackable();
    for name in ["orca_hallway", "orca_intersection", "orca_t_intersection"] {
        let mut sim = ipgsim::Scene::load(name).unwrap().simulation().unwrap();
        let n = sim.world().states.len();
        let epsilon = trackable.stray_bound(cfg.tracking_error, LIMITS.v_max, sim.settings().dt);
        assert!(epsilon < 1.5 * cfg.tracking_error, "{epsilon}");
        let (mut steps, mut worst): (usize, f64) = (0, 0.0);
        loop {
            let before: Vec<Vec2> = sim.world().states.iter().map(|s| s.position()).collect();
            let dt = sim.settings().dt;
            let going = sim.step();
            for (i, &from) in before.iter().enumerate().take(n) {
                let Some(plan) = sim.last_plan(ipgsim::AgentId(i)) else {
                    continue;
                };
                let u = Vec2::new(
                    plan.diagnostic("vx").unwrap(),
                    plan.diagnostic("vy").unwrap(),
                );
                let planned = from + u * dt;
                let d = (sim.world().states[i].position() - planned).norm();
                worst = worst.max(d);
                steps += 1;
            }
            if !going {
                break;
            }
        }
        assert!(steps > 100, "{name}: {steps} agent-steps");
        assert!(
            worst <= epsilon,
            "{name}: a robot strayed {worst} m from its planned disc (bound {epsilon})"
        );
    }
}

#[test]
fn bad_nonholonomic_parameters_name_the_field() {
    for (field, value) in [
        ("tracking_error", "0"),
        ("tracking_error", "-0.1"),
        ("tracking_time", "0"),
        ("tracking_time", "-1"),
        ("polygon_vertices", "4"),
        ("polygon_vertices", "1000"),
    ] {
        let text = open_scene(
            "",
            &format!(
                "  - {{profile: orca, planner: {{type: orca, nonholonomic: {{enabled: true, {field}: {value}}}}}, start: {{position: [0, 0]}}, goal: {{position: [5, 0]}}}}\n"
            ),
        );
        let err = scene(&text).expect_err("must be rejected").to_string();
        assert!(
            err.contains(&format!("nonholonomic.{field}")) && err.contains("test.yaml:"),
            "{field}: {value}: {err}"
        );
    }
    // Holonomic agents follow any velocity: the variant does not apply.
    let text = open_scene(
        "",
        "  - {profile: orca_holonomic, planner: {type: orca, nonholonomic: {enabled: true}}, start: {position: [0, 0]}, goal: {position: [5, 0]}}\n",
    );
    let err = scene(&text).expect_err("must be rejected").to_string();
    assert!(err.contains("nonholonomic.enabled"), "{err}");
}
