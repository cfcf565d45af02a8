//! ORCA half-planes (van den Berg et al. 2011), built as the reference library RVO2 builds
//! them. A pure function of one agent's view: unit-testable on its own.
//!
//! A [`Line`] admits the velocities `v` with `det(direction, point - v) <= 0`, i.e. the
//! half-plane to the left of `direction` through `point`.

use crate::geometry::Vec2;
use crate::map::Map;

/// Below this, directions count as parallel (RVO2's `RVO_EPSILON`).
pub const EPSILON: f64 = 1e-5;

/// A directed line; the admissible side is its left.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Line {
    /// A point on the line, in velocity space (m/s).
    pub point: Vec2,
    /// Unit length.
    pub direction: Vec2,
}

impl Line {
    /// How far `v` lies on the wrong (right) side (m/s); <= 0 when admissible.
    pub fn violation(&self, v: Vec2) -> f64 {
        det(self.direction, self.point - v)
    }
}

/// `a.x b.y - a.y b.x`.
#[inline]
pub fn det(a: Vec2, b: Vec2) -> f64 {
    a.x * b.y - a.y * b.x
}

/// A disc-shaped body: an agent or a circular obstacle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Body {
    /// Centre (m).
    pub position: Vec2,
    /// Velocity (m/s); zero for an obstacle.
    pub velocity: Vec2,
    /// Radius (m).
    pub radius: f64,
}

/// The time constants of the lines.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Horizons {
    /// Agents (s), > 0.
    pub agents: f64,
    /// Obstacles (s), > 0.
    pub obstacles: f64,
    /// Simulation step (s): the horizon of the already-colliding case.
    pub step: f64,
}

/// One vertex of an obstacle polygon, linked to its neighbours (RVO2's `Obstacle`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Vertex {
    /// The vertex (m).
    pub point: Vec2,
    /// Unit direction to the next vertex.
    pub unit_dir: Vec2,
    /// Index of the next vertex of its polygon in [`Obstacles::vertices`].
    pub next: usize,
    /// Index of the previous vertex of its polygon in [`Obstacles::vertices`].
    pub prev: usize,
    /// Convex corner (always true for a two-vertex segment).
    pub convex: bool,
}

/// The static obstacles as ORCA sees them: polygon vertex chains (counter-clockwise around
/// solid obstacles, clockwise for an enclosing boundary) and discs.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Obstacles {
    /// Polygon vertices, each polygon's chain contiguous.
    pub vertices: Vec<Vertex>,
    /// Circular obstacles, treated as static agents with full responsibility.
    pub discs: Vec<(Vec2, f64)>,
    /// Each polygon's vertex range and bounding box, so that a search can pass over
    /// polygons out of range without testing their edges.
    polygons: Vec<PolygonBox>,
}

#[derive(Debug, Clone, PartialEq)]
struct PolygonBox {
    vertices: std::ops::Range<usize>,
    min: Vec2,
    max: Vec2,
    /// The polygon is its own box (the map boundary): from inside, its edges are as far
    /// as the box's sides.
    is_box: bool,
}

impl PolygonBox {
    /// No edge of the polygon is nearer to `p` than this (m).
    fn distance_bound(&self, p: Vec2) -> f64 {
        let outside = Vec2::new(
            (self.min.x - p.x).max(p.x - self.max.x).max(0.0),
            (self.min.y - p.y).max(p.y - self.max.y).max(0.0),
        );
        if outside != Vec2::zeros() {
            outside.norm()
        } else if self.is_box {
            (p.x - self.min.x)
                .min(self.max.x - p.x)
                .min(p.y - self.min.y)
                .min(self.max.y - p.y)
        } else {
            0.0
        }
    }
}

impl Obstacles {
    /// The map's obstacles: rectangles and polygons as counter-clockwise polygons, circles as
    /// discs, and a finite boundary as a clockwise polygon that keeps agents inside.
    pub fn from_map(map: &Map) -> Self {
        let mut o = Self::default();
        for ob in map.obstacles() {
            match ob.shape() {
                crate::geometry::Shape::Circle { center, radius } => {
                    o.discs.push((Vec2::new(center[0], center[1]), *radius));
                }
                s => {
                    if let Some(v) = s.polygon_vertices() {
                        o.add_polygon(&v);
                    }
                }
            }
        }
        let b = map.boundary;
        if b.min.iter().chain(b.max.iter()).all(|c| c.is_finite()) {
            let (x0, y0, x1, y1) = (b.min[0], b.min[1], b.max[0], b.max[1]);
            // Clockwise, so that the inside is on each edge's outer (right) side, as the
            // outside is for a solid counter-clockwise polygon.
            o.add_polygon(&[
                Vec2::new(x0, y0),
                Vec2::new(x0, y1),
                Vec2::new(x1, y1),
                Vec2::new(x1, y0),
            ]);
            if let Some(last) = o.polygons.last_mut() {
                last.is_box = true;
            }
        }
        o
    }

    /// Adds a closed polygon (two points: a segment). Counter-clockwise order makes it
    /// solid; clockwise makes it an enclosure.
    pub fn add_polygon(&mut self, points: &[Vec2]) {
        let n = points.len();
        if n < 2 {
            return;
        }
        let base = self.vertices.len();
        let (min, max) = points.iter().fold(
            (Vec2::repeat(f64::INFINITY), Vec2::repeat(f64::NEG_INFINITY)),
            |(lo, hi), p| (lo.inf(p), hi.sup(p)),
        );
        self.polygons.push(PolygonBox {
            vertices: base..base + n,
            min,
            max,
            is_box: false,
        });
        for (i, &p) in points.iter().enumerate() {
            let next = points[(i + 1) % n];
            let prev = points[(i + n - 1) % n];
            let d = next - p;
            let len = d.norm();
            self.vertices.push(Vertex {
                point: p,
                unit_dir: if len > 0.0 { d / len } else { Vec2::zeros() },
                next: base + (i + 1) % n,
                prev: base + (i + n - 1) % n,
                // RVO2: convex when `next` is not right of the edge prev -> p.
                convex: n == 2 || left_of(prev, p, next) >= 0.0,
            });
        }
    }

    /// True when there are neither vertices nor discs.
    pub fn is_empty(&self) -> bool {
        self.vertices.is_empty() && self.discs.is_empty()
    }
}

/// Positive when `c` lies left of the directed line `a -> b`.
fn left_of(a: Vec2, b: Vec2, c: Vec2) -> f64 {
    det(a - c, b - a)
}

fn dist_sq_point_segment(a: Vec2, b: Vec2, c: Vec2) -> f64 {
    let ab = b - a;
    let r = (c - a).dot(&ab) / ab.norm_squared();
    if r < 0.0 {
        (c - a).norm_squared()
    } else if r > 1.0 {
        (c - b).norm_squared()
    } else {
        (c - (a + r * ab)).norm_squared()
    }
}

/// The obstacle edges an agent at `p` must consider, as `(squared distance, index of the
/// edge's first vertex)`: it is on their outer side and within `range` (m), nearest first
/// (stable for ties).
pub fn obstacle_neighbours(
    obstacles: &Obstacles,
    p: Vec2,
    range: f64,
    out: &mut Vec<(f64, usize)>,
) {
    out.clear();
    let range_sq = range * range;
    // Whole polygons beyond the range are passed over (the margin keeps every edge the
    // exact test could keep).
    // Vertices pushed without `add_polygon` have no box: they are all tested.
    let boxed = obstacles.polygons.last().map_or(0, |b| b.vertices.end);
    let edges = obstacles
        .polygons
        .iter()
        .filter(|b| b.distance_bound(p).powi(2) <= range_sq * (1.0 + 1e-9))
        .flat_map(|b| b.vertices.clone())
        .chain(boxed..obstacles.vertices.len());
    for i in edges {
        let v = &obstacles.vertices[i];
        let q = obstacles.vertices[v.next].point;
        if left_of(v.point, q, p) >= 0.0 {
            continue; // inside or behind this edge: it cannot be seen
        }
        // The segment is no nearer than its line: most edges are dropped without the
        // division (the margin keeps every edge the exact test could keep).
        let off_line = det(v.unit_dir, p - v.point);
        if off_line * off_line > range_sq * (1.0 + 1e-9) {
            continue;
        }
        let d = dist_sq_point_segment(v.point, q, p);
        if d < range_sq {
            out.push((d, i));
        }
    }
    out.sort_by(|a, b| a.0.total_cmp(&b.0));
}

/// Writes the ORCA lines of `ego` into `out` and returns how many are obstacle lines (they
/// come first and are kept hard): polygon `edges` (from [`obstacle_neighbours`]), the map's
/// discs and `statics` (agents that will not move again), all with full responsibility;
/// then one line per moving neighbour, taking half.
pub fn build_lines(
    ego: &Body,
    obstacles: &Obstacles,
    edges: &[(f64, usize)],
    statics: &[Body],
    neighbours: &[Body],
    h: &Horizons,
    out: &mut Vec<Line>,
) -> usize {
    out.clear();
    let inv_obst = 1.0 / h.obstacles;
    for &(_, e) in edges {
        if let Some(line) = edge_line(ego, obstacles, e, inv_obst, out) {
            out.push(line);
        }
    }
    for &(c, r) in &obstacles.discs {
        let disc = Body {
            position: c,
            velocity: Vec2::zeros(),
            radius: r,
        };
        out.push(pair_line(ego, &disc, inv_obst, 1.0 / h.step, 1.0));
    }
    for o in statics {
        out.push(pair_line(ego, o, 1.0 / h.agents, 1.0 / h.step, 1.0));
    }
    let n_obst = out.len();
    for o in neighbours {
        out.push(pair_line(ego, o, 1.0 / h.agents, 1.0 / h.step, 0.5));
    }
    n_obst
}

/// The line of `ego` against a moving disc `other`, taking `share` of the avoidance.
pub fn pair_line(ego: &Body, other: &Body, inv_horizon: f64, inv_step: f64, share: f64) -> Line {
    let rel_pos = other.position - ego.position;
    let rel_vel = ego.velocity - other.velocity;
    let dist_sq = rel_pos.norm_squared();
    let r = ego.radius + other.radius;
    let r_sq = r * r;
    let (direction, u);
    if dist_sq > r_sq {
        // w: from the cut-off circle's centre to the relative velocity.
        let w = rel_vel - inv_horizon * rel_pos;
        let w_len_sq = w.norm_squared();
        let dot1 = w.dot(&rel_pos);
        if dot1 < 0.0 && dot1 * dot1 > r_sq * w_len_sq {
            // Nearest boundary point is on the cut-off circle.
            let w_len = w_len_sq.sqrt();
            let unit_w = w / w_len;
            direction = Vec2::new(unit_w.y, -unit_w.x);
            u = (r * inv_horizon - w_len) * unit_w;
        } else {
            // On one of the cone's legs.
            let leg = (dist_sq - r_sq).sqrt();
            direction = if det(rel_pos, w) > 0.0 {
                Vec2::new(
                    rel_pos.x * leg - rel_pos.y * r,
                    rel_pos.x * r + rel_pos.y * leg,
                ) / dist_sq
            } else {
                -Vec2::new(
                    rel_pos.x * leg + rel_pos.y * r,
                    -rel_pos.x * r + rel_pos.y * leg,
                ) / dist_sq
            };
            u = rel_vel.dot(&direction) * direction - rel_vel;
        }
    } else {
        // Already overlapping: get apart within one step.
        let w = rel_vel - inv_step * rel_pos;
        let w_len = w.norm();
        let unit_w = w / w_len;
        direction = Vec2::new(unit_w.y, -unit_w.x);
        u = (r * inv_step - w_len) * unit_w;
    }
    Line {
        point: ego.velocity + share * u,
        direction,
    }
}

fn normalize(v: Vec2) -> Vec2 {
    v / v.norm()
}

/// The line for obstacle edge `e` (first vertex index), or `None` when the edge needs
/// none (already covered by earlier lines, non-convex corner, foreign leg).
fn edge_line(
    ego: &Body,
    obstacles: &Obstacles,
    e: usize,
    inv_obst: f64,
    lines: &[Line],
) -> Option<Line> {
    let verts = &obstacles.vertices;
    let mut v1 = &verts[e];
    let mut v2 = &verts[v1.next];
    let (pos, vel, radius) = (ego.position, ego.velocity, ego.radius);
    let rel1 = v1.point - pos;
    let rel2 = v2.point - pos;

    // Already covered by an earlier obstacle line (both cut-off points beyond it)?
    let covered = lines.iter().any(|l| {
        det(inv_obst * rel1 - l.point, l.direction) - inv_obst * radius >= -EPSILON
            && det(inv_obst * rel2 - l.point, l.direction) - inv_obst * radius >= -EPSILON
    });
    if covered {
        return None;
    }

    let dist_sq1 = rel1.norm_squared();
    let dist_sq2 = rel2.norm_squared();
    let radius_sq = radius * radius;
    let edge = v2.point - v1.point;
    let s = (-rel1).dot(&edge) / edge.norm_squared();
    let dist_sq_line = (-rel1 - s * edge).norm_squared();
    let origin = Vec2::zeros();

    // Colliding with the edge or a corner: stop moving into it.
    if s < 0.0 && dist_sq1 <= radius_sq {
        return v1.convex.then(|| Line {
            point: origin,
            direction: normalize(Vec2::new(-rel1.y, rel1.x)),
        });
    }
    if s > 1.0 && dist_sq2 <= radius_sq {
        // The next edge handles a non-convex corner or one seen from its side.
        return (v2.convex && det(rel2, v2.unit_dir) >= 0.0).then(|| Line {
            point: origin,
            direction: normalize(Vec2::new(-rel2.y, rel2.x)),
        });
    }
    if (0.0..=1.0).contains(&s) && dist_sq_line <= radius_sq {
        return Some(Line {
            point: origin,
            direction: -v1.unit_dir,
        });
    }

    // No collision: the legs of the truncated cone. Seen obliquely, both legs can come
    // from one vertex; at a non-convex corner a leg extends the cut-off line.
    let leg_left = |rel: Vec2, d_sq: f64| {
        let leg = (d_sq - radius_sq).sqrt();
        Vec2::new(rel.x * leg - rel.y * radius, rel.x * radius + rel.y * leg) / d_sq
    };
    let leg_right = |rel: Vec2, d_sq: f64| {
        let leg = (d_sq - radius_sq).sqrt();
        Vec2::new(rel.x * leg + rel.y * radius, -rel.x * radius + rel.y * leg) / d_sq
    };
    let (mut left_dir, mut right_dir);
    if s < 0.0 && dist_sq_line <= radius_sq {
        if !v1.convex {
            return None;
        }
        v2 = v1;
        left_dir = leg_left(rel1, dist_sq1);
        right_dir = leg_right(rel1, dist_sq1);
    } else if s > 1.0 && dist_sq_line <= radius_sq {
        if !v2.convex {
            return None;
        }
        v1 = v2;
        left_dir = leg_left(rel2, dist_sq2);
        right_dir = leg_right(rel2, dist_sq2);
    } else {
        left_dir = if v1.convex {
            leg_left(rel1, dist_sq1)
        } else {
            -v1.unit_dir
        };
        right_dir = if v2.convex {
            leg_right(rel2, dist_sq2)
        } else {
            v1.unit_dir
        };
    }
    let same = std::ptr::eq(v1, v2);

    // A leg may not point into the neighbouring edge at a convex corner: use that edge's
    // cut-off line instead, and add nothing if the velocity projects on such a "foreign" leg.
    let left_neighbour = &verts[v1.prev];
    let mut left_foreign = false;
    let mut right_foreign = false;
    if v1.convex && det(left_dir, -left_neighbour.unit_dir) >= 0.0 {
        left_dir = -left_neighbour.unit_dir;
        left_foreign = true;
    }
    if v2.convex && det(right_dir, v2.unit_dir) <= 0.0 {
        right_dir = v2.unit_dir;
        right_foreign = true;
    }

    let left_cut = inv_obst * (v1.point - pos);
    let right_cut = inv_obst * (v2.point - pos);
    let cut_vec = right_cut - left_cut;
    let t = if same {
        0.5
    } else {
        (vel - left_cut).dot(&cut_vec) / cut_vec.norm_squared()
    };
    let t_left = (vel - left_cut).dot(&left_dir);
    let t_right = (vel - right_cut).dot(&right_dir);

    let on_circle = |centre: Vec2| {
        let unit_w = normalize(vel - centre);
        Line {
            direction: Vec2::new(unit_w.y, -unit_w.x),
            point: centre + radius * inv_obst * unit_w,
        }
    };
    if (t < 0.0 && t_left < 0.0) || (same && t_left < 0.0 && t_right < 0.0) {
        return Some(on_circle(left_cut));
    }
    if t > 1.0 && t_right < 0.0 {
        return Some(on_circle(right_cut));
    }

    // Project on the left leg, the right leg or the cut-off line, whichever is nearest.
    let inf = f64::INFINITY;
    #[allow(clippy::manual_range_contains)] // NaN must give a finite distance here, as in RVO2
    let d_cut = if t < 0.0 || t > 1.0 || same {
        inf
    } else {
        (vel - (left_cut + t * cut_vec)).norm_squared()
    };
    let d_left = if t_left < 0.0 {
        inf
    } else {
        (vel - (left_cut + t_left * left_dir)).norm_squared()
    };
    let d_right = if t_right < 0.0 {
        inf
    } else {
        (vel - (right_cut + t_right * right_dir)).norm_squared()
    };
    let offset = |dir: Vec2, at: Vec2| Line {
        direction: dir,
        point: at + radius * inv_obst * Vec2::new(-dir.y, dir.x),
    };
    if d_cut <= d_left && d_cut <= d_right {
        Some(offset(-v1.unit_dir, left_cut))
    } else if d_left <= d_right {
        (!left_foreign).then(|| offset(left_dir, left_cut))
    } else {
        (!right_foreign).then(|| offset(-right_dir, right_cut))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `obstacle_neighbours` without the polygon boxes: every edge tested.
    fn every_edge(obstacles: &Obstacles, p: Vec2, range: f64) -> Vec<(f64, usize)> {
        let range_sq = range * range;
        let mut out = Vec::new();
        for (i, v) in obstacles.vertices.iter().enumerate() {
            let q = obstacles.vertices[v.next].point;
            if left_of(v.point, q, p) < 0.0 {
                let d = dist_sq_point_segment(v.point, q, p);
                if d < range_sq {
                    out.push((d, i));
                }
            }
        }
        out.sort_by(|a, b| a.0.total_cmp(&b.0));
        out
    }

    #[test]
    fn polygon_boxes_drop_only_edges_out_of_range() {
        // RVO2's Blocks: four squares and a boundary, plus a segment and a triangle.
        let mut o = Obstacles::default();
        for (cx, cy) in [(-40.0, -40.0), (40.0, -40.0), (-40.0, 40.0), (40.0, 40.0)] {
            o.add_polygon(&[
                Vec2::new(cx - 10.0, cy - 10.0),
                Vec2::new(cx + 10.0, cy - 10.0),
                Vec2::new(cx + 10.0, cy + 10.0),
                Vec2::new(cx - 10.0, cy + 10.0),
            ]);
        }
        o.add_polygon(&[Vec2::new(0.0, -5.0), Vec2::new(3.0, 5.0)]);
        o.add_polygon(&[
            Vec2::new(10.0, 0.0),
            Vec2::new(20.0, 2.0),
            Vec2::new(12.0, 9.0),
        ]);
        let boundary = [
            (-100.0, -100.0),
            (-100.0, 100.0),
            (100.0, 100.0),
            (100.0, -100.0),
        ];
        o.add_polygon(&boundary.map(|(x, y)| Vec2::new(x, y)));
        o.polygons.last_mut().unwrap().is_box = true;
        // A chain pushed by hand, without a box, is still searched.
        let first = o.vertices.len();
        for (k, (x, y)) in [(60.0, 0.0), (70.0, 5.0)].into_iter().enumerate() {
            o.vertices.push(Vertex {
                point: Vec2::new(x, y),
                unit_dir: Vec2::zeros(),
                next: first + 1 - k,
                prev: first + 1 - k,
                convex: true,
            });
        }
        let mut s = 7u64;
        let mut next = || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (s >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut out = Vec::new();
        let mut kept = 0;
        for _ in 0..5000 {
            let p = Vec2::new(240.0 * next() - 120.0, 240.0 * next() - 120.0);
            let range = 40.0 * next();
            obstacle_neighbours(&o, p, range, &mut out);
            assert_eq!(out, every_edge(&o, p, range), "at {p:?}, range {range}");
            kept += out.len();
        }
        assert!(kept > 1000, "the check saw edges in range ({kept})");
    }
}
