//! Shortest routes around static obstacles (agents ignored): grid A* on the map
//! inflated by a clearance, then shortened by line-of-sight string pulling.
//!
//! Used by agents that need a global reference path (blind agents, preferred
//! velocities of ORCA agents) in maps where the straight line to the goal runs
//! through walls.

use std::cmp::Ordering;
use std::collections::BinaryHeap;

use crate::geometry::{Aabb, Vec2};
use crate::map::Map;

/// Longest grid side (cells); coarser cells are used on larger maps.
const MAX_CELLS_PER_SIDE: f64 = 400.0;
/// Finest grid cell (m).
const MIN_CELL: f64 = 0.05;

/// Smallest distance from `p` to any obstacle or the boundary edge (m).
pub fn clearance(map: &Map, p: Vec2) -> f64 {
    map.obstacle_distance(p).0.min(map.boundary_clearance(p))
}

/// True when every point of segment `a`-`b` keeps at least `c` from obstacles and boundary
/// (exact: segment-to-shape distances).
pub fn segment_is_clear(map: &Map, a: Vec2, b: Vec2, c: f64) -> bool {
    map.segment_clear_of(a, b, c)
}

#[derive(Copy, Clone, PartialEq)]
struct Open {
    f: f64,
    g: f64,
    cell: usize,
}
impl Eq for Open {}
impl Ord for Open {
    fn cmp(&self, o: &Self) -> Ordering {
        // Min-heap on f, then larger g (deeper), then lower cell index: fully deterministic.
        o.f.total_cmp(&self.f)
            .then(self.g.total_cmp(&o.g))
            .then(o.cell.cmp(&self.cell))
    }
}
impl PartialOrd for Open {
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        Some(self.cmp(o))
    }
}

/// A value per grid cell, computed the first time a search asks for it.
struct Memo<T>(Vec<std::cell::Cell<Option<T>>>);

impl<T: Copy> Memo<T> {
    fn new(cells: usize) -> Self {
        Self(vec![std::cell::Cell::new(None); cells])
    }
    fn get(&self, i: usize, compute: impl FnOnce() -> T) -> T {
        self.0[i].get().unwrap_or_else(|| {
            let v = compute();
            self.0[i].set(Some(v));
            v
        })
    }
}

/// A uniform grid of square cells over a rectangle (cell indices row-major).
#[derive(Debug, Clone)]
struct Grid {
    domain: Aabb,
    cell: f64,
    nx: usize,
    ny: usize,
}

impl Grid {
    fn new(domain: Aabb, cell: f64) -> Self {
        Self {
            domain,
            cell,
            nx: (domain.width() / cell).ceil().max(1.0) as usize,
            ny: (domain.height() / cell).ceil().max(1.0) as usize,
        }
    }
    /// The grid over the whole map: cells as fine as `MIN_CELL`, at most
    /// `MAX_CELLS_PER_SIDE` a side.
    fn whole_map(map: &Map) -> Self {
        let b = map.boundary;
        Self::new(
            b,
            (b.width().max(b.height()) / MAX_CELLS_PER_SIDE).max(MIN_CELL),
        )
    }
    /// Dijkstra from `source`, at path length `d0` (m), through the cells `passable`
    /// allows: `settle(cell, length)` sees each cell as its length becomes final and ends
    /// the search by returning true. Returns the lengths found (infinite where not reached).
    fn dijkstra(
        &self,
        source: usize,
        d0: f64,
        passable: &dyn Fn(usize) -> bool,
        mut settle: impl FnMut(usize, f64) -> bool,
    ) -> Vec<f64> {
        let mut dist = vec![f64::INFINITY; self.len()];
        dist[source] = d0;
        let mut heap = BinaryHeap::new();
        heap.push(Open {
            f: d0,
            g: 0.0,
            cell: source,
        });
        while let Some(Open { f: du, cell: u, .. }) = heap.pop() {
            if du > dist[u] {
                continue;
            }
            if settle(u, du) {
                break;
            }
            for (v, step) in self.neighbours(u, Some(passable)) {
                if du + step < dist[v] {
                    dist[v] = du + step;
                    heap.push(Open {
                        f: dist[v],
                        g: 0.0,
                        cell: v,
                    });
                }
            }
        }
        dist
    }
    fn len(&self) -> usize {
        self.nx * self.ny
    }
    fn center(&self, i: usize) -> Vec2 {
        Vec2::new(
            self.domain.min[0] + ((i % self.nx) as f64 + 0.5) * self.cell,
            self.domain.min[1] + ((i / self.nx) as f64 + 0.5) * self.cell,
        )
    }
    fn index(&self, p: Vec2) -> usize {
        let ix = (((p.x - self.domain.min[0]) / self.cell).floor() as isize)
            .clamp(0, self.nx as isize - 1);
        let iy = (((p.y - self.domain.min[1]) / self.cell).floor() as isize)
            .clamp(0, self.ny as isize - 1);
        iy as usize * self.nx + ix as usize
    }
    /// The 8-connected neighbours of `u` inside the grid with their step lengths (m);
    /// with `passable`, only passable ones, and diagonals only between passable sides.
    fn neighbours<'a>(
        &'a self,
        u: usize,
        passable: Option<&'a dyn Fn(usize) -> bool>,
    ) -> impl Iterator<Item = (usize, f64)> + 'a {
        let (ux, uy) = ((u % self.nx) as isize, (u / self.nx) as isize);
        NEIGHBOURS.iter().filter_map(move |&(dx, dy)| {
            let (vx, vy) = (ux + dx, uy + dy);
            if vx < 0 || vy < 0 || vx >= self.nx as isize || vy >= self.ny as isize {
                return None;
            }
            let at = |x: isize, y: isize| y as usize * self.nx + x as usize;
            let v = at(vx, vy);
            if let Some(ok) = passable
                && (!ok(v) || (dx != 0 && dy != 0 && (!ok(at(vx, uy)) || !ok(at(ux, vy)))))
            {
                return None;
            }
            let diagonal = dx != 0 && dy != 0;
            Some((
                v,
                if diagonal {
                    std::f64::consts::SQRT_2
                } else {
                    1.0
                } * self.cell,
            ))
        })
    }
}

/// A route from `start` to `goal` keeping `clearance` (m) from obstacles where possible:
/// the waypoints after `start`, ending with `goal`. Falls back to smaller clearances
/// (down to `min_clearance`), then to the straight line.
pub fn plan_route(
    map: &Map,
    start: Vec2,
    goal: Vec2,
    clearance: f64,
    min_clearance: f64,
) -> Vec<Vec2> {
    if segment_is_clear(map, start, goal, min_clearance) {
        return vec![goal];
    }
    // First a grid over the neighbourhood of start and goal (fine cells even on huge
    // maps), then over the whole map.
    let b = map.boundary;
    let span = (goal - start).norm();
    let pad = (0.5 * span).max(5.0);
    let local = Aabb {
        min: [
            (start.x.min(goal.x) - pad).max(b.min[0]),
            (start.y.min(goal.y) - pad).max(b.min[1]),
        ],
        max: [
            (start.x.max(goal.x) + pad).min(b.max[0]),
            (start.y.max(goal.y) + pad).min(b.max[1]),
        ],
    };
    for domain in [local, b] {
        let cell = (domain.width().max(domain.height()) / MAX_CELLS_PER_SIDE).max(MIN_CELL);
        let mut c = clearance;
        loop {
            if let Some(path) = grid_route(map, &domain, start, goal, c, cell) {
                return path;
            }
            if c <= min_clearance {
                break;
            }
            c = (c - 0.5 * (clearance - min_clearance).max(0.05)).max(min_clearance);
        }
        if domain == b {
            break;
        }
    }
    vec![goal]
}

/// A route on which a body of radius `clearance` (m) gets from `start` to `goal` without
/// touching anything, or `None` when there is none: the straight line, else a search over
/// the whole map's grid (start and goal count as reachable even where they sit closer to a
/// wall). The waypoints after `start`, ending with `goal`. Unlike [`plan_route`] it does
/// not fall back to a smaller clearance or the straight line. The grid has at most
/// `MAX_CELLS_PER_SIDE` cells a side, so on large maps a gap much narrower than a cell may
/// be missed.
pub fn route_keeping(map: &Map, start: Vec2, goal: Vec2, clearance: f64) -> Option<Vec<Vec2>> {
    if segment_is_clear(map, start, goal, clearance) {
        return Some(vec![goal]);
    }
    let grid = Grid::whole_map(map);
    grid_route(map, &grid.domain, start, goal, clearance, grid.cell)
}

fn grid_route(
    map: &Map,
    b: &Aabb,
    start: Vec2,
    goal: Vec2,
    c: f64,
    cell: f64,
) -> Option<Vec<Vec2>> {
    let grid = Grid::new(*b, cell);
    let center = |i: usize| grid.center(i);
    let index = |p: Vec2| grid.index(p);
    // Each cell's clearance capped at `c`, found as the search reaches it: A* looks at a
    // fraction of the grid, and clearances are the search's main cost. Capped, most cells
    // need only "is anything within c" (no exact distance).
    let capped = Memo::new(grid.len());
    let cap = |i: usize| {
        capped.get(i, || {
            let p = center(i);
            if map.clear_of(p, c) {
                c
            } else {
                clearance(map, p)
            }
        })
    };
    let is_free = |i: usize| cap(i) >= c;
    // Cells whose centre keeps c plus half a diagonal: the segment between two such
    // neighbours keeps c (every point of it lies within half a diagonal of one end, and
    // clearance changes no faster than distance), so it needs no exact test.
    let margin = c + 0.5 * std::f64::consts::SQRT_2 * cell;
    let wide_cells = Memo::new(grid.len());
    let wide = |i: usize| wide_cells.get(i, || map.clear_of(center(i), margin));
    let coarse = cell > 0.5 * c;
    let (s, g) = (index(start), index(goal));
    if s == g {
        return Some(vec![goal]);
    }
    // The start and goal cells may sit closer to a wall than `c`: connect them anyway.
    let passable = |i: usize| i == s || i == g || is_free(i);
    let h = |i: usize| {
        let d = center(i) - center(g);
        let (dx, dy) = (d.x.abs(), d.y.abs());
        dx.max(dy) + (std::f64::consts::SQRT_2 - 1.0) * dx.min(dy)
    };
    let mut dist = vec![f64::INFINITY; grid.len()];
    let mut parent = vec![usize::MAX; grid.len()];
    let mut heap = BinaryHeap::new();
    dist[s] = 0.0;
    heap.push(Open {
        f: h(s),
        g: 0.0,
        cell: s,
    });
    while let Some(Open { g: gc, cell: u, .. }) = heap.pop() {
        if u == g {
            break;
        }
        if gc > dist[u] {
            continue;
        }
        for (v, step) in grid.neighbours(u, Some(&passable)) {
            // On coarse grids a thin wall can sit between two free cell centres.
            if coarse
                && !(wide(u) && wide(v))
                && !segment_is_clear(map, center(u), center(v), c.min(cap(u)).min(cap(v)))
            {
                continue;
            }
            let nd = gc + step;
            if nd < dist[v] {
                dist[v] = nd;
                parent[v] = u;
                heap.push(Open {
                    f: nd + h(v),
                    g: nd,
                    cell: v,
                });
            }
        }
    }
    if !dist[g].is_finite() {
        return None;
    }
    let mut cells = vec![g];
    while *cells.last()? != s {
        cells.push(parent[*cells.last()?]);
    }
    cells.reverse();
    let mut pts: Vec<Vec2> = cells.iter().map(|&i| center(i)).collect();
    pts[0] = start;
    *pts.last_mut()? = goal;
    // String pulling: from each kept point jump to the farthest point still in clear view.
    let check =
        |a: Vec2, bpt: Vec2| segment_is_clear(map, a, bpt, c.min(clearance_at(map, a, bpt)));
    let mut out = Vec::new();
    let mut k = 0;
    while k + 1 < pts.len() {
        let mut far = k + 1;
        for j in (k + 2..pts.len()).rev() {
            if check(pts[k], pts[j]) {
                far = j;
                break;
            }
        }
        out.push(pts[far]);
        k = far;
    }
    Some(out)
}

/// The nearest point, by path length, that a body of radius `clearance` (m) can drive to
/// from `start` and where `accept` holds: a Dijkstra search over the whole map's grid
/// through cells that keep `clearance` from obstacles and the boundary and that `blocked`
/// does not rule out (the start cell is always passable), at most `max_distance` (m)
/// long. Returns the cell centre and the path length, or `None`.
pub fn nearest_spot(
    map: &Map,
    start: Vec2,
    clearance: f64,
    max_distance: f64,
    blocked: &dyn Fn(Vec2) -> bool,
    accept: &dyn Fn(Vec2) -> bool,
) -> Option<(Vec2, f64)> {
    if accept(start) {
        return Some((start, 0.0));
    }
    let grid = Grid::whole_map(map);
    let s = grid.index(start);
    let known = Memo::new(grid.len());
    let passable = |i: usize| {
        known.get(i, || {
            let p = grid.center(i);
            i == s || (map.clear_of(p, clearance) && !blocked(p))
        })
    };
    let mut found = None;
    grid.dijkstra(s, 0.0, &passable, |u, du| {
        if du > max_distance {
            return true;
        }
        if u != s && accept(grid.center(u)) {
            found = Some((grid.center(u), du));
            return true;
        }
        false
    });
    found
}

// Start and goal may be closer to a wall than the wanted clearance; accept segments
// that touch them no worse than their own clearance.
fn clearance_at(map: &Map, a: Vec2, b: Vec2) -> f64 {
    clearance(map, a).min(clearance(map, b))
}

#[cfg(test)]
mod tests;

/// Path length to one goal from every cell of a grid (Dijkstra over cells that keep a
/// clearance), for steering toward goals hidden behind walls.
#[derive(Debug, Clone)]
pub struct CostToGo {
    grid: Grid,
    dist: Vec<f64>,
    goal: Vec2,
}

impl CostToGo {
    /// Builds the field of `goal` over the whole map, through cells at least `clearance`
    /// from obstacles and the boundary.
    pub fn build(map: &Map, goal: Vec2, clearance: f64) -> Self {
        let grid = Grid::whole_map(map);
        let free: Vec<bool> = (0..grid.len())
            .map(|i| map.clear_of(grid.center(i), clearance))
            .collect();
        let g = grid.index(goal);
        let dist = grid.dijkstra(g, (grid.center(g) - goal).norm(), &|i| free[i], |_, _| {
            false
        });
        Self { grid, dist, goal }
    }

    /// Path length from the cell of `p` to the goal (m); infinite when no way leads there.
    pub fn distance(&self, p: Vec2) -> f64 {
        self.dist[self.grid.index(p)]
    }

    /// The goal the distances lead to (m).
    pub fn goal(&self) -> Vec2 {
        self.goal
    }

    /// A stand-in goal for an agent at `p`: the goal itself when in clear view, else a
    /// point in the direction of the farthest route point in view, as far away as the
    /// route is long (so a quadratic goal cost pulls as hard as toward the real goal).
    pub fn steer(&self, map: &Map, p: Vec2, min_clearance: f64) -> Vec2 {
        if segment_is_clear(map, p, self.goal, min_clearance) {
            return self.goal;
        }
        let grid = &self.grid;
        // Start from the best reachable cell around p (p may sit closer to a wall).
        let mut u = grid.index(p);
        if !self.dist[u].is_finite() {
            let (ux, uy) = ((u % grid.nx) as isize, (u / grid.nx) as isize);
            let mut best = (f64::INFINITY, u);
            for dy in -3..=3 {
                for dx in -3..=3 {
                    let (x, y) = (ux + dx, uy + dy);
                    if x >= 0 && y >= 0 && x < grid.nx as isize && y < grid.ny as isize {
                        let v = y as usize * grid.nx + x as usize;
                        let d = self.dist[v] + (grid.center(v) - p).norm();
                        if d < best.0 {
                            best = (d, v);
                        }
                    }
                }
            }
            if !best.0.is_finite() {
                return self.goal; // unreachable: fall back to the straight pull
            }
            u = best.1;
        }
        let remaining = self.dist[u] + (grid.center(u) - p).norm();
        // The route down the field (up to 8 m ahead), then the farthest of its points in
        // view, checked every few cells.
        let mut path = vec![u];
        let max_cells = (8.0 / grid.cell).ceil() as usize;
        while path.len() < max_cells {
            let u = *path.last().unwrap_or(&u);
            let next = grid.neighbours(u, None).map(|(v, _)| v).fold(u, |best, v| {
                if self.dist[v] < self.dist[best] {
                    v
                } else {
                    best
                }
            });
            if next == u {
                break;
            }
            path.push(next);
        }
        let mut seen = grid.center(path[0]);
        for &v in path.iter().step_by(4).skip(1) {
            if !segment_is_clear(map, p, grid.center(v), min_clearance) {
                break;
            }
            seen = grid.center(v);
        }
        let dir = seen - p;
        if dir.norm() < 1e-9 {
            return self.goal;
        }
        p + dir * (remaining / dir.norm())
    }
}

const NEIGHBOURS: [(isize, isize); 8] = [
    (1, 0),
    (-1, 0),
    (0, 1),
    (0, -1),
    (1, 1),
    (1, -1),
    (-1, 1),
    (-1, -1),
];
