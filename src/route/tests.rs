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
