//! Route planning among many obstacles: a 120 m square field of small diamond polygons
//! (0.8 m across, at random places) and a 5 m wall between the starts. Prints the median
//! time of one `plan_route` (the blind agent's global route, 0.45 m clearance) over
//! start-goal pairs across the field, for 200 to 5000 polygons. Then one route and one
//! cost-to-go field (IPG's goal guidance) round a 20 m wall on maps 40 m, 10 km and
//! 1000 km wide: the search must stay local, with fine cells, at any map size.
//! `cargo bench --bench route [-- N...]`.

use std::time::Instant;

use ipgsim::geometry::{Aabb, Shape, Vec2};
use ipgsim::map::{Map, Obstacle};
use ipgsim::route::{CostToGo, plan_route};

/// A deterministic field of `n` diamonds that keep 1.4 m from the points in `keep`.
fn field(n: usize, keep: &[Vec2]) -> Map {
    let mut state = 0x9e37_79b9_7f4a_7c15u64;
    let mut uniform = |lo: f64, hi: f64| {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        lo + (hi - lo) * (state >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut obstacles = Vec::with_capacity(n + 1);
    while obstacles.len() < n {
        let (x, y) = (uniform(-55.0, 55.0), uniform(-55.0, 55.0));
        if keep.iter().any(|k| (k - Vec2::new(x, y)).norm() < 1.4) {
            continue;
        }
        let r = 0.4;
        let shape = Shape::Polygon {
            vertices: vec![[x - r, y], [x, y - r], [x + r, y], [x, y + r]],
        };
        obstacles.push(Obstacle::new(None, shape).expect("a diamond"));
    }
    let wall = Shape::Rectangle {
        center: [0.0, 0.0],
        size: [1.0, 5.0],
        angle: 0.0,
    };
    obstacles.push(Obstacle::new(Some("wall".into()), wall).expect("a wall"));
    let boundary = Aabb {
        min: [-60.0, -60.0],
        max: [60.0, 60.0],
    };
    Map::new(boundary, obstacles)
}

fn main() {
    let sizes: Vec<usize> = std::env::args()
        .skip(1)
        .filter_map(|a| a.parse().ok())
        .collect();
    let sizes = if sizes.is_empty() {
        vec![200, 1000, 2000, 5000]
    } else {
        sizes
    };
    let pairs: Vec<(Vec2, Vec2)> = (0..8)
        .map(|k| {
            let y = -35.0 + 10.0 * k as f64;
            (Vec2::new(-45.0, y), Vec2::new(45.0, -y))
        })
        .collect();
    let keep: Vec<Vec2> = pairs.iter().flat_map(|&(a, b)| [a, b]).collect();
    println!("route bench: 8 routes across a 120 m field (0.45 m clearance, 0.35 m minimum)");
    for n in sizes {
        let t = Instant::now();
        let map = field(n, &keep);
        let build = t.elapsed().as_secs_f64() * 1e3;
        let mut times = Vec::new();
        let mut waypoints = 0;
        for &(a, b) in &pairs {
            let t = Instant::now();
            let route = plan_route(&map, a, b, 0.45, 0.35);
            times.push(t.elapsed().as_secs_f64() * 1e3);
            waypoints += route.len();
        }
        times.sort_by(f64::total_cmp);
        println!(
            "{n:>5} polygons: map {build:7.1} ms, route median {:8.1} ms, max {:8.1} ms ({waypoints} waypoints)",
            times[times.len() / 2],
            times[times.len() - 1]
        );
    }
    wall_on_large_maps();
}

/// A 1 m x 20 m wall between (-8, 0.5) and (8, 0.5) on square maps of growing side: the
/// median time of `plan_route` and of `CostToGo::build` over 5 repetitions, and the route's
/// length (about 26.5 m round a wall end at every size).
fn wall_on_large_maps() {
    println!("route bench: round a 20 m wall, start and goal 16 m apart (0.45 m clearance)");
    let (a, b) = (Vec2::new(-8.0, 0.5), Vec2::new(8.0, 0.5));
    for side in [40.0, 1.0e4, 1.0e6] {
        let h = 0.5 * side;
        let wall = Shape::Rectangle {
            center: [0.0, 0.0],
            size: [1.0, 20.0],
            angle: 0.0,
        };
        let map = Map::new(
            Aabb {
                min: [-h, -h],
                max: [h, h],
            },
            vec![Obstacle::new(Some("wall".into()), wall).expect("a wall")],
        );
        let (mut routes, mut fields) = (Vec::new(), Vec::new());
        let mut length = 0.0;
        for _ in 0..5 {
            let t = Instant::now();
            let route = plan_route(&map, a, b, 0.45, 0.35);
            routes.push(t.elapsed().as_secs_f64() * 1e3);
            length = route
                .iter()
                .fold((a, 0.0), |(p, l), &q| (q, l + (q - p).norm()))
                .1;
            let t = Instant::now();
            let field = CostToGo::build(&map, b, 0.45, a);
            fields.push(t.elapsed().as_secs_f64() * 1e3);
            assert!(field.distance(a).is_finite(), "the field reaches the start");
        }
        routes.sort_by(f64::total_cmp);
        fields.sort_by(f64::total_cmp);
        println!(
            "{side:>9.0} m map: route {:7.2} ms ({length:.1} m), cost-to-go field {:7.2} ms",
            routes[2], fields[2]
        );
    }
}
