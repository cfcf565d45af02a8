//! Unit tests of `geometry`.

use super::*;

#[test]
fn wrap_angle_range() {
    use std::f64::consts::PI;
    assert!((wrap_angle(3.0 * PI) - PI).abs() < 1e-12);
    assert!((wrap_angle(-0.5) + 0.5).abs() < 1e-15);
    assert!((wrap_angle(2.0 * PI + 0.25) - 0.25).abs() < 1e-12);
}

#[test]
fn circle_signed_distance() {
    let c = Collider::new(Shape::Circle {
        center: [1.0, 0.0],
        radius: 0.5,
    })
    .unwrap();
    assert!((c.signed_distance(Vec2::new(3.0, 0.0)) - 1.5).abs() < 1e-12);
    assert!((c.signed_distance(Vec2::new(1.2, 0.0)) + 0.3).abs() < 1e-12);
}

#[test]
fn rotated_rectangle_distance_matches_hand_computation() {
    // A 2 x 1 box rotated by 90 degrees is 1 wide in x and 2 tall in y.
    let r = Collider::new(Shape::Rectangle {
        center: [0.0, 0.0],
        size: [2.0, 1.0],
        angle: std::f64::consts::FRAC_PI_2,
    })
    .unwrap();
    assert!((r.signed_distance(Vec2::new(1.5, 0.0)) - 1.0).abs() < 1e-9);
    assert!((r.signed_distance(Vec2::new(0.0, 1.5)) - 0.5).abs() < 1e-9);
    assert!((r.signed_distance(Vec2::new(0.0, 0.0)) + 0.5).abs() < 1e-9);
    let vs = r.shape().polygon_vertices().unwrap();
    assert!(signed_area(&vs) > 0.0);
}

#[test]
fn polygon_orientation_and_convexity() {
    let cw = Shape::Polygon {
        vertices: vec![[0.0, 0.0], [0.0, 1.0], [1.0, 1.0], [1.0, 0.0]],
    };
    cw.validate().unwrap();
    let vs = cw.polygon_vertices().unwrap();
    assert!(signed_area(&vs) > 0.0, "stored counter-clockwise");
    let dart = Shape::Polygon {
        vertices: vec![[0.0, 0.0], [2.0, 0.0], [1.0, 0.3], [1.0, 2.0]],
    };
    assert_eq!(dart.validate(), Err(ShapeError::NotConvex));
    let c = Collider::new(cw).unwrap();
    assert!((c.signed_distance(Vec2::new(2.0, 0.5)) - 1.0).abs() < 1e-9);
}

#[test]
fn segment_blocking() {
    let r = Collider::new(Shape::Rectangle {
        center: [0.0, 0.0],
        size: [1.0, 1.0],
        angle: 0.0,
    })
    .unwrap();
    assert!(r.blocks_segment(Vec2::new(-2.0, 0.0), Vec2::new(2.0, 0.0)));
    assert!(!r.blocks_segment(Vec2::new(-2.0, 1.0), Vec2::new(2.0, 1.0)));
    assert!(!r.blocks_segment(Vec2::new(-2.0, 0.0), Vec2::new(-1.0, 0.0)));
}

#[test]
fn bad_shapes_are_rejected() {
    assert!(
        Collider::new(Shape::Circle {
            center: [0.0, 0.0],
            radius: 0.0
        })
        .is_err()
    );
    assert!(
        Shape::Polygon {
            vertices: vec![[0.0, 0.0], [1.0, 0.0]]
        }
        .validate()
        .is_err()
    );
}
