//! The static map: a rectangular boundary and obstacles.

use crate::geometry::{Aabb, Collider, Shape, ShapeError, Vec2};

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
    pub obstacles: Vec<Obstacle>,
}

impl Map {
    /// A map of `boundary` and `obstacles`.
    pub fn new(boundary: Aabb, obstacles: Vec<Obstacle>) -> Self {
        Self {
            boundary,
            obstacles,
        }
    }

    /// Smallest signed distance from `p` to any obstacle (m); `+inf` without obstacles.
    pub fn obstacle_distance(&self, p: Vec2) -> (f64, Option<usize>) {
        let mut best = (f64::INFINITY, None);
        for (i, o) in self.obstacles.iter().enumerate() {
            let d = o.signed_distance(p);
            if d < best.0 {
                best = (d, Some(i));
            }
        }
        best
    }

    /// Distance from `p` to the boundary's edge, positive inside (m).
    pub fn boundary_clearance(&self, p: Vec2) -> f64 {
        self.boundary.inner_clearance(p)
    }

    /// Smallest distance from any point of segment `a`-`b` to an obstacle or the boundary
    /// edge (m; <= 0 when it touches one).
    pub fn segment_clearance(&self, a: Vec2, b: Vec2) -> f64 {
        // The distance to the boundary's edge is concave along a segment: least at an end.
        let mut c = self.boundary_clearance(a).min(self.boundary_clearance(b));
        for o in &self.obstacles {
            c = c.min(o.segment_distance(a, b));
        }
        c
    }

    /// True when no obstacle touches the segment `a`-`b`.
    pub fn line_of_sight(&self, a: Vec2, b: Vec2) -> bool {
        !self.obstacles.iter().any(|o| o.blocks_segment(a, b))
    }
}
