//! A uniform grid over agent positions for neighbour queries.
//!
//! Rebuilt from one snapshot each step; queries visit only nearby cells, so
//! perception and collision checks stay near-linear in the number of agents.

use crate::geometry::Vec2;

/// Points bucketed into square cells of side `cell` (m).
#[derive(Debug, Clone)]
pub struct SpatialGrid {
    cell: f64,
    // (cell x, cell y, point index), sorted so each cell is one contiguous run.
    entries: Vec<(i64, i64, usize)>,
    // (cell x, index of its first entry) per occupied column, so a query searches the
    // short column list once instead of all entries once per column.
    columns: Vec<(i64, usize)>,
    points: Vec<Vec2>,
}

impl SpatialGrid {
    /// Buckets `points` (indexed by their position in the iterator's `usize`).
    /// `cell` should be about the usual query radius.
    pub fn build(points: impl IntoIterator<Item = (usize, Vec2)>, cell: f64) -> Self {
        let cell = if cell.is_finite() && cell > 0.0 {
            cell
        } else {
            1.0
        };
        let mut entries = Vec::new();
        let mut pts = Vec::new();
        for (i, p) in points {
            if pts.len() <= i {
                pts.resize(i + 1, Vec2::new(f64::NAN, f64::NAN));
            }
            pts[i] = p;
            let (cx, cy) = Self::key(cell, p);
            entries.push((cx, cy, i));
        }
        entries.sort_unstable();
        let mut columns: Vec<(i64, usize)> = Vec::new();
        for (k, e) in entries.iter().enumerate() {
            if columns.last().is_none_or(|c| c.0 != e.0) {
                columns.push((e.0, k));
            }
        }
        Self {
            cell,
            entries,
            columns,
            points: pts,
        }
    }

    fn key(cell: f64, p: Vec2) -> (i64, i64) {
        ((p.x / cell).floor() as i64, (p.y / cell).floor() as i64)
    }

    /// Calls `f(index, distance)` for every point within `radius` of `center`
    /// (cell by cell; callers sort when order matters).
    pub fn for_each_within(&self, center: Vec2, radius: f64, mut f: impl FnMut(usize, f64)) {
        let (x0, y0) = Self::key(self.cell, center - Vec2::new(radius, radius));
        let (x1, y1) = Self::key(self.cell, center + Vec2::new(radius, radius));
        // A huge (or non-finite) radius would mean scanning a huge range of empty cells:
        // scan all points instead. i128 keeps the span exact for any cell keys.
        let span = (x1 as i128 - x0 as i128 + 1).saturating_mul(y1 as i128 - y0 as i128 + 1);
        // The square root only for points that can pass: a squared distance above this
        // cannot have a distance <= radius (the margin is far above rounding).
        let reject = radius * radius * (1.0 + 1e-12);
        let mut visit = |i: usize| {
            let d2 = (self.points[i] - center).norm_squared();
            if d2 <= reject {
                let d = d2.sqrt(); // = norm(), which is the root of norm_squared()
                if d <= radius {
                    f(i, d);
                }
            }
        };
        if !radius.is_finite() || span > self.entries.len() as i128 * 4 + 16 {
            for &(_, _, i) in &self.entries {
                visit(i);
            }
            return;
        }
        // Occupied columns x0..=x1 in order, each scanned from its first cell >= y0.
        let first = self.columns.partition_point(|c| c.0 < x0);
        for (k, &(cx, start)) in self.columns.iter().enumerate().skip(first) {
            if cx > x1 {
                break;
            }
            let end = self.columns.get(k + 1).map_or(self.entries.len(), |c| c.1);
            let column = &self.entries[start..end];
            let lo = column.partition_point(|e| e.1 < y0);
            for &(_, ey, i) in &column[lo..] {
                if ey > y1 {
                    break;
                }
                visit(i);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_brute_force() {
        let mut pts = Vec::new();
        let mut s = 12345u64;
        for _ in 0..500 {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let x = (s >> 11) as f64 / (1u64 << 53) as f64 * 40.0 - 20.0;
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let y = (s >> 11) as f64 / (1u64 << 53) as f64 * 40.0 - 20.0;
            pts.push(Vec2::new(x, y));
        }
        let grid = SpatialGrid::build(pts.iter().copied().enumerate(), 3.0);
        for (c, r) in [
            (Vec2::new(0.0, 0.0), 5.0),
            (Vec2::new(-19.0, 7.0), 2.5),
            (Vec2::new(3.0, 3.0), 500.0),
        ] {
            let mut got = Vec::new();
            grid.for_each_within(c, r, |i, _| got.push(i));
            got.sort();
            let want: Vec<usize> = (0..pts.len())
                .filter(|&i| (pts[i] - c).norm() <= r)
                .collect();
            assert_eq!(got, want);
        }
    }
}
