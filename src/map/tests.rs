//! The obstacle index answers exactly what a scan of every obstacle answers.

use super::*;
use crate::geometry::Shape;

/// A deterministic map of `n` mixed obstacles (discs, rotated rectangles, triangles and
/// diamonds, some overlapping) in a 40 m square.
fn mixed_map(n: usize, seed: u64) -> Map {
    let mut rng = Rng(seed);
    let mut obstacles = Vec::new();
    for k in 0..n {
        let (x, y) = (rng.uniform(-18.0, 18.0), rng.uniform(-18.0, 18.0));
        let s = rng.uniform(0.1, 1.5);
        let shape = match k % 4 {
            0 => Shape::Circle {
                center: [x, y],
                radius: s,
            },
            1 => Shape::Rectangle {
                center: [x, y],
                size: [s, rng.uniform(0.1, 4.0)],
                angle: rng.uniform(-3.0, 3.0),
            },
            2 => Shape::Polygon {
                vertices: vec![[x, y], [x + s, y], [x, y + s]],
            },
            _ => Shape::Polygon {
                vertices: vec![[x - s, y], [x, y - s], [x + s, y], [x, y + s]],
            },
        };
        obstacles.push(Obstacle::new(None, shape).unwrap());
    }
    let boundary = Aabb {
        min: [-20.0, -20.0],
        max: [20.0, 20.0],
    };
    Map::new(boundary, obstacles)
}

struct Rng(u64);
impl Rng {
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        lo + (hi - lo) * (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// The answers of a scan over every obstacle.
fn scan_distance(map: &Map, p: Vec2) -> (f64, Option<usize>) {
    let mut best = (f64::INFINITY, None);
    for (i, o) in map.obstacles().iter().enumerate() {
        let d = o.signed_distance(p);
        if d < best.0 {
            best = (d, Some(i));
        }
    }
    best
}

fn scan_segment_clearance(map: &Map, a: Vec2, b: Vec2) -> f64 {
    let mut c = map.boundary_clearance(a).min(map.boundary_clearance(b));
    for o in map.obstacles() {
        c = c.min(o.segment_distance(a, b));
    }
    c
}

#[test]
fn indexed_queries_equal_a_scan_of_every_obstacle() {
    for (n, seed) in [(40, 1), (300, 2), (1200, 3)] {
        let mut map = mixed_map(n, seed);
        assert!(map.index.is_some(), "{n} obstacles are indexed");
        // Obstacles added after construction are found too.
        let late = Shape::Circle {
            center: [3.0, -2.0],
            radius: 0.7,
        };
        map.add_obstacle(Obstacle::new(None, late).unwrap());
        let mut rng = Rng(seed + 100);
        for _ in 0..3000 {
            // Points anywhere (also outside the boundary and inside obstacles), segments
            // from short to across the map.
            let p = Vec2::new(rng.uniform(-22.0, 22.0), rng.uniform(-22.0, 22.0));
            let len = [0.2, 2.0, 40.0][(rng.uniform(0.0, 3.0) as usize).min(2)];
            let q = p + Vec2::new(rng.uniform(-len, len), rng.uniform(-len, len));
            let c = rng.uniform(-0.2, 1.5);
            let (d, which) = map.obstacle_distance(p);
            let (sd, swhich) = scan_distance(&map, p);
            assert_eq!(
                (d.to_bits(), which),
                (sd.to_bits(), swhich),
                "distance at {p:?}"
            );
            let clearance = d.min(map.boundary_clearance(p));
            assert_eq!(map.clear_of(p, c), clearance >= c, "clear_of({p:?}, {c})");
            let sc = scan_segment_clearance(&map, p, q);
            assert_eq!(
                map.segment_clearance(p, q).to_bits(),
                sc.to_bits(),
                "{p:?}-{q:?}"
            );
            assert_eq!(
                map.segment_clear_of(p, q, c),
                sc >= c,
                "{p:?}-{q:?} clear of {c}"
            );
            let sight = !map.obstacles().iter().any(|o| o.blocks_segment(p, q));
            assert_eq!(map.line_of_sight(p, q), sight, "sight {p:?}-{q:?}");
        }
    }
}

#[test]
fn small_maps_scan_and_large_ones_index() {
    assert!(mixed_map(INDEX_FROM - 1, 7).index.is_none());
    assert!(mixed_map(INDEX_FROM, 7).index.is_some());
    let empty = Map::new(mixed_map(1, 1).boundary, Vec::new());
    assert_eq!(
        empty.obstacle_distance(Vec2::new(0.0, 0.0)),
        (f64::INFINITY, None)
    );
}
