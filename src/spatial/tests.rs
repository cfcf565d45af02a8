//! Unit tests of `spatial`.

use super::*;

fn uniform(n: usize, seed: u64, half_width: f64) -> Vec<Vec2> {
    let mut s = seed;
    let mut next = || {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((s >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0) * half_width
    };
    (0..n).map(|_| Vec2::new(next(), next())).collect()
}

fn assert_matches_brute_force(pts: &[Vec2], cell: f64, queries: &[(Vec2, f64)]) {
    // Square cells, and columns wider than rows as the simulation builds them.
    for width in [cell, 8.0 * cell] {
        assert_grid_matches_brute_force(pts, cell, width, queries);
    }
}

fn assert_grid_matches_brute_force(pts: &[Vec2], cell: f64, width: f64, queries: &[(Vec2, f64)]) {
    let grid = SpatialGrid::build(pts.iter().copied().enumerate(), cell, width);
    for &(c, r) in queries {
        let mut got = Vec::new();
        grid.for_each_within(c, r, |i, d| {
            assert_eq!(d, (pts[i] - c).norm());
            got.push(i);
        });
        got.sort();
        let want: Vec<usize> = (0..pts.len())
            .filter(|&i| (pts[i] - c).norm() <= r)
            .collect();
        assert_eq!(got, want, "query at {c:?} radius {r}");
        let mut got_sq = Vec::new();
        grid.for_each_within_sq(c, r, |i, d2| {
            assert_eq!(d2, (pts[i] - c).norm_squared());
            got_sq.push(i);
        });
        // The gathering finds the same, in the same order, less the one it skips
        // (appended to what the buffer held).
        for skip in [0, pts.len() / 2] {
            let mut gathered = vec![(7, usize::MAX)];
            grid.gather_within_sq(c, r, skip, &mut gathered);
            let want: Vec<(u64, usize)> = std::iter::once((7, usize::MAX))
                .chain(
                    got_sq
                        .iter()
                        .filter(|&&i| i != skip)
                        .map(|&i| ((pts[i] - c).norm_squared().to_bits(), i)),
                )
                .collect();
            assert_eq!(
                gathered, want,
                "gathered at {c:?} radius {r} skipping {skip}"
            );
        }
        got_sq.sort();
        let want_sq: Vec<usize> = (0..pts.len())
            .filter(|&i| (pts[i] - c).norm_squared() <= r * r)
            .collect();
        assert_eq!(got_sq, want_sq, "squared query at {c:?} radius {r}");
    }
}

#[test]
fn matches_brute_force() {
    let pts = uniform(500, 12345, 20.0);
    let queries = [
        (Vec2::new(0.0, 0.0), 5.0),
        (Vec2::new(-19.0, 7.0), 2.5),
        (Vec2::new(3.0, 3.0), 500.0),
        (Vec2::new(60.0, -70.0), 3.0),   // outside the points' box
        (Vec2::new(60.0, -70.0), 100.0), // from outside, reaching in
        (Vec2::new(1.0, 1.0), f64::INFINITY),
        (Vec2::new(1.0, 1.0), 0.0),
    ];
    assert_matches_brute_force(&pts, 3.0, &queries);
    // Points on cell borders, and queries whose box edges fall on them.
    let lattice: Vec<Vec2> = (-5..=5)
        .flat_map(|i| (-5..=5).map(move |j| Vec2::new(3.0 * i as f64, 3.0 * j as f64)))
        .collect();
    assert_matches_brute_force(
        &lattice,
        3.0,
        &[(Vec2::new(0.0, 0.0), 3.0), (Vec2::new(3.0, -6.0), 6.0)],
    );
    assert_matches_brute_force(&[], 3.0, &[(Vec2::new(0.0, 0.0), 10.0)]);
}

#[test]
fn the_row_table_visits_what_the_column_search_visits() {
    // Same entries in the same order (callers' results depend on the order), with the
    // table and with the per-column search it replaces; queries inside, on and beyond
    // the points' box.
    let pts = uniform(300, 99, 15.0);
    for width in [2.0, 16.0] {
        let with_table = SpatialGrid::build(pts.iter().copied().enumerate(), 2.0, width);
        assert!(with_table.rows.is_some());
        let without = SpatialGrid {
            rows: None,
            ..with_table.clone()
        };
        let visits = |g: &SpatialGrid, c: Vec2, r: f64| {
            let mut seen = Vec::new();
            g.for_each_within_sq(c, r, |i, d2| seen.push((i, d2.to_bits())));
            seen
        };
        let centres = uniform(40, 5, 25.0);
        for (q, &c) in centres.iter().enumerate() {
            for r in [0.0, 0.7, 2.0, 4.5, 11.0, 60.0] {
                let got = visits(&with_table, c, r);
                assert_eq!(got, visits(&without, c, r), "query {q} at {c:?} radius {r}");
            }
        }
    }
}

#[test]
fn widely_spread_points_share_wider_columns() {
    // Two crowds a million cells apart: more columns than the table keeps, so columns
    // widen; the answers must not change.
    let mut pts = uniform(200, 7, 10.0);
    pts.extend(
        uniform(200, 8, 10.0)
            .iter()
            .map(|p| p + Vec2::new(3e6, -2e6)),
    );
    let grid = SpatialGrid::build(pts.iter().copied().enumerate(), 3.0, 3.0);
    assert!(grid.column_width > 3.0);
    assert!(grid.column_start.len() <= max_columns(pts.len()) + 1);
    assert_matches_brute_force(
        &pts,
        3.0,
        &[
            (Vec2::new(0.0, 0.0), 4.0),
            (Vec2::new(3e6 + 2.0, -2e6), 6.0),
            (Vec2::new(1.5e6, -1e6), 2e6),
        ],
    );
}

#[test]
fn far_out_points_and_huge_radii_stay_correct() {
    // Keys saturate near the i64 limits: no overflow, and the same answers.
    let pts = [
        Vec2::new(0.0, 0.0),
        Vec2::new(1e300, 1.0),
        Vec2::new(-1e300, -1e300),
        Vec2::new(1e19, 1e19),
        Vec2::new(1e19 + 4096.0, 1e19),
        Vec2::new(f64::MAX, -f64::MAX),
    ];
    let queries = [
        (Vec2::new(0.0, 0.0), 1e21),
        (Vec2::new(0.0, 0.0), 1e300),
        (Vec2::new(0.0, 0.0), f64::MAX),
        (Vec2::new(1e19, 1e19), 5000.0),
        (Vec2::new(-1e300, 0.0), 3.0),
        (Vec2::new(5.0, -3.0), 10.0),
    ];
    assert_matches_brute_force(&pts, 3.0, &queries);
    assert_matches_brute_force(&pts[..2], 200.0, &queries);
    assert_matches_brute_force(&pts[3..5], 3.0, &queries);
    // All in the last row key: a row table one row high at the top of the keys.
    assert_matches_brute_force(
        &[Vec2::new(0.0, 1e300), Vec2::new(1.0, 1e300)],
        3.0,
        &[
            (Vec2::new(0.0, 1e300), 5.0),
            (Vec2::new(0.0, 0.0), f64::MAX),
        ],
    );
}

#[test]
fn floor_key_is_floor() {
    for v in [
        -2.5,
        -2.0,
        -1e-300,
        -0.0,
        0.0,
        0.5,
        1.0,
        7.999999,
        1e15 + 0.5,
        -1e15 - 0.5,
    ] {
        assert_eq!(floor_key(v), v.floor() as i64, "{v}");
    }
}
