//! Unit tests of `dynamics`.

use super::*;

#[test]
fn unicycle_matches_paper_euler_step() {
    let s = State::new(1.0, 2.0, 0.3, 0.8);
    let l = Limits::default();
    let n = Dynamics::Unicycle
        .step(&s, &Control::Unicycle { a: 0.5, w: -0.2 }, &l, 0.1)
        .unwrap();
    assert_eq!(n.x, 1.0 + 0.1 * 0.8 * 0.3f64.cos());
    assert_eq!(n.y, 2.0 + 0.1 * 0.8 * 0.3f64.sin());
    assert_eq!(n.theta, 0.3 - 0.02);
    assert_eq!(n.v, 0.8 + 0.05);
}

#[test]
fn unicycle_respects_limits() {
    let l = Limits {
        v_min: -0.2,
        v_max: 1.0,
        a_max: 1.0,
        w_max: 0.5,
    };
    let s = State::new(0.0, 0.0, 0.0, 0.95);
    let n = Dynamics::Unicycle
        .step(&s, &Control::Unicycle { a: 10.0, w: 10.0 }, &l, 0.1)
        .unwrap();
    assert_eq!(n.v, 1.0, "speed capped at v_max");
    assert!((n.theta - 0.05).abs() < 1e-15, "turn rate capped at w_max");
    let s = State::new(0.0, 0.0, 0.0, -0.15);
    let n = Dynamics::Unicycle
        .step(&s, &Control::Unicycle { a: -1.0, w: 0.0 }, &l, 0.1)
        .unwrap();
    assert_eq!(n.v, -0.2, "reverse capped at v_min");
}

#[test]
fn holonomic_caps_speed_and_moves_with_new_velocity() {
    let l = Limits {
        v_max: 2.0,
        ..Limits::default()
    };
    let s = State::new(0.0, 0.0, 0.0, 0.0);
    let n = Dynamics::Holonomic
        .step(&s, &Control::Velocity { vx: 3.0, vy: 4.0 }, &l, 0.25)
        .unwrap();
    assert!((n.v - 2.0).abs() < 1e-15);
    let vel = n.velocity();
    assert!((vel.x - 1.2).abs() < 1e-12 && (vel.y - 1.6).abs() < 1e-12);
    assert!((n.x - 0.3).abs() < 1e-12 && (n.y - 0.4).abs() < 1e-12);
}

#[test]
fn wrong_or_non_finite_controls_are_errors() {
    let s = State::new(0.0, 0.0, 0.0, 0.0);
    let l = Limits::default();
    assert!(matches!(
        Dynamics::Unicycle.step(&s, &Control::Velocity { vx: 1.0, vy: 0.0 }, &l, 0.1),
        Err(ControlError::WrongKind { .. })
    ));
    assert!(matches!(
        Dynamics::Unicycle.step(
            &s,
            &Control::Unicycle {
                a: f64::NAN,
                w: 0.0
            },
            &l,
            0.1
        ),
        Err(ControlError::NonFinite(_))
    ));
}

#[test]
fn brake_stops_within_limits() {
    let l = Limits::default();
    let mut s = State::new(0.0, 0.0, 0.0, 1.4);
    for _ in 0..20 {
        let c = Dynamics::Unicycle.brake(&s, &l, 0.1);
        s = Dynamics::Unicycle.step(&s, &c, &l, 0.1).unwrap();
    }
    assert!(s.v.abs() < 1e-12);
}

#[test]
fn limits_validation() {
    assert!(Limits::default().validate().is_ok());
    let bad = Limits {
        v_min: 2.0,
        v_max: 1.0,
        ..Limits::default()
    };
    assert_eq!(bad.validate().unwrap_err().0, "v_min");
    let bad = Limits {
        a_max: 0.0,
        ..Limits::default()
    };
    assert_eq!(bad.validate().unwrap_err().0, "a_max");
}
