//! The game's obstacles: [`ObstacleShape`] (signed distance, its gradient and Hessian,
//! a cheap clearance bound), the penalised [`ObstacleTerm`], straight [`Walls`] and
//! their violations.

use crate::geometry::{Shape, Vec2};

/// An obstacle as the game's cost sees it.
#[derive(Debug, Clone, PartialEq)]
pub enum ObstacleShape {
    /// A disc.
    Circle {
        /// Its centre (m).
        center: Vec2,
        /// Its radius (m).
        radius: f64,
    },
    /// A box with half extents, rotated by the angle whose cos/sin are given.
    Box {
        /// Its centre (m).
        center: Vec2,
        /// Half its size along its own axes (m).
        half: Vec2,
        /// Cosine of its rotation.
        cos: f64,
        /// Sine of its rotation.
        sin: f64,
    },
    /// A convex polygon, vertices counter-clockwise with outward edge normals.
    Polygon {
        /// The vertices, counter-clockwise (m).
        vertices: Vec<Vec2>,
        /// The unit outward normal of the edge from vertex `k` to vertex `k + 1`.
        normals: Vec<Vec2>,
    },
}

impl ObstacleShape {
    /// From a map shape.
    pub fn from_shape(shape: &Shape) -> Self {
        match shape {
            Shape::Circle { center, radius } => ObstacleShape::Circle {
                center: Vec2::new(center[0], center[1]),
                radius: *radius,
            },
            Shape::Rectangle {
                center,
                size,
                angle,
            } => ObstacleShape::Box {
                center: Vec2::new(center[0], center[1]),
                half: Vec2::new(0.5 * size[0], 0.5 * size[1]),
                cos: angle.cos(),
                sin: angle.sin(),
            },
            Shape::Polygon { .. } => {
                let vertices = shape.polygon_vertices().unwrap_or_default();
                let n = vertices.len();
                let normals = (0..n)
                    .map(|k| {
                        let e = vertices[(k + 1) % n] - vertices[k];
                        Vec2::new(e.y, -e.x).normalize()
                    })
                    .collect();
                ObstacleShape::Polygon { vertices, normals }
            }
        }
    }

    /// The distance of [`ObstacleShape::signed_distance`] alone (inlined, so that the
    /// gradient's arithmetic is dropped; same bits).
    #[inline]
    pub fn signed_distance_value(&self, p: Vec2) -> f64 {
        self.signed_distance(p).0
    }

    /// True when `p` is certainly at least `limit` from the shape (never for `limit <= 0`),
    /// found by a cheap bound: a separating edge or box side, or the circle's distance. A point
    /// it clears would have had [`ObstacleShape::signed_distance`] `>= limit` (the bound
    /// carries a margin of 1e-9 relative, far above rounding), so a penalty that starts
    /// below `limit` is skipped with the same bits; the game's hot loops call it first.
    #[inline]
    pub fn clear_of(&self, p: Vec2, limit: f64) -> bool {
        if !(limit > 0.0) {
            return false;
        }
        let limit = limit + 1e-9 * (1.0 + limit);
        match self {
            ObstacleShape::Circle { center, radius } => {
                (p - center).norm_squared() >= (limit + radius) * (limit + radius)
            }
            ObstacleShape::Box {
                center,
                half,
                cos,
                sin,
            } => {
                let l = box_frame(p, *center, *cos, *sin);
                l.x.abs() - half.x >= limit || l.y.abs() - half.y >= limit
            }
            ObstacleShape::Polygon { vertices, normals } => {
                // Convex: the polygon lies behind every edge's line.
                (0..vertices.len()).any(|k| normals[k].dot(&(p - vertices[k])) >= limit)
            }
        }
    }

    /// Signed distance from `p` (negative inside) and its gradient.
    #[inline]
    pub fn signed_distance(&self, p: Vec2) -> (f64, Vec2) {
        match self {
            ObstacleShape::Circle { center, radius } => {
                let d = p - center;
                let n = d.norm();
                let g = if n > 0.0 { d / n } else { Vec2::new(1.0, 0.0) };
                (n - radius, g)
            }
            ObstacleShape::Box {
                center,
                half,
                cos,
                sin,
            } => {
                let l = box_frame(p, *center, *cos, *sin);
                let (sx, sy) = (sign(l.x), sign(l.y));
                let qx = l.x.abs() - half.x;
                let qy = l.y.abs() - half.y;
                let (sd, gl) = if qx > 0.0 || qy > 0.0 {
                    let ox = qx.max(0.0);
                    let oy = qy.max(0.0);
                    let n = (ox * ox + oy * oy).sqrt();
                    (n, Vec2::new(sx * ox / n, sy * oy / n))
                } else if qx > qy {
                    (qx, Vec2::new(sx, 0.0))
                } else {
                    (qy, Vec2::new(0.0, sy))
                };
                // Back to the world frame.
                (
                    sd,
                    Vec2::new(cos * gl.x - sin * gl.y, sin * gl.x + cos * gl.y),
                )
            }
            ObstacleShape::Polygon { vertices, normals } => {
                let n = vertices.len();
                let mut inside_sd = f64::NEG_INFINITY;
                let mut inside_g = Vec2::zeros();
                let mut outside = false;
                for k in 0..n {
                    let s = normals[k].dot(&(p - vertices[k]));
                    if s > 0.0 {
                        outside = true;
                    }
                    if s > inside_sd {
                        inside_sd = s;
                        inside_g = normals[k];
                    }
                }
                if !outside {
                    return (inside_sd, inside_g);
                }
                let mut best = (f64::INFINITY, Vec2::new(1.0, 0.0));
                for k in 0..n {
                    let (a, b) = (vertices[k], vertices[(k + 1) % n]);
                    let e = b - a;
                    let t = ((p - a).dot(&e) / e.norm_squared()).clamp(0.0, 1.0);
                    let d = p - (a + e * t);
                    let dn = d.norm();
                    if dn < best.0 {
                        best = (dn, if dn > 0.0 { d / dn } else { normals[k] });
                    }
                }
                best
            }
        }
    }
}

impl ObstacleShape {
    /// The signed distance's Hessian at `p` as `[h_xx, h_xy, h_yy]`: `(I - g g') / r` where
    /// the nearest feature is a point (a circle's centre, a box corner, a polygon vertex)
    /// at distance `r`, zero where it is straight (a side, inside a polygon or box).
    pub fn signed_distance_hessian(&self, p: Vec2) -> [f64; 3] {
        let round = |r: f64, g: Vec2| {
            if r > 0.0 {
                [(1.0 - g.x * g.x) / r, -g.x * g.y / r, (1.0 - g.y * g.y) / r]
            } else {
                [0.0; 3]
            }
        };
        match self {
            ObstacleShape::Circle { center, .. } => {
                let (_, g) = self.signed_distance(p);
                round((p - center).norm(), g)
            }
            ObstacleShape::Box {
                center,
                half,
                cos,
                sin,
            } => {
                let l = box_frame(p, *center, *cos, *sin);
                if l.x.abs() > half.x && l.y.abs() > half.y {
                    let (sd, g) = self.signed_distance(p);
                    round(sd, g)
                } else {
                    [0.0; 3]
                }
            }
            ObstacleShape::Polygon { vertices, normals } => {
                if (0..vertices.len()).all(|k| normals[k].dot(&(p - vertices[k])) <= 0.0) {
                    return [0.0; 3];
                }
                // The nearest edge point, as in signed_distance; round only at a vertex.
                let n = vertices.len();
                let mut best = (f64::INFINITY, [0.0; 3]);
                for k in 0..n {
                    let (a, b) = (vertices[k], vertices[(k + 1) % n]);
                    let e = b - a;
                    let t = (p - a).dot(&e) / e.norm_squared();
                    let tc = t.clamp(0.0, 1.0);
                    let d = p - (a + e * tc);
                    let dn = d.norm();
                    if dn < best.0 {
                        let h = if t == tc || dn == 0.0 {
                            [0.0; 3]
                        } else {
                            round(dn, d / dn)
                        };
                        best = (dn, h);
                    }
                }
                best.1
            }
        }
    }
}

/// `p` in the frame of a box centred at `center`, rotated by the angle of `cos`, `sin`.
#[inline(always)]
fn box_frame(p: Vec2, center: Vec2, cos: f64, sin: f64) -> Vec2 {
    let d = p - center;
    Vec2::new(cos * d.x + sin * d.y, -sin * d.x + cos * d.y)
}

/// -1 for negative `x`, else 1.
pub(super) fn sign(x: f64) -> f64 {
    if x < 0.0 { -1.0 } else { 1.0 }
}

/// A penalised obstacle: `weight * (sd - clearance)^2` when `sd < clearance`.
#[derive(Debug, Clone, PartialEq)]
pub struct ObstacleTerm {
    /// The obstacle.
    pub shape: ObstacleShape,
    /// Penalty weight.
    pub weight: f64,
    /// Distance from the agent's centre below which the penalty starts (m).
    pub clearance: f64,
}

/// Straight walls: `weight * max(0, (y_min + clearance) - py)^2` and the like.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Walls {
    /// A wall at `x = x_min` (m), the agents penalised unless `px >= x_min + clearance`;
    /// `None`: no such wall.
    pub x_min: Option<f64>,
    /// A wall at `x = x_max` (m), the agents penalised unless `px <= x_max - clearance`;
    /// `None`: no such wall.
    pub x_max: Option<f64>,
    /// A wall at `y = y_min` (m), the agents penalised unless `py >= y_min + clearance`;
    /// `None`: no such wall.
    pub y_min: Option<f64>,
    /// A wall at `y = y_max` (m), the agents penalised unless `py <= y_max - clearance`;
    /// `None`: no such wall.
    pub y_max: Option<f64>,
    /// Penalty weight.
    pub weight: f64,
    /// Distance from the agent's centre to a wall below which the penalty starts (m).
    pub clearance: f64,
}

/// `(axis, v)` of each wall the point is too close to (axis 0 = x, 1 = y). The penalty is
/// `W v^2`; `v` is signed so that `dv / d coordinate = 1` for every wall.
pub(super) fn wall_violations(w: &Walls, px: f64, py: f64) -> impl Iterator<Item = (usize, f64)> {
    let c = w.clearance;
    [
        w.x_min.map(|m| (0, -(m + c - px).max(0.0))),
        w.x_max.map(|m| (0, (px - (m - c)).max(0.0))),
        w.y_min.map(|m| (1, -(m + c - py).max(0.0))),
        w.y_max.map(|m| (1, (py - (m - c)).max(0.0))),
    ]
    .into_iter()
    .flatten()
    .filter(|(_, v)| *v != 0.0)
}
