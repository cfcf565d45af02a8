//! Points added one at a time into square cells, for "which may lie within r of here"
//! while a crowd is being placed or checked (the per-step [`SpatialGrid`] is built from a
//! whole snapshot instead).
//!
//! [`SpatialGrid`]: super::SpatialGrid

use std::collections::HashMap;

use crate::geometry::Vec2;

/// Items at points, bucketed into square cells of side `cell` (m).
#[derive(Debug, Clone)]
pub struct Buckets<T> {
    cell: f64,
    cells: HashMap<(i64, i64), Vec<(Vec2, T)>>,
}

/// A query wider than this many cells a side reads every item instead.
const MAX_SPAN: i64 = 64;

impl<T: Copy> Buckets<T> {
    /// No items yet; cells of side `cell` (m; at least 1e-6).
    pub fn new(cell: f64) -> Self {
        Self {
            cell: if cell >= 1e-6 { cell } else { 1e-6 },
            cells: HashMap::new(),
        }
    }

    fn key(&self, x: f64, y: f64) -> (i64, i64) {
        (
            (x / self.cell).floor() as i64,
            (y / self.cell).floor() as i64,
        )
    }

    /// Adds `item` at `p`.
    pub fn insert(&mut self, p: Vec2, item: T) {
        let k = self.key(p.x, p.y);
        self.cells.entry(k).or_default().push((p, item));
    }

    /// Calls `f` with every item of the cells a disc of radius `r` around `p` touches:
    /// every item within `r`, and some beyond, in no particular order. A disc wider than
    /// a neighbourhood (or not finite) visits every item.
    pub fn near(&self, p: Vec2, r: f64, mut f: impl FnMut(Vec2, T)) {
        let (x0, y0) = self.key(p.x - r, p.y - r);
        let (x1, y1) = self.key(p.x + r, p.y + r);
        let finite = p.x.is_finite() && p.y.is_finite() && r.is_finite();
        if !finite || x1.saturating_sub(x0) > MAX_SPAN || y1.saturating_sub(y0) > MAX_SPAN {
            for v in self.cells.values() {
                v.iter().for_each(|&(q, t)| f(q, t));
            }
            return;
        }
        for x in x0..=x1 {
            for y in y0..=y1 {
                if let Some(v) = self.cells.get(&(x, y)) {
                    v.iter().for_each(|&(q, t)| f(q, t));
                }
            }
        }
    }
}
