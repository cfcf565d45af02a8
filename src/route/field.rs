//! Cost-to-go fields: path lengths to one goal over a grid, and steering down them.

use super::grid::Grid;
use super::segment_is_clear;
use crate::geometry::Vec2;
use crate::map::Map;

/// Path length to one goal from every cell of a grid (Dijkstra over cells that keep a
/// clearance), for steering toward goals hidden behind walls.
///
/// On maps over 40 m a side the grid covers a rectangle around the goal and the agent it
/// was built for; [`CostToGo::covers`] says when another position needs a new field.
#[derive(Debug, Clone)]
pub struct CostToGo {
    grid: Grid,
    dist: Vec<f64>,
    goal: Vec2,
    /// The grid covers the whole map.
    whole: bool,
}

impl CostToGo {
    /// Builds the field of `goal` for an agent at `from`, through cells at least
    /// `clearance` from obstacles and the boundary: over the whole map on maps up to 40 m
    /// a side, else over the first rectangle around `from` and `goal` (growing to the
    /// whole map) in which `from` reaches the goal.
    pub fn build(map: &Map, goal: Vec2, clearance: f64, from: Vec2) -> Self {
        let mut grids = Grid::searches(map, from, goal).into_iter();
        loop {
            let grid = grids.next().expect("the searches end with the whole map");
            let field = Self::over(map, grid, goal, clearance);
            if field.whole || field.distance(from).is_finite() {
                return field;
            }
        }
    }

    fn over(map: &Map, grid: Grid, goal: Vec2, clearance: f64) -> Self {
        let free: Vec<bool> = (0..grid.len())
            .map(|i| map.clear_of(grid.center(i), clearance))
            .collect();
        let g = grid.index(goal);
        let dist = grid.dijkstra(g, (grid.center(g) - goal).norm(), &|i| free[i], |_, _| {
            false
        });
        Self {
            whole: grid.domain == map.boundary,
            grid,
            dist,
            goal,
        }
    }

    /// True when `p` lies in the field's rectangle (always, for the whole map's).
    fn inside(&self, p: Vec2) -> bool {
        self.whole || self.grid.contains(p)
    }

    /// True when the field answers for an agent at `p`: it covers the whole map, or `p`
    /// lies in its rectangle and reaches the goal in it. Otherwise build a new one.
    pub fn covers(&self, p: Vec2) -> bool {
        self.whole || self.distance(p).is_finite()
    }

    /// Path length from the cell of `p` to the goal (m); infinite when no way leads there
    /// (or `p` lies outside the field's rectangle).
    pub fn distance(&self, p: Vec2) -> f64 {
        if !self.inside(p) {
            return f64::INFINITY;
        }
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
        if !self.inside(p) || segment_is_clear(map, p, self.goal, min_clearance) {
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
