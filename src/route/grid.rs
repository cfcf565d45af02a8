//! The uniform grids route searches run on, the rectangles they cover, and the search
//! helpers they share.

use std::cmp::Ordering;
use std::collections::BinaryHeap;

use crate::geometry::{Aabb, Vec2};
use crate::map::Map;

/// Longest grid side (cells); coarser cells are used on larger maps.
const MAX_CELLS_PER_SIDE: f64 = 400.0;
/// Finest grid cell (m).
const MIN_CELL: f64 = 0.05;
/// Coarsest cell (m) at which searches grid the whole map in one piece (maps up to 40 m
/// a side); on larger maps they search rectangles around the points they join, so that
/// cells stay fine however large the map.
const WHOLE_MAP_CELL: f64 = 0.1;

#[derive(Copy, Clone, PartialEq)]
pub(super) struct Open {
    pub(super) f: f64,
    pub(super) g: f64,
    pub(super) cell: usize,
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
pub(super) struct Memo<T>(Vec<std::cell::Cell<Option<T>>>);

impl<T: Copy> Memo<T> {
    pub(super) fn new(cells: usize) -> Self {
        Self(vec![std::cell::Cell::new(None); cells])
    }
    pub(super) fn get(&self, i: usize, compute: impl FnOnce() -> T) -> T {
        self.0[i].get().unwrap_or_else(|| {
            let v = compute();
            self.0[i].set(Some(v));
            v
        })
    }
}

/// A uniform grid of square cells over a rectangle (cell indices row-major).
#[derive(Debug, Clone)]
pub(super) struct Grid {
    pub(super) domain: Aabb,
    pub(super) cell: f64,
    pub(super) nx: usize,
    pub(super) ny: usize,
}

impl Grid {
    /// The grid over `domain`: cells as fine as `MIN_CELL`, at most `MAX_CELLS_PER_SIDE`
    /// a side.
    pub(super) fn over(domain: Aabb) -> Self {
        let cell = (domain.width().max(domain.height()) / MAX_CELLS_PER_SIDE).max(MIN_CELL);
        Self {
            domain,
            cell,
            nx: (domain.width() / cell).ceil().max(1.0) as usize,
            ny: (domain.height() / cell).ceil().max(1.0) as usize,
        }
    }
    /// The grid over the whole map when its cells are fine enough to search in one piece
    /// (`WHOLE_MAP_CELL`), else `None`.
    pub(super) fn fine_whole_map(map: &Map) -> Option<Self> {
        let grid = Self::over(map.boundary);
        (grid.cell <= WHOLE_MAP_CELL).then_some(grid)
    }
    /// The grids a search for a way between `a` and `b` tries in turn: the whole map's
    /// when it is fine enough, else those over the [`windows`].
    pub(super) fn searches(map: &Map, a: Vec2, b: Vec2) -> Vec<Self> {
        match Self::fine_whole_map(map) {
            Some(grid) => vec![grid],
            None => windows(map, a, b).into_iter().map(Self::over).collect(),
        }
    }
    /// True when `p` lies in the grid's rectangle.
    pub(super) fn contains(&self, p: Vec2) -> bool {
        let d = &self.domain;
        p.x >= d.min[0] && p.x <= d.max[0] && p.y >= d.min[1] && p.y <= d.max[1]
    }
    /// Dijkstra from `source`, at path length `d0` (m), through the cells `passable`
    /// allows: `settle(cell, length)` sees each cell as its length becomes final and ends
    /// the search by returning true. Returns the lengths found (infinite where not reached).
    pub(super) fn dijkstra(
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
    pub(super) fn len(&self) -> usize {
        self.nx * self.ny
    }
    pub(super) fn center(&self, i: usize) -> Vec2 {
        Vec2::new(
            self.domain.min[0] + ((i % self.nx) as f64 + 0.5) * self.cell,
            self.domain.min[1] + ((i / self.nx) as f64 + 0.5) * self.cell,
        )
    }
    pub(super) fn index(&self, p: Vec2) -> usize {
        let ix = (((p.x - self.domain.min[0]) / self.cell).floor() as isize)
            .clamp(0, self.nx as isize - 1);
        let iy = (((p.y - self.domain.min[1]) / self.cell).floor() as isize)
            .clamp(0, self.ny as isize - 1);
        iy as usize * self.nx + ix as usize
    }
    /// The 8-connected neighbours of `u` inside the grid with their step lengths (m);
    /// with `passable`, only passable ones, and diagonals only between passable sides.
    pub(super) fn neighbours<'a>(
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

/// The rectangles a search for a way between `a` and `b` tries in turn: their bounding box
/// padded by half their distance (at least 5 m), then padded four times as much, and so
/// on, each clipped to the map, ending with the whole map. A detour round an obstacle is
/// found in the first rectangle that holds it, on cells fine for that rectangle.
pub(super) fn windows(map: &Map, a: Vec2, b: Vec2) -> Vec<Aabb> {
    let bd = map.boundary;
    let reach = bd.width().max(bd.height());
    let mut pad = (0.5 * (b - a).norm()).max(5.0);
    let mut out = Vec::new();
    loop {
        let w = Aabb {
            min: [
                (a.x.min(b.x) - pad).max(bd.min[0]),
                (a.y.min(b.y) - pad).max(bd.min[1]),
            ],
            max: [
                (a.x.max(b.x) + pad).min(bd.max[0]),
                (a.y.max(b.y) + pad).min(bd.max[1]),
            ],
        };
        if w == bd || pad > 2.0 * reach {
            break;
        }
        out.push(w);
        pad *= 4.0;
    }
    out.push(bd);
    out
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
