//! Unit tests of `route`.

use super::*;
use crate::geometry::{Aabb, Shape};
use crate::map::Obstacle;

fn t_map() -> Map {
    Map::new(
        Aabb {
            min: [-6.0, -0.6],
            max: [6.0, 6.0],
        },
        vec![
            Obstacle::new(
                None,
                Shape::Rectangle {
                    center: [-3.3, 3.3],
                    size: [5.4, 5.4],
                    angle: 0.0,
                },
            )
            .unwrap(),
            Obstacle::new(
                None,
                Shape::Rectangle {
                    center: [3.3, 3.3],
                    size: [5.4, 5.4],
                    angle: 0.0,
                },
            )
            .unwrap(),
        ],
    )
}

#[test]
fn straight_when_clear() {
    let m = t_map();
    let r = plan_route(&m, Vec2::new(-5.0, 0.0), Vec2::new(5.0, 0.0), 0.45, 0.35);
    assert_eq!(r, vec![Vec2::new(5.0, 0.0)]);
}

#[test]
fn routes_around_the_t_corner_with_clearance() {
    let m = t_map();
    let start = Vec2::new(0.0, 5.0);
    let goal = Vec2::new(-5.0, 0.0);
    let r = plan_route(&m, start, goal, 0.45, 0.35);
    assert!(r.len() >= 2, "needs a corner: {r:?}");
    assert_eq!(*r.last().unwrap(), goal);
    let mut prev = start;
    let mut len = 0.0;
    for &p in &r {
        assert!(segment_is_clear(&m, prev, p, 0.35), "{prev:?} -> {p:?}");
        len += (p - prev).norm();
        prev = p;
    }
    // The shortest route is about 5 + 5 m; grid detours stay small.
    assert!(len < 10.5, "route length {len}");
}

#[test]
fn nearest_spot_goes_round_a_corner_not_through_a_blocked_cell() {
    // In the T's bottom corridor at x = -1: the stem (x in [-0.6, 0.6], y > 0.6) is
    // reached past x = -0.5, so blocking x in [-0.5, 0.5] leaves no spot up the stem.
    let m = t_map();
    let start = Vec2::new(-1.0, 0.0);
    let blocked = |p: Vec2| p.x.abs() < 0.5;
    let accept = |p: Vec2| p.y > 1.5;
    assert_eq!(nearest_spot(&m, start, 0.3, 30.0, &blocked, &accept), None);
    let open = |_: Vec2| false;
    let (spot, d) = nearest_spot(&m, start, 0.3, 30.0, &open, &accept).expect("a spot");
    assert!(spot.y > 1.5 && spot.x.abs() < 0.6, "{spot:?}");
    // About 1 m right and 1.5 m up, never less than the straight line.
    assert!(d >= (spot - start).norm() - 1e-9 && d < 3.5, "{d}");
    assert_eq!(nearest_spot(&m, start, 0.3, 1.0, &open, &accept), None);
    // A start that already qualifies is its own spot.
    let here = |p: Vec2| p.x < 0.0;
    assert_eq!(
        nearest_spot(&m, start, 0.3, 30.0, &open, &here),
        Some((start, 0.0))
    );
}
