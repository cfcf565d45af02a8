//! A uniform grid over agent positions for neighbour queries.
//!
//! Rebuilt from one snapshot each step; queries visit only nearby cells, so
//! perception and collision checks stay near-linear in the number of agents.

use crate::geometry::Vec2;

mod buckets;
pub use buckets::Buckets;

/// Points bucketed into cells: columns of width `column_width` (m), each sorted into rows
/// of height `cell` (m), so that a query reads its columns' starts from a table and its
/// rows' bounds from a second one (or, when the points spread over too many cells for
/// that, finds its first row with one short search per column).
#[derive(Debug, Clone)]
pub struct SpatialGrid {
    cell: f64,
    /// As asked, or wider when the points spread over more than [`max_columns`] columns.
    column_width: f64,
    /// Key of the first column.
    x_min: i64,
    /// `column_start[k]..column_start[k + 1]` are the entries of column `x_min + k`.
    column_start: Vec<u32>,
    /// Sorted by (column, row, index); the point is kept beside its keys so that a scan
    /// reads one array.
    entries: Vec<Entry>,
    /// Where each column's rows start, when the points' box has few enough cells: a
    /// query then reads its rows' bounds instead of searching each column for them.
    rows: Option<RowTable>,
}

/// `start[k * (count + 1) + r]` is the first entry of column `k` whose row is at least
/// `first + r` (for `r` in `0..=count`, so the last is the column's end).
#[derive(Debug, Clone)]
struct RowTable {
    first: i64,
    count: usize,
    start: Vec<u32>,
}

impl RowTable {
    /// The table for `entries` sorted by (column, row), if it has at most `max_cells`
    /// slots.
    fn build(entries: &[Entry], column_start: &[u32], max_cells: usize) -> Option<Self> {
        let (lo, hi) = entries.iter().fold((i64::MAX, i64::MIN), |(l, h), e| {
            (l.min(e.row), h.max(e.row))
        });
        let count = usize::try_from(hi.checked_sub(lo)?).ok()?.checked_add(1)?;
        let columns = column_start.len() - 1;
        if (count + 1).checked_mul(columns)? > max_cells {
            return None;
        }
        let mut start = Vec::with_capacity((count + 1) * columns);
        for k in 0..columns {
            let (mut e, end) = (column_start[k] as usize, column_start[k + 1] as usize);
            for r in 0..=count {
                // `row - lo` cannot overflow (`hi - lo` did not); `lo + r` could.
                while e < end && ((entries[e].row - lo) as usize) < r {
                    e += 1;
                }
                start.push(e as u32);
            }
        }
        Some(Self {
            first: lo,
            count,
            start,
        })
    }

    /// The entries of column `k` with rows in `y0..=y1`.
    #[inline(always)]
    fn span(&self, k: usize, y0: i64, y1: i64) -> std::ops::Range<usize> {
        // Rows from the first at least `y0` to the last at most `y1` (not `y1 + 1`, which
        // saturates at the top of the keys).
        let count = self.count as i64;
        let first = y0.saturating_sub(self.first).clamp(0, count) as usize;
        let end = (y1.saturating_sub(self.first).clamp(-1, count - 1) + 1) as usize;
        let base = k * (self.count + 1);
        let (from, to) = (self.start[base + first], self.start[base + end]);
        from as usize..(to as usize).max(from as usize)
    }
}

#[derive(Debug, Clone, Copy)]
struct Entry {
    row: i64,
    index: usize,
    point: Vec2,
}

/// The most columns a grid of `n` points keeps (the table is rebuilt every step).
fn max_columns(n: usize) -> usize {
    4 * n + 64
}

/// `floor(v)` as an integer key (saturating, as `as` casts are). `f64::floor` is a libm
/// call on baseline x86-64, and keys are taken for every point and query each step.
fn floor_key(v: f64) -> i64 {
    let t = v as i64;
    if (t as f64) > v {
        t.saturating_sub(1)
    } else {
        t
    }
}

impl SpatialGrid {
    /// Buckets `points` (each with the index that queries report) into columns of
    /// `column_width` (m) and rows of `cell` (m); widths that are not positive and finite
    /// count as 1 m. Each column a query touches costs a lookup, each point in them a
    /// test: where points are sparse, wide columns keep queries cheap, and short rows keep
    /// the points tested close to those inside.
    pub fn build(
        points: impl IntoIterator<Item = (usize, Vec2)>,
        cell: f64,
        column_width: f64,
    ) -> Self {
        let usable = |w: f64| if w.is_finite() && w > 0.0 { w } else { 1.0 };
        let (cell, mut column_width) = (usable(cell), usable(column_width));
        let mut entries: Vec<Entry> = points
            .into_iter()
            .map(|(index, point)| Entry {
                row: floor_key(point.y / cell),
                index,
                point,
            })
            .collect();
        let (lo, hi) = entries
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), e| {
                (l.min(e.point.x), h.max(e.point.x))
            });
        let n = entries.len();
        if !(hi - lo).is_finite() {
            column_width = f64::INFINITY; // no points, or spread beyond f64: one column
        } else if (hi - lo) / column_width >= (max_columns(n) - 2) as f64 {
            column_width = (hi - lo) / (max_columns(n) - 2) as f64;
        }
        // Keys saturate for far-out points (`as` casts do), so differences of keys
        // saturate too.
        let key = |x: f64, width: f64| {
            if width.is_finite() {
                floor_key(x / width)
            } else {
                0
            }
        };
        let key_span = |width: f64| key(hi, width).saturating_sub(key(lo, width)) as u64;
        if n > 0 && key_span(column_width) >= max_columns(n) as u64 {
            // Rounding of keys near the i64 limits: one column, still correct.
            column_width = f64::INFINITY;
        }
        let column = |x: f64| key(x, column_width);
        let x_min = if n == 0 { 0 } else { column(lo) };
        let span = if n == 0 {
            0
        } else {
            key_span(column_width) as usize + 1
        };
        // Counting sort into columns, then each (short) column by row and index.
        let mut column_start = vec![0u32; span + 1];
        // Clamped only for non-finite points, which no query can reach anyway.
        let slot = |e: &Entry| {
            (column(e.point.x).saturating_sub(x_min)).clamp(0, span as i64 - 1) as usize
        };
        for e in &entries {
            column_start[slot(e) + 1] += 1;
        }
        for k in 0..span {
            column_start[k + 1] += column_start[k];
        }
        let mut next = column_start.clone();
        let mut sorted = entries.clone();
        for e in &entries {
            let k = slot(e);
            sorted[next[k] as usize] = *e;
            next[k] += 1;
        }
        entries = sorted;
        for k in 0..span {
            let run = &mut entries[column_start[k] as usize..column_start[k + 1] as usize];
            run.sort_unstable_by_key(|e| (e.row, e.index));
        }
        let rows = RowTable::build(&entries, &column_start, 8 * n + 64);
        Self {
            cell,
            column_width,
            x_min,
            column_start,
            entries,
            rows,
        }
    }

    /// Calls `f(index, distance)` for every point within `radius` of `center`
    /// (cell by cell; callers sort when order matters).
    pub fn for_each_within(&self, center: Vec2, radius: f64, mut f: impl FnMut(usize, f64)) {
        // The square root only for points that can pass: a squared distance above this
        // cannot have a distance <= radius (the margin is far above rounding).
        let reject = radius * radius * (1.0 + 1e-12);
        self.scan(center, radius, |e| {
            let d2 = (e.point - center).norm_squared();
            if d2 <= reject {
                let d = d2.sqrt(); // = norm(), which is the root of norm_squared()
                if d <= radius {
                    f(e.index, d);
                }
            }
        });
    }

    /// Calls `f(index, squared distance)` for every point whose squared distance from
    /// `center` is at most `radius * radius`: the same points as [`Self::for_each_within`]
    /// but for rounding at the rim, without a square root per point (k-nearest searches
    /// rank by squared distance, as RVO2's does).
    pub fn for_each_within_sq(&self, center: Vec2, radius: f64, mut f: impl FnMut(usize, f64)) {
        let r2 = radius * radius;
        self.scan(center, radius, |e| {
            let d2 = (e.point - center).norm_squared();
            if d2 <= r2 {
                f(e.index, d2);
            }
        });
    }

    /// Appends `(squared distance bits, index)` for every point except `skip` whose
    /// squared distance from `center` is at most `radius * radius` (the points of
    /// [`Self::for_each_within_sq`], in its order). Without a branch per point: whether
    /// one passes is a coin toss in a crowd, and mispredicted branches cost more there
    /// than the writes of the points that do not.
    pub fn gather_within_sq(
        &self,
        center: Vec2,
        radius: f64,
        skip: usize,
        out: &mut Vec<(u64, usize)>,
    ) {
        let r2 = radius * radius;
        self.runs(center, radius, |run| {
            if run.is_empty() {
                return; // most, where agents are sparse
            }
            let mut len = out.len();
            out.resize(len + run.len(), (0, 0));
            for e in run {
                let d2 = (e.point - center).norm_squared();
                // Non-negative floats order as their bit patterns: an integer key.
                out[len] = (d2.to_bits(), e.index);
                len += usize::from((d2 <= r2) & (e.index != skip));
            }
            out.truncate(len);
        });
    }

    /// Visits every entry in the cells that a disc of `radius` about `center` touches
    /// (a superset of the points within it).
    #[inline(always)]
    fn scan(&self, center: Vec2, radius: f64, mut visit: impl FnMut(&Entry)) {
        self.runs(center, radius, |run| run.iter().for_each(&mut visit));
    }

    /// Calls `f` with runs of entries that together are every entry in the cells that a
    /// disc of `radius` about `center` touches, in (column, row, index) order.
    #[inline(always)]
    fn runs(&self, center: Vec2, radius: f64, mut f: impl FnMut(&[Entry])) {
        if !radius.is_finite() {
            f(&self.entries);
            return;
        }
        // The box is padded so that rounding in `center - radius` cannot drop a cell.
        let pad = radius * (1.0 + 1e-9) + 1e-9;
        let column = |x: f64| {
            if self.column_width.is_finite() {
                floor_key(x / self.column_width).saturating_sub(self.x_min)
            } else {
                0
            }
        };
        let span = self.column_start.len() as i64 - 1;
        let first = column(center.x - pad).max(0);
        let last = column(center.x + pad).min(span - 1);
        let (y0, y1) = (
            floor_key((center.y - pad) / self.cell),
            floor_key((center.y + pad) / self.cell),
        );
        for k in first..=last {
            let k = k as usize;
            if let Some(rows) = &self.rows {
                f(&self.entries[rows.span(k, y0, y1)]);
            } else {
                let run =
                    &self.entries[self.column_start[k] as usize..self.column_start[k + 1] as usize];
                let from = run.partition_point(|e| e.row < y0);
                let to = from + run[from..].iter().take_while(|e| e.row <= y1).count();
                f(&run[from..to]);
            }
        }
    }
}

#[cfg(test)]
mod tests;
