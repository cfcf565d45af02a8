//! The static map: a rectangular boundary and obstacles.

use crate::geometry::{Aabb, BoxIndex, Collider, Shape, ShapeError, Vec2};

/// One static obstacle.
#[derive(Debug, Clone)]
pub struct Obstacle {
    /// Optional label from the scene file.
    pub name: Option<String>,
    collider: Collider,
}

impl Obstacle {
    /// An obstacle of `shape`, labelled `name`; fails when the shape is invalid.
    pub fn new(name: Option<String>, shape: Shape) -> Result<Self, ShapeError> {
        Ok(Self {
            name,
            collider: Collider::new(shape)?,
        })
    }
    /// The obstacle's shape.
    pub fn shape(&self) -> &Shape {
        self.collider.shape()
    }
    /// Signed distance from `p` to the obstacle (m, negative inside).
    pub fn signed_distance(&self, p: Vec2) -> f64 {
        self.collider.signed_distance(p)
    }
    /// The point of the obstacle's surface nearest to `p` (m).
    pub fn closest_point(&self, p: Vec2) -> Vec2 {
        self.collider.closest_point(p)
    }
    /// Distance from the segment `a`-`b` to the obstacle (0 when they touch).
    pub fn segment_distance(&self, a: Vec2, b: Vec2) -> f64 {
        self.collider.segment_distance(a, b)
    }
    /// True when the segment `a`-`b` touches the obstacle.
    pub fn blocks_segment(&self, a: Vec2, b: Vec2) -> bool {
        self.collider.blocks_segment(a, b)
    }
}

/// The static world every agent sees.
#[derive(Debug, Clone)]
pub struct Map {
    /// Agents must stay inside this rectangle.
    pub boundary: Aabb,
    /// Static obstacles, in scene-file order (collision events name them by index).
    obstacles: Vec<Obstacle>,
    /// Bounding-box index of `obstacles[..indexed]` (maps with many obstacles); the rest
    /// (added after construction) are tested one by one.
    index: Option<BoxIndex>,
    indexed: usize,
    /// Each obstacle's bounding box (padded for rounding): a lower bound on distances
    /// that spares most exact shape queries.
    boxes: Vec<Aabb>,
}

/// From this many obstacles on, queries go through the bounding-box index (below it a
/// plain scan is as fast); the answers are the same either way.
const INDEX_FROM: usize = 16;
/// First search radius of the indexed nearest-obstacle queries (m); it grows fourfold
/// until the nearest obstacle lies within it.
const FIRST_RADIUS: f64 = 1.0;

impl Map {
    /// A map of `boundary` and `obstacles`.
    pub fn new(boundary: Aabb, obstacles: Vec<Obstacle>) -> Self {
        let boxes: Vec<Aabb> = obstacles
            .iter()
            .map(|o| padded(o.shape().bounding_box()))
            .collect();
        let index = (obstacles.len() >= INDEX_FROM).then(|| BoxIndex::new(&boxes));
        let indexed = if index.is_some() { obstacles.len() } else { 0 };
        Self {
            boundary,
            obstacles,
            index,
            indexed,
            boxes,
        }
    }

    /// The obstacles, in scene-file order.
    pub fn obstacles(&self) -> &[Obstacle] {
        &self.obstacles
    }

    /// Adds an obstacle after the others (its index is the previous count).
    pub fn add_obstacle(&mut self, o: Obstacle) {
        self.boxes.push(padded(o.shape().bounding_box()));
        self.obstacles.push(o);
        // Re-index once the obstacles scanned one by one are many (and as many as half
        // the indexed ones): each obstacle is indexed O(log n) times over all additions.
        let tail = self.obstacles.len() - self.indexed;
        if tail >= INDEX_FROM && tail * 2 >= self.indexed {
            self.index = Some(BoxIndex::new(&self.boxes));
            self.indexed = self.obstacles.len();
        }
    }

    /// Calls `f` with the index of every obstacle whose bounding box overlaps `query`,
    /// and maybe of others (all of them on a map without an index), until `f` returns
    /// false.
    fn near(&self, query: &Aabb, f: impl FnMut(usize) -> bool) {
        self.indexed_then_rest(|index, g| index.overlapping(query, g), f);
    }

    /// [`Map::near`] for the obstacles within `r` of the segment `a`-`b`: the tree is
    /// searched along the segment, not over its bounding box (which for a long diagonal
    /// holds the whole map).
    fn near_segment(&self, a: Vec2, b: Vec2, r: f64, f: impl FnMut(usize) -> bool) {
        self.indexed_then_rest(
            |index, g| index.visit(|bx| segment_meets_box(a, b, bx, r), g),
            f,
        );
    }

    /// `query` over the index (when there is one), then every obstacle not in it, all
    /// through `f` until it returns false.
    fn indexed_then_rest(
        &self,
        query: impl FnOnce(&BoxIndex, &mut dyn FnMut(usize) -> bool),
        mut f: impl FnMut(usize) -> bool,
    ) {
        let mut go = true;
        if let Some(index) = &self.index {
            query(index, &mut |i| {
                go = f(i);
                go
            });
        }
        let mut rest = self.indexed..self.obstacles.len();
        while go && let Some(i) = rest.next() {
            go = f(i);
        }
    }

    /// Calls `f` with the index of every obstacle that may lie within `r` (m) of `p`
    /// (every one that does, and maybe others), in no particular order.
    pub fn obstacles_near(&self, p: Vec2, r: f64, mut f: impl FnMut(usize)) {
        self.near(&square(p, p, r.max(0.0)), |i| {
            f(i);
            true
        });
    }

    /// Calls `f` with the index of every obstacle that may lie within `r` (m) of the
    /// segment `a`-`b` (every one that does, and maybe others), in no particular order.
    pub fn obstacles_near_segment(&self, a: Vec2, b: Vec2, r: f64, mut f: impl FnMut(usize)) {
        self.near_segment(a, b, r.max(0.0), |i| {
            f(i);
            true
        });
    }

    /// Smallest signed distance from `p` to any obstacle (m) and which (the first in
    /// order on a tie); `+inf` without obstacles.
    pub fn obstacle_distance(&self, p: Vec2) -> (f64, Option<usize>) {
        let mut best = (f64::INFINITY, None);
        let consider = |best: &mut (f64, Option<usize>), i: usize| {
            // Outside its box, the box's distance bounds the obstacle's from below.
            let b = &self.boxes[i];
            if !b.contains(p) && box_point_beyond(b, p, best.0) {
                return;
            }
            let d = self.obstacles[i].signed_distance(p);
            if d < best.0 || (d == best.0 && best.1.is_some_and(|b| i < b)) {
                *best = (d, Some(i));
            }
        };
        if self.index.is_some() {
            // Every obstacle within r of p has its box within the square of half-side r,
            // so once the best found lies within r it is the nearest of all.
            let mut r = FIRST_RADIUS;
            while r <= self.extent() {
                self.near(&square(p, p, r), |i| {
                    consider(&mut best, i);
                    true
                });
                if best.0 <= r {
                    return best;
                }
                r *= 4.0;
            }
        }
        (0..self.obstacles.len()).for_each(|i| consider(&mut best, i));
        best
    }

    /// Distance from `p` to the boundary's edge, positive inside (m).
    pub fn boundary_clearance(&self, p: Vec2) -> f64 {
        self.boundary.inner_clearance(p)
    }

    /// True when `p` keeps at least `c` (m) from every obstacle and the boundary's edge:
    /// `route::clearance(map, p) >= c`, from the obstacles near `p` only.
    pub fn clear_of(&self, p: Vec2, c: f64) -> bool {
        if !(self.boundary_clearance(p) >= c) {
            return false;
        }
        // An obstacle nearer than c (or containing p) has its box within c of p.
        let mut clear = true;
        self.near(&square(p, p, c.max(0.0)), |i| {
            let b = &self.boxes[i];
            clear = (!b.contains(p) && !box_point_within(b, p, c))
                || self.obstacles[i].signed_distance(p) >= c;
            clear
        });
        clear
    }

    /// True when every point of segment `a`-`b` keeps at least `c` (m) from obstacles and
    /// the boundary's edge: `segment_clearance(a, b) >= c`, from the obstacles near it only.
    pub fn segment_clear_of(&self, a: Vec2, b: Vec2, c: f64) -> bool {
        if !(self.boundary_clearance(a).min(self.boundary_clearance(b)) >= c) {
            return false;
        }
        let seg = square(a, b, 0.0);
        let mut clear = true;
        self.near_segment(a, b, c.max(0.0), |i| {
            clear = box_distance(&self.boxes[i], &seg) >= c
                || self.obstacles[i].segment_distance(a, b) >= c;
            clear
        });
        clear
    }

    /// Smallest distance from any point of segment `a`-`b` to an obstacle or the boundary
    /// edge (m; <= 0 when it touches one).
    pub fn segment_clearance(&self, a: Vec2, b: Vec2) -> f64 {
        // The distance to the boundary's edge is concave along a segment: least at an end.
        let edge = self.boundary_clearance(a).min(self.boundary_clearance(b));
        let mut c = edge;
        let seg = square(a, b, 0.0);
        let consider = |c: &mut f64, i: usize| {
            if box_distance(&self.boxes[i], &seg) < *c {
                *c = c.min(self.obstacles[i].segment_distance(a, b));
            }
        };
        if self.index.is_none() || !edge.is_finite() {
            (0..self.obstacles.len()).for_each(|i| consider(&mut c, i));
            return c;
        }
        if edge <= 0.0 {
            return edge; // obstacle distances are >= 0: the edge decides
        }
        // Obstacles farther than the edge cannot lower the minimum; nearer ones have
        // boxes within r of the segment's box.
        let mut r = FIRST_RADIUS.min(edge);
        loop {
            self.near_segment(a, b, r, |i| {
                consider(&mut c, i);
                true
            });
            if c <= r || r >= edge {
                return c;
            }
            r = (4.0 * r).min(edge);
        }
    }

    /// True when no obstacle touches the segment `a`-`b`.
    pub fn line_of_sight(&self, a: Vec2, b: Vec2) -> bool {
        let seg = square(a, b, 0.0);
        let mut clear = true;
        self.near_segment(a, b, 0.0, |i| {
            clear =
                box_distance(&self.boxes[i], &seg) > 0.0 || !self.obstacles[i].blocks_segment(a, b);
            clear
        });
        clear
    }

    /// A distance beyond which every obstacle lies from any point of the boundary.
    fn extent(&self) -> f64 {
        let b = &self.boundary;
        4.0 * (b.width() + b.height()) + 1.0
    }
}

/// True when the segment `a`-`b` may come within `r` of box `b` (certainly when it
/// does): it meets the box grown by `r` (and a rounding margin), by slab clipping.
fn segment_meets_box(a: Vec2, b: Vec2, bx: &Aabb, r: f64) -> bool {
    let grown = padded(square(
        Vec2::new(bx.min[0], bx.min[1]),
        Vec2::new(bx.max[0], bx.max[1]),
        r,
    ));
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for k in 0..2 {
        let (p, d) = (a[k], b[k] - a[k]);
        let (lo, hi) = (grown.min[k], grown.max[k]);
        if d == 0.0 {
            if p < lo || p > hi {
                return false;
            }
        } else {
            let (mut e0, mut e1) = ((lo - p) / d, (hi - p) / d);
            if e0 > e1 {
                std::mem::swap(&mut e0, &mut e1);
            }
            t0 = t0.max(e0);
            t1 = t1.min(e1);
            if t0 > t1 {
                return false;
            }
        }
    }
    true
}

/// The box of `a` and `b`, grown by `r` on every side.
fn square(a: Vec2, b: Vec2, r: f64) -> Aabb {
    Aabb {
        min: [a.x.min(b.x) - r, a.y.min(b.y) - r],
        max: [a.x.max(b.x) + r, a.y.max(b.y) + r],
    }
}

/// Squared distance from `p` to box `b` (0 inside).
fn box_point_distance2(b: &Aabb, p: Vec2) -> f64 {
    let dx = (b.min[0] - p.x).max(p.x - b.max[0]).max(0.0);
    let dy = (b.min[1] - p.y).max(p.y - b.max[1]).max(0.0);
    dx * dx + dy * dy
}

/// True when `p` lies more than `d` (m) from box `b`. Squares, not roots, and a margin
/// that only ever answers "no" when in doubt: callers then run the exact query.
fn box_point_beyond(b: &Aabb, p: Vec2, d: f64) -> bool {
    d < 0.0 || box_point_distance2(b, p) > d * d * (1.0 + 1e-12) + 1e-300
}

/// True when `p` may lie less than `d` (m) from box `b` (certainly when it does).
fn box_point_within(b: &Aabb, p: Vec2, d: f64) -> bool {
    d > 0.0 && box_point_distance2(b, p) < d * d * (1.0 + 1e-12) + 1e-300
}

/// Distance between boxes `a` and `b` (0 when they overlap): at most the distance
/// between anything inside them.
fn box_distance(a: &Aabb, b: &Aabb) -> f64 {
    let dx = (a.min[0] - b.max[0]).max(b.min[0] - a.max[0]).max(0.0);
    let dy = (a.min[1] - b.max[1]).max(b.min[1] - a.max[1]).max(0.0);
    dx.hypot(dy)
}

/// `b` grown by a rounding margin, so that the box surely holds the shape.
fn padded(b: Aabb) -> Aabb {
    let m = 1e-9
        * (1.0
            + b.min[0]
                .abs()
                .max(b.min[1].abs())
                .max(b.max[0].abs())
                .max(b.max[1].abs()));
    Aabb {
        min: [b.min[0] - m, b.min[1] - m],
        max: [b.max[0] + m, b.max[1] + m],
    }
}

#[cfg(test)]
mod tests;
