//! Planar geometry: vectors, the world boundary and static obstacle shapes.
//!
//! All lengths are metres, all angles radians (counter-clockwise from +x).
//! parry2d-f64 answers distance and ray queries; it stays inside this module
//! so the rest of the crate speaks only [`Vec2`] and [`Shape`].

use parry2d_f64::math::{Pose, Vector};
use parry2d_f64::query::{self, PointQuery, Ray, RayCast};
use parry2d_f64::shape::{Ball, ConvexPolygon, Cuboid, Segment};
use serde::{Deserialize, Serialize};

/// A point or vector in the plane (metres).
pub type Vec2 = nalgebra::Vector2<f64>;

/// Wraps an angle to (-pi, pi].
pub fn wrap_angle(a: f64) -> f64 {
    let two_pi = std::f64::consts::TAU;
    let mut r = a.rem_euclid(two_pi);
    if r > std::f64::consts::PI {
        r -= two_pi;
    }
    r
}

/// Distance from `p` to the segment `a`-`b` (m).
pub fn segment_point_distance(a: Vec2, b: Vec2, p: Vec2) -> f64 {
    let ab = b - a;
    let len2 = ab.dot(&ab);
    let t = if len2 > 0.0 {
        ((p - a).dot(&ab) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (a + ab * t - p).norm()
}

/// Distance from `p` to the polyline through `line` (m; one point is a polyline too).
pub fn polyline_point_distance(line: &[Vec2], p: Vec2) -> f64 {
    if line.len() == 1 {
        return (line[0] - p).norm();
    }
    line.windows(2)
        .map(|s| segment_point_distance(s[0], s[1], p))
        .fold(f64::INFINITY, f64::min)
}

/// An axis-aligned rectangle given by its corners (used for the boundary and zones).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Aabb {
    /// Lower-left corner `[x, y]` (m).
    pub min: [f64; 2],
    /// Upper-right corner `[x, y]` (m).
    pub max: [f64; 2],
}

impl Aabb {
    /// Extent along x (m).
    pub fn width(&self) -> f64 {
        self.max[0] - self.min[0]
    }
    /// Extent along y (m).
    pub fn height(&self) -> f64 {
        self.max[1] - self.min[1]
    }
    /// The centre point (m).
    pub fn center(&self) -> Vec2 {
        Vec2::new(
            0.5 * (self.min[0] + self.max[0]),
            0.5 * (self.min[1] + self.max[1]),
        )
    }
    /// True when `p` lies inside or on the edge.
    pub fn contains(&self, p: Vec2) -> bool {
        p.x >= self.min[0] && p.x <= self.max[0] && p.y >= self.min[1] && p.y <= self.max[1]
    }
    /// Distance from `p` to the nearest edge, positive inside, negative outside.
    pub fn inner_clearance(&self, p: Vec2) -> f64 {
        let dx = (p.x - self.min[0]).min(self.max[0] - p.x);
        let dy = (p.y - self.min[1]).min(self.max[1] - p.y);
        dx.min(dy)
    }
}

/// A static obstacle shape. Rectangles may be rotated; polygons must be convex.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "shape", rename_all = "snake_case", deny_unknown_fields)]
pub enum Shape {
    /// A disc.
    Circle {
        /// Centre `[x, y]` (m).
        center: [f64; 2],
        /// Radius (m), > 0.
        radius: f64,
    },
    /// A rectangle of `size = [width, height]` centred at `center`, rotated by `angle`.
    Rectangle {
        /// Centre `[x, y]` (m).
        center: [f64; 2],
        /// `[width, height]` (m), both > 0; width is along the rotated x axis.
        size: [f64; 2],
        /// Rotation (rad), default 0 (axis-aligned).
        #[serde(default, skip_serializing_if = "is_zero")]
        angle: f64,
    },
    /// A convex polygon; vertices in either order (stored counter-clockwise).
    Polygon {
        /// At least three `[x, y]` vertices (m).
        vertices: Vec<[f64; 2]>,
    },
}

fn is_zero(a: &f64) -> bool {
    *a == 0.0
}

/// Why a shape is not usable.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ShapeError {
    /// A circle's radius or a rectangle's side is not positive (or is NaN).
    #[error("{field} must be > 0 (got {value})")]
    NonPositive {
        /// The dimension's name (`radius`, `size[0]` or `size[1]`).
        field: &'static str,
        /// Its value (m).
        value: f64,
    },
    /// A polygon has fewer than three vertices (the count it has).
    #[error("a polygon needs at least 3 vertices (got {0})")]
    TooFewVertices(usize),
    /// A polygon is not strictly convex.
    #[error("the polygon is not convex (or has repeated or collinear vertices)")]
    NotConvex,
}

impl Shape {
    /// Checks sizes and convexity.
    pub fn validate(&self) -> Result<(), ShapeError> {
        match self {
            Shape::Circle { radius, .. } => {
                if !(*radius > 0.0) {
                    return Err(ShapeError::NonPositive {
                        field: "radius",
                        value: *radius,
                    });
                }
            }
            Shape::Rectangle { size, .. } => {
                for (i, field) in ["size[0]", "size[1]"].into_iter().enumerate() {
                    if !(size[i] > 0.0) {
                        return Err(ShapeError::NonPositive {
                            field,
                            value: size[i],
                        });
                    }
                }
            }
            Shape::Polygon { vertices } => {
                if vertices.len() < 3 {
                    return Err(ShapeError::TooFewVertices(vertices.len()));
                }
                if !is_strictly_convex(&ccw(vertices)) {
                    return Err(ShapeError::NotConvex);
                }
            }
        }
        Ok(())
    }

    /// The polygon's vertices counter-clockwise; rectangles give their four corners,
    /// circles `None`.
    pub fn polygon_vertices(&self) -> Option<Vec<Vec2>> {
        match self {
            Shape::Circle { .. } => None,
            Shape::Rectangle {
                center,
                size,
                angle,
            } => {
                let (s, c) = angle.sin_cos();
                let (hw, hh) = (0.5 * size[0], 0.5 * size[1]);
                let corners = [(-hw, -hh), (hw, -hh), (hw, hh), (-hw, hh)];
                Some(
                    corners
                        .iter()
                        .map(|&(x, y)| {
                            Vec2::new(center[0] + c * x - s * y, center[1] + s * x + c * y)
                        })
                        .collect(),
                )
            }
            Shape::Polygon { vertices } => Some(ccw(vertices)),
        }
    }

    /// An axis-aligned box that contains the shape.
    pub fn bounding_box(&self) -> Aabb {
        match self {
            Shape::Circle { center, radius } => Aabb {
                min: [center[0] - radius, center[1] - radius],
                max: [center[0] + radius, center[1] + radius],
            },
            _ => {
                let vs = self.polygon_vertices().unwrap_or_default();
                let mut b = Aabb {
                    min: [f64::INFINITY; 2],
                    max: [f64::NEG_INFINITY; 2],
                };
                for v in vs {
                    b.min = [b.min[0].min(v.x), b.min[1].min(v.y)];
                    b.max = [b.max[0].max(v.x), b.max[1].max(v.y)];
                }
                b
            }
        }
    }
}

fn ccw(vertices: &[[f64; 2]]) -> Vec<Vec2> {
    let mut vs: Vec<Vec2> = vertices.iter().map(|v| Vec2::new(v[0], v[1])).collect();
    if signed_area(&vs) < 0.0 {
        vs.reverse();
    }
    vs
}

fn signed_area(vs: &[Vec2]) -> f64 {
    let n = vs.len();
    (0..n)
        .map(|i| {
            let (a, b) = (vs[i], vs[(i + 1) % n]);
            a.x * b.y - b.x * a.y
        })
        .sum::<f64>()
        * 0.5
}

fn is_strictly_convex(vs: &[Vec2]) -> bool {
    let n = vs.len();
    let mut turning = 0.0;
    let all_left = (0..n).all(|i| {
        let (a, b, c) = (vs[i], vs[(i + 1) % n], vs[(i + 2) % n]);
        let (e1, e2) = (b - a, c - b);
        turning += e1.perp(&e2).atan2(e1.dot(&e2));
        e1.perp(&e2) > 1e-12
    });
    // Left turns only, and once around: a star also turns left at every vertex.
    all_left && (turning - std::f64::consts::TAU).abs() < 1e-6
}

/// A shape prepared for queries (parry form, built once).
#[derive(Clone)]
pub struct Collider {
    shape: Shape,
    pose: Pose,
    kind: ColliderKind,
}

#[derive(Clone)]
enum ColliderKind {
    Ball(Ball),
    Cuboid(Cuboid),
    Polygon(ConvexPolygon),
}

impl std::fmt::Debug for Collider {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        self.shape.fmt(f)
    }
}

fn v(p: Vec2) -> Vector {
    Vector::new(p.x, p.y)
}

impl Collider {
    /// Prepares a validated shape.
    pub fn new(shape: Shape) -> Result<Self, ShapeError> {
        shape.validate()?;
        let (pose, kind) = match &shape {
            Shape::Circle { center, radius } => (
                Pose::new(Vector::new(center[0], center[1]), 0.0),
                ColliderKind::Ball(Ball::new(*radius)),
            ),
            Shape::Rectangle {
                center,
                size,
                angle,
            } => (
                Pose::new(Vector::new(center[0], center[1]), *angle),
                ColliderKind::Cuboid(Cuboid::new(Vector::new(0.5 * size[0], 0.5 * size[1]))),
            ),
            Shape::Polygon { .. } => {
                let pts = shape.polygon_vertices().unwrap_or_default();
                let poly = ConvexPolygon::from_convex_polyline(pts.into_iter().map(v).collect())
                    .ok_or(ShapeError::NotConvex)?;
                (Pose::IDENTITY, ColliderKind::Polygon(poly))
            }
        };
        Ok(Self { shape, pose, kind })
    }

    /// The shape this collider was made from.
    pub fn shape(&self) -> &Shape {
        &self.shape
    }

    /// Signed distance from `p` to the shape's surface: negative inside (m).
    pub fn signed_distance(&self, p: Vec2) -> f64 {
        let pt = v(p);
        let proj = match &self.kind {
            // Exact, and defined at the centre (where a projection has no direction).
            ColliderKind::Ball(s) => {
                let c = self.pose.translation;
                return Vec2::new(p.x - c.x, p.y - c.y).norm() - s.radius;
            }
            ColliderKind::Cuboid(s) => s.project_point(&self.pose, pt, false),
            ColliderKind::Polygon(s) => s.project_point(&self.pose, pt, false),
        };
        let d = (proj.point - pt).length();
        if proj.is_inside { -d } else { d }
    }

    /// The point of the shape's surface nearest to `p` (m).
    pub fn closest_point(&self, p: Vec2) -> Vec2 {
        let proj = match &self.kind {
            ColliderKind::Ball(s) => {
                let c = Vec2::new(self.pose.translation.x, self.pose.translation.y);
                let d = p - c;
                let n = d.norm();
                let dir = if n > 0.0 { d / n } else { Vec2::new(1.0, 0.0) };
                return c + dir * s.radius;
            }
            ColliderKind::Cuboid(s) => s.project_point(&self.pose, v(p), false),
            ColliderKind::Polygon(s) => s.project_point(&self.pose, v(p), false),
        };
        // Not solid: from inside too, the projection lands on the surface.
        Vec2::new(proj.point.x, proj.point.y)
    }

    /// Distance from the segment `a`-`b` to the shape (0 when they touch).
    pub fn segment_distance(&self, a: Vec2, b: Vec2) -> f64 {
        let seg = Segment::new(v(a), v(b));
        let id = Pose::IDENTITY;
        let d = match &self.kind {
            ColliderKind::Ball(s) => query::distance(&id, &seg, &self.pose, s),
            ColliderKind::Cuboid(s) => query::distance(&id, &seg, &self.pose, s),
            ColliderKind::Polygon(s) => query::distance(&id, &seg, &self.pose, s),
        };
        // A failed query is treated as touching: never claim clearance we cannot show.
        d.map(|d| d.distance).unwrap_or(0.0)
    }

    /// True when the segment from `a` to `b` touches the shape.
    pub fn blocks_segment(&self, a: Vec2, b: Vec2) -> bool {
        let ray = Ray::new(v(a), v(b - a));
        match &self.kind {
            ColliderKind::Ball(s) => s.intersects_ray(&self.pose, &ray, 1.0),
            ColliderKind::Cuboid(s) => s.intersects_ray(&self.pose, &ray, 1.0),
            ColliderKind::Polygon(s) => s.intersects_ray(&self.pose, &ray, 1.0),
        }
    }
}

mod index;
pub use index::BoxIndex;

#[cfg(test)]
mod tests;
