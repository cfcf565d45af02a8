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

/// A square map `side` metres wide with a 20 m wall (1 m thick) across x = 0.
fn wall_map(side: f64) -> Map {
    let h = 0.5 * side;
    let wall = Shape::Rectangle {
        center: [0.0, 0.0],
        size: [1.0, 20.0],
        angle: 0.0,
    };
    Map::new(
        Aabb {
            min: [-h, -h],
            max: [h, h],
        },
        vec![Obstacle::new(None, wall).unwrap()],
    )
}

#[test]
fn a_huge_map_routes_round_a_wall_on_fine_cells() {
    let (start, goal) = (Vec2::new(-8.0, 0.0), Vec2::new(8.0, 0.0));
    for side in [40.0, 1.0e4, 1.0e6] {
        let m = wall_map(side);
        let r = plan_route(&m, start, goal, 0.45, 0.35);
        let mut prev = start;
        let mut len = 0.0;
        for &p in &r {
            assert!(
                segment_is_clear(&m, prev, p, 0.35),
                "{side}: {prev:?} -> {p:?}"
            );
            len += (p - prev).norm();
            prev = p;
        }
        // Round an end of the wall: 2 x sqrt(8^2 + 10.45^2) = 26.3 m at best.
        assert!(
            len > 26.0 && len < 27.5,
            "{side}: route length {len}: {r:?}"
        );
        assert!(route_keeping(&m, start, goal, 0.35).is_some(), "{side}");
        // The field from the start's side: about the route's length (8-connected cells), and it steers
        // toward an end of the wall, not into it.
        let field = CostToGo::build(&m, goal, 0.45, start);
        assert!(field.covers(start), "{side}");
        let d = field.distance(start);
        assert!(d > 26.0 && d < 29.0, "{side}: field distance {d}");
        let toward = field.steer(&m, start, 0.35) - start;
        assert!(toward.y.abs() / toward.norm() > 0.6, "{side}: {toward:?}");
    }
}

#[test]
fn nearest_spot_on_a_huge_map_searches_round_its_start() {
    let m = wall_map(1.0e6);
    let start = Vec2::new(-8.0, 0.0);
    let beyond = |p: Vec2| p.x > 1.0;
    let open = |_: Vec2| false;
    let (spot, d) = nearest_spot(&m, start, 0.3, 40.0, &open, &beyond).expect("a spot");
    assert!(spot.x > 1.0 && (spot - start).norm() < 40.0, "{spot:?}");
    assert!(d > 14.0 && d < 17.0, "{d}");
}
