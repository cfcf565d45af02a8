//! Shortest routes around static obstacles (agents ignored): grid A* on the map
//! inflated by a clearance, then shortened by line-of-sight string pulling.
//!
//! Used by agents that need a global reference path (blind agents, preferred
//! velocities of ORCA agents) in maps where the straight line to the goal runs
//! through walls.
//!
//! Maps up to 40 m a side are searched on one grid over the whole map; larger maps in
//! rectangles around the points a search joins, growing until a way is found (see
//! `grid::windows`), so that routes are found on fine cells at any map size.

use std::collections::BinaryHeap;

use crate::geometry::Vec2;
use crate::map::Map;

mod field;
mod grid;

pub use field::CostToGo;
use grid::{Grid, Memo, Open, windows};

/// Smallest distance from `p` to any obstacle or the boundary edge (m).
pub fn clearance(map: &Map, p: Vec2) -> f64 {
    map.obstacle_distance(p).0.min(map.boundary_clearance(p))
}

/// True when every point of segment `a`-`b` keeps at least `c` from obstacles and boundary
/// (exact: segment-to-shape distances).
pub fn segment_is_clear(map: &Map, a: Vec2, b: Vec2, c: f64) -> bool {
    map.segment_clear_of(a, b, c)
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
    // Rectangles around start and goal, growing to the whole map: fine cells even on
    // huge maps. Feasibility only shrinks as the clearance grows, so when the full
    // clearance fails, a rectangle with no way at the smallest one is passed over at once.
    let lowest = min_clearance.min(clearance);
    for domain in windows(map, start, goal) {
        let grid = Grid::over(domain);
        if let Some(path) = grid_route(map, &grid, start, goal, clearance) {
            return path;
        }
        if clearance <= lowest {
            continue;
        }
        let Some(fallback) = grid_route(map, &grid, start, goal, lowest) else {
            continue;
        };
        let step = 0.5 * (clearance - min_clearance).max(0.05);
        let mut c = (clearance - step).max(min_clearance);
        while c > lowest {
            if let Some(path) = grid_route(map, &grid, start, goal, c) {
                return path;
            }
            c = (c - step).max(min_clearance);
        }
        return fallback;
    }
    vec![goal]
}

/// A route on which a body of radius `clearance` (m) gets from `start` to `goal` without
/// touching anything, or `None` when there is none: the straight line, else a grid search
/// (the whole map's grid on maps up to 40 m a side, else rectangles around start and goal
/// growing to the whole map; start and goal count as reachable even where they sit closer
/// to a wall). The waypoints after `start`, ending with `goal`. Unlike [`plan_route`] it
/// does not fall back to a smaller clearance or the straight line. Grids have at most 400
/// cells a side, so a gap much narrower than a cell of a large rectangle may be missed.
pub fn route_keeping(map: &Map, start: Vec2, goal: Vec2, clearance: f64) -> Option<Vec<Vec2>> {
    if segment_is_clear(map, start, goal, clearance) {
        return Some(vec![goal]);
    }
    Grid::searches(map, start, goal)
        .iter()
        .find_map(|grid| grid_route(map, grid, start, goal, clearance))
}

/// A* on `grid` through cells keeping `c` (m), then string pulling.
fn grid_route(map: &Map, grid: &Grid, start: Vec2, goal: Vec2, c: f64) -> Option<Vec<Vec2>> {
    let cell = grid.cell;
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
/// (on maps over 40 m a side, over the square reaching `max_distance` around `start`)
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
    let grid = Grid::fine_whole_map(map).unwrap_or_else(|| {
        let (b, reach) = (map.boundary, max_distance.min(1e9) + 1.0);
        Grid::over(crate::geometry::Aabb {
            min: [
                (start.x - reach).max(b.min[0]),
                (start.y - reach).max(b.min[1]),
            ],
            max: [
                (start.x + reach).min(b.max[0]),
                (start.y + reach).min(b.max[1]),
            ],
        })
    });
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
