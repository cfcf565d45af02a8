//! One imagined potential game: N unicycle agents stacked into a single optimal-control
//! problem (paper, Appendix B), as [`ilqr::Dynamics`] and [`ilqr::Cost`].
//!
//! Stage cost at `(x_t, u_t)`, summed over agents `i` and pairs `i < j`:
//! goal `(x_i-g_i)' Q_i (x_i-g_i)`, input `u_i' R_i u_i`, pair safety
//! `D (d_ij - d_safe)^2` when `d_ij < d_safe`, reverse driving `B |v_i|` when `v_i < 0`,
//! obstacles `W (sd - clearance)^2` when `sd < clearance`, walls, and soft input/speed
//! bounds. Terminal cost: `(x_i-g_i)' Qf_i (x_i-g_i)`.
//!
//! Hessian blocks are made positive semidefinite: the pair block by clipping the
//! tangential eigenvalue (exact eigenvalue clipping of that 4x4 block), obstacles by
//! Gauss-Newton (which equals eigenvalue clipping for discs and boxes).

// Index loops mirror the matrix formulas they implement.
#![allow(clippy::needless_range_loop)]

use nalgebra::{DMatrix, DVector};

use crate::geometry::{Shape, Vec2, wrap_angle};
use crate::ilqr::{Cost, Dynamics, StageDerivatives};

/// Per-agent data of a game.
#[derive(Debug, Clone, PartialEq)]
pub struct GameAgent {
    /// Initial state `[px, py, theta, v]`.
    pub x0: [f64; 4],
    /// Goal state `[px, py, theta, v]`.
    pub goal: [f64; 4],
    /// Stage state weights (diagonal of Q).
    pub q: [f64; 4],
    /// Input weights (diagonal of R) for `[a, w]`.
    pub r: [f64; 2],
    /// Terminal state weights.
    pub qf: [f64; 4],
    /// Soft bounds on this agent's inputs and speed.
    pub bounds: InputBounds,
}

/// Soft limits penalised as `W * max(0, |a| - a_max)^2` etc.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InputBounds {
    pub a_max: f64,
    pub w_max: f64,
    pub v_max: f64,
    /// Penalise `v < v_min` too (`None`: no lower speed bound).
    pub v_min: Option<f64>,
}

/// An obstacle as the game's cost sees it.
#[derive(Debug, Clone, PartialEq)]
pub enum ObstacleShape {
    Circle {
        center: Vec2,
        radius: f64,
    },
    /// A box with half extents, rotated by the angle whose cos/sin are given.
    Box {
        center: Vec2,
        half: Vec2,
        cos: f64,
        sin: f64,
    },
    /// A convex polygon, vertices counter-clockwise with outward edge normals.
    Polygon {
        vertices: Vec<Vec2>,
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

fn sign(x: f64) -> f64 {
    if x < 0.0 { -1.0 } else { 1.0 }
}

/// A penalised obstacle: `weight * (sd - clearance)^2` when `sd < clearance`.
#[derive(Debug, Clone, PartialEq)]
pub struct ObstacleTerm {
    pub shape: ObstacleShape,
    pub weight: f64,
    /// Distance from the agent's centre below which the penalty starts (m).
    pub clearance: f64,
}

/// Straight walls: `weight * max(0, (y_min + clearance) - py)^2` and the like.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Walls {
    pub x_min: Option<f64>,
    pub x_max: Option<f64>,
    pub y_min: Option<f64>,
    pub y_max: Option<f64>,
    pub weight: f64,
    pub clearance: f64,
}

/// The centralized problem one ego agent imagines (the ego is agent 0 by convention).
#[derive(Debug, Clone, PartialEq)]
pub struct Game {
    /// Sampling time (s).
    pub dt: f64,
    pub agents: Vec<GameAgent>,
    /// Pair safety weight D.
    pub pair_weight: f64,
    /// Safety distance d_safe (m).
    pub safety_distance: f64,
    /// Reverse-driving weight B.
    pub reverse_weight: f64,
    pub obstacles: Vec<ObstacleTerm>,
    pub walls: Option<Walls>,
    /// Weight W of the soft input and speed bounds.
    pub bounds_weight: f64,
}

/// The cost split into the paper's diagnostic terms, summed over a trajectory.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct CostTerms {
    /// Goal cost of agent 0 (stage and terminal).
    pub ego_goal: f64,
    /// Goal cost of all agents.
    pub goal: f64,
    pub input: f64,
    /// Pair safety (D_term).
    pub safety: f64,
    pub reverse: f64,
    pub obstacles: f64,
    pub bounds: f64,
}

impl Game {
    pub fn n(&self) -> usize {
        self.agents.len()
    }

    /// Stacked initial state.
    pub fn x0(&self) -> Vec<f64> {
        self.agents.iter().flat_map(|a| a.x0).collect()
    }

    fn goal_cost(a: &GameAgent, w: &[f64; 4], x: &[f64]) -> f64 {
        let mut c = 0.0;
        for k in 0..4 {
            let d = goal_diff(k, x[k], a.goal[k]);
            c += w[k] * d * d;
        }
        c
    }

    /// [`Game::goal_cost`] skipping zero weights (adding `0 * d^2 = +0` changes nothing for
    /// finite `d`; the angle wrap it saves is costly).
    #[inline]
    fn goal_cost_nonzero(a: &GameAgent, w: &[f64; 4], x: &[f64]) -> f64 {
        let mut c = 0.0;
        for k in 0..4 {
            if w[k] != 0.0 {
                let d = goal_diff(k, x[k], a.goal[k]);
                c += w[k] * d * d;
            }
        }
        c
    }

    /// The stage cost split into terms.
    pub fn stage_terms(&self, x: &[f64], u: &[f64]) -> CostTerms {
        let mut t = CostTerms::default();
        for (i, a) in self.agents.iter().enumerate() {
            let xi = &x[4 * i..4 * i + 4];
            let ui = &u[2 * i..2 * i + 2];
            let g = Self::goal_cost(a, &a.q, xi);
            t.goal += g;
            if i == 0 {
                t.ego_goal += g;
            }
            t.input += a.r[0] * ui[0] * ui[0] + a.r[1] * ui[1] * ui[1];
            if xi[3] < 0.0 {
                t.reverse += -self.reverse_weight * xi[3];
            }
            let p = Vec2::new(xi[0], xi[1]);
            for o in &self.obstacles {
                let (sd, _) = o.shape.signed_distance(p);
                if sd < o.clearance {
                    t.obstacles += o.weight * (sd - o.clearance).powi(2);
                }
            }
            if let Some(w) = &self.walls {
                for (_, v) in wall_violations(w, xi[0], xi[1]) {
                    t.obstacles += w.weight * v * v;
                }
            }
            let b = &a.bounds;
            let va = (ui[0].abs() - b.a_max).max(0.0);
            let vw = (ui[1].abs() - b.w_max).max(0.0);
            let vv = (xi[3] - b.v_max).max(0.0);
            let vn = b.v_min.map_or(0.0, |m| (m - xi[3]).max(0.0));
            t.bounds += self.bounds_weight * (va * va + vw * vw + vv * vv + vn * vn);
        }
        for i in 0..self.n() {
            for j in i + 1..self.n() {
                let d =
                    ((x[4 * i] - x[4 * j]).powi(2) + (x[4 * i + 1] - x[4 * j + 1]).powi(2)).sqrt();
                if d < self.safety_distance {
                    t.safety += self.pair_weight * (d - self.safety_distance).powi(2);
                }
            }
        }
        t
    }

    /// Terms of a whole trajectory (`xs` of T+1 states, `us` of T controls).
    pub fn trajectory_terms(&self, xs: &[f64], us: &[f64]) -> CostTerms {
        let nx = 4 * self.n();
        let nu = 2 * self.n();
        let horizon = us.len() / nu;
        let mut sum = CostTerms::default();
        for t in 0..horizon {
            let s = self.stage_terms(&xs[t * nx..(t + 1) * nx], &us[t * nu..(t + 1) * nu]);
            sum.ego_goal += s.ego_goal;
            sum.goal += s.goal;
            sum.input += s.input;
            sum.safety += s.safety;
            sum.reverse += s.reverse;
            sum.obstacles += s.obstacles;
            sum.bounds += s.bounds;
        }
        let xt = &xs[horizon * nx..(horizon + 1) * nx];
        for (i, a) in self.agents.iter().enumerate() {
            let g = Self::goal_cost(a, &a.qf, &xt[4 * i..4 * i + 4]);
            sum.goal += g;
            if i == 0 {
                sum.ego_goal += g;
            }
        }
        sum
    }
}

fn goal_diff(k: usize, x: f64, g: f64) -> f64 {
    if k == 2 { wrap_angle(x - g) } else { x - g }
}

/// `(axis, v)` of each wall the point is too close to (axis 0 = x, 1 = y). The penalty is
/// `W v^2`; `v` is signed so that `dv / d coordinate = 1` for every wall.
fn wall_violations(w: &Walls, px: f64, py: f64) -> impl Iterator<Item = (usize, f64)> {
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

impl Dynamics for Game {
    fn state_dim(&self) -> usize {
        4 * self.n()
    }
    fn control_dim(&self) -> usize {
        2 * self.n()
    }
    fn step(&self, x: &[f64], u: &[f64], next: &mut [f64]) {
        let dt = self.dt;
        for i in 0..self.n() {
            let (px, py, th, v) = (x[4 * i], x[4 * i + 1], x[4 * i + 2], x[4 * i + 3]);
            let (s, c) = th.sin_cos();
            next[4 * i] = px + dt * v * c;
            next[4 * i + 1] = py + dt * v * s;
            next[4 * i + 2] = th + dt * u[2 * i + 1];
            next[4 * i + 3] = v + dt * u[2 * i];
        }
    }
    fn jacobians(&self, x: &[f64], _u: &[f64], fx: &mut DMatrix<f64>, fu: &mut DMatrix<f64>) {
        self.jacobian_entries(x, |r, c, v| fx[(r, c)] = v, |r, c, v| fu[(r, c)] = v);
    }

    /// Each unicycle's `px' = px + dt v cos(th)`, `py' = py + dt v sin(th)` curve in
    /// `(th, v)`; the rest of the dynamics is linear.
    fn add_weighted_hessians(
        &self,
        x: &[f64],
        _u: &[f64],
        w: &[f64],
        hxx: &mut DMatrix<f64>,
        _hux: &mut DMatrix<f64>,
        _huu: &mut DMatrix<f64>,
    ) {
        let dt = self.dt;
        for o in (0..x.len()).step_by(4) {
            let (th, v) = (x[o + 2], x[o + 3]);
            let (s, c) = th.sin_cos();
            let (wx, wy) = (w[o] * dt, w[o + 1] * dt);
            hxx[(o + 2, o + 2)] -= v * (wx * c + wy * s);
            let cross = wy * c - wx * s;
            hxx[(o + 2, o + 3)] += cross;
            hxx[(o + 3, o + 2)] += cross;
        }
    }

    fn jacobian_nonzeros(
        &self,
        x: &[f64],
        _u: &[f64],
        fx: &mut Vec<(usize, usize, f64)>,
        fu: &mut Vec<(usize, usize, f64)>,
    ) -> bool {
        self.jacobian_entries(
            x,
            |r, c, v| {
                if v != 0.0 {
                    fx.push((r, c, v));
                }
            },
            |r, c, v| {
                if v != 0.0 {
                    fu.push((r, c, v));
                }
            },
        );
        true
    }
}

impl Game {
    /// Every structurally nonzero entry of `df/dx` and `df/du`, in column-major order: the
    /// one source of both the dense and the sparse Jacobians.
    fn jacobian_entries(
        &self,
        x: &[f64],
        mut fx: impl FnMut(usize, usize, f64),
        mut fu: impl FnMut(usize, usize, f64),
    ) {
        let dt = self.dt;
        for i in 0..self.n() {
            let o = 4 * i;
            let (th, v) = (x[o + 2], x[o + 3]);
            let (s, c) = th.sin_cos();
            fx(o, o, 1.0);
            fx(o + 1, o + 1, 1.0);
            fx(o, o + 2, -dt * v * s);
            fx(o + 1, o + 2, dt * v * c);
            fx(o + 2, o + 2, 1.0);
            fx(o, o + 3, dt * c);
            fx(o + 1, o + 3, dt * s);
            fx(o + 3, o + 3, 1.0);
            fu(o + 3, 2 * i, dt);
            fu(o + 2, 2 * i + 1, dt);
        }
    }
}

impl Cost for Game {
    /// The sum of [`Game::stage_terms`], bit for bit (same terms, same accumulation order),
    /// but without the diagnostics split, obstacle gradients, or zero-weight goal entries:
    /// this runs in every line-search trial.
    fn stage(&self, _t: usize, x: &[f64], u: &[f64]) -> f64 {
        let (mut goal, mut input, mut safety) = (0.0, 0.0, 0.0);
        let (mut reverse, mut obstacles, mut bounds) = (0.0, 0.0, 0.0);
        for (i, a) in self.agents.iter().enumerate() {
            let xi = &x[4 * i..4 * i + 4];
            let ui = &u[2 * i..2 * i + 2];
            goal += Self::goal_cost_nonzero(a, &a.q, xi);
            input += a.r[0] * ui[0] * ui[0] + a.r[1] * ui[1] * ui[1];
            if xi[3] < 0.0 {
                reverse += -self.reverse_weight * xi[3];
            }
            let p = Vec2::new(xi[0], xi[1]);
            for o in &self.obstacles {
                if o.shape.clear_of(p, o.clearance) {
                    continue;
                }
                let sd = o.shape.signed_distance_value(p);
                if sd < o.clearance {
                    obstacles += o.weight * (sd - o.clearance).powi(2);
                }
            }
            if let Some(w) = &self.walls {
                for (_, v) in wall_violations(w, xi[0], xi[1]) {
                    obstacles += w.weight * v * v;
                }
            }
            let b = &a.bounds;
            let va = (ui[0].abs() - b.a_max).max(0.0);
            let vw = (ui[1].abs() - b.w_max).max(0.0);
            let vv = (xi[3] - b.v_max).max(0.0);
            let vn = b.v_min.map_or(0.0, |m| (m - xi[3]).max(0.0));
            bounds += self.bounds_weight * (va * va + vw * vw + vv * vv + vn * vn);
        }
        for i in 0..self.n() {
            for j in i + 1..self.n() {
                let d =
                    ((x[4 * i] - x[4 * j]).powi(2) + (x[4 * i + 1] - x[4 * j + 1]).powi(2)).sqrt();
                if d < self.safety_distance {
                    safety += self.pair_weight * (d - self.safety_distance).powi(2);
                }
            }
        }
        goal + input + safety + reverse + obstacles + bounds
    }

    fn nonnegative(&self) -> bool {
        // Every term is a weight times a square or times -v for v < 0.
        let w = |v: f64| v >= 0.0;
        self.agents
            .iter()
            .all(|a| a.q.iter().chain(&a.qf).chain(&a.r).all(|&v| w(v)))
            && w(self.pair_weight)
            && w(self.reverse_weight)
            && w(self.bounds_weight)
            && self.obstacles.iter().all(|o| w(o.weight))
            && self.walls.is_none_or(|wl| w(wl.weight))
    }

    fn stage_derivatives(&self, _t: usize, x: &[f64], u: &[f64], d: &mut StageDerivatives) {
        let bw = self.bounds_weight;
        for (i, a) in self.agents.iter().enumerate() {
            let o = 4 * i;
            let xi = &x[o..o + 4];
            let ui = &u[2 * i..2 * i + 2];
            for k in 0..4 {
                let diff = goal_diff(k, xi[k], a.goal[k]);
                d.lx[o + k] += 2.0 * a.q[k] * diff;
                d.lxx[(o + k, o + k)] += 2.0 * a.q[k];
            }
            for k in 0..2 {
                d.lu[2 * i + k] += 2.0 * a.r[k] * ui[k];
                d.luu[(2 * i + k, 2 * i + k)] += 2.0 * a.r[k];
            }
            if xi[3] < 0.0 {
                d.lx[o + 3] += -self.reverse_weight;
            }
            let p = Vec2::new(xi[0], xi[1]);
            for ob in &self.obstacles {
                if ob.shape.clear_of(p, ob.clearance) {
                    continue;
                }
                let (sd, g) = ob.shape.signed_distance(p);
                if sd < ob.clearance {
                    let e = sd - ob.clearance;
                    d.lx[o] += 2.0 * ob.weight * e * g.x;
                    d.lx[o + 1] += 2.0 * ob.weight * e * g.y;
                    let h = 2.0 * ob.weight;
                    d.lxx[(o, o)] += h * g.x * g.x;
                    d.lxx[(o, o + 1)] += h * g.x * g.y;
                    d.lxx[(o + 1, o)] += h * g.x * g.y;
                    d.lxx[(o + 1, o + 1)] += h * g.y * g.y;
                }
            }
            if let Some(w) = &self.walls {
                for (axis, v) in wall_violations(w, xi[0], xi[1]) {
                    d.lx[o + axis] += 2.0 * w.weight * v;
                    d.lxx[(o + axis, o + axis)] += 2.0 * w.weight;
                }
            }
            let b = &a.bounds;
            for (k, val, lim) in [(0, ui[0], b.a_max), (1, ui[1], b.w_max)] {
                let viol = val.abs() - lim;
                if viol > 0.0 {
                    d.lu[2 * i + k] += 2.0 * bw * viol * sign(val);
                    d.luu[(2 * i + k, 2 * i + k)] += 2.0 * bw;
                }
            }
            let vv = xi[3] - b.v_max;
            if vv > 0.0 {
                d.lx[o + 3] += 2.0 * bw * vv;
                d.lxx[(o + 3, o + 3)] += 2.0 * bw;
            }
            if let Some(m) = b.v_min {
                let vn = m - xi[3];
                if vn > 0.0 {
                    d.lx[o + 3] -= 2.0 * bw * vn;
                    d.lxx[(o + 3, o + 3)] += 2.0 * bw;
                }
            }
        }
        let (dw, ds) = (self.pair_weight, self.safety_distance);
        for i in 0..self.n() {
            for j in i + 1..self.n() {
                let (oi, oj) = (4 * i, 4 * j);
                let r = Vec2::new(x[oi] - x[oj], x[oi + 1] - x[oj + 1]);
                let dist = r.norm();
                if dist >= ds {
                    continue;
                }
                let n = if dist > 0.0 {
                    r / dist
                } else {
                    Vec2::new(1.0, 0.0)
                };
                let gcoef = 2.0 * dw * (dist - ds);
                d.lx[oi] += gcoef * n.x;
                d.lx[oi + 1] += gcoef * n.y;
                d.lx[oj] -= gcoef * n.x;
                d.lx[oj + 1] -= gcoef * n.y;
                // True block 2D[n n' + (d - ds)/d (I - n n')]: the tangential eigenvalue is
                // negative inside d_safe; clipping it leaves 2D n n'.
                let h = [
                    2.0 * dw * n.x * n.x,
                    2.0 * dw * n.x * n.y,
                    2.0 * dw * n.y * n.y,
                ];
                for (a, b, sgn) in [(oi, oi, 1.0), (oj, oj, 1.0), (oi, oj, -1.0), (oj, oi, -1.0)] {
                    d.lxx[(a, b)] += sgn * h[0];
                    d.lxx[(a, b + 1)] += sgn * h[1];
                    d.lxx[(a + 1, b)] += sgn * h[1];
                    d.lxx[(a + 1, b + 1)] += sgn * h[2];
                }
            }
        }
    }

    /// The curvature `stage_derivatives` clips: a pair inside `d_safe` has the tangential
    /// eigenvalue `2 D (d - d_safe) / d < 0`; an obstacle penalty has
    /// `2 W (sd - clearance)` times the signed distance's own curvature (round parts only).
    fn stage_curvature(&self, _t: usize, x: &[f64], _u: &[f64], d: &mut StageDerivatives) {
        for o in (0..x.len()).step_by(4) {
            let p = Vec2::new(x[o], x[o + 1]);
            for ob in &self.obstacles {
                if ob.shape.clear_of(p, ob.clearance) {
                    continue;
                }
                let (sd, _) = ob.shape.signed_distance(p);
                if sd < ob.clearance {
                    let f = 2.0 * ob.weight * (sd - ob.clearance);
                    let h = ob.shape.signed_distance_hessian(p);
                    d.lxx[(o, o)] += f * h[0];
                    d.lxx[(o, o + 1)] += f * h[1];
                    d.lxx[(o + 1, o)] += f * h[1];
                    d.lxx[(o + 1, o + 1)] += f * h[2];
                }
            }
        }
        let (dw, ds) = (self.pair_weight, self.safety_distance);
        for i in 0..self.n() {
            for j in i + 1..self.n() {
                let (oi, oj) = (4 * i, 4 * j);
                let r = Vec2::new(x[oi] - x[oj], x[oi + 1] - x[oj + 1]);
                let dist = r.norm();
                if dist >= ds || dist == 0.0 {
                    continue;
                }
                let n = r / dist;
                let f = 2.0 * dw * (dist - ds) / dist;
                let h = [f * (1.0 - n.x * n.x), -f * n.x * n.y, f * (1.0 - n.y * n.y)];
                for (a, b, sgn) in [(oi, oi, 1.0), (oj, oj, 1.0), (oi, oj, -1.0), (oj, oi, -1.0)] {
                    d.lxx[(a, b)] += sgn * h[0];
                    d.lxx[(a, b + 1)] += sgn * h[1];
                    d.lxx[(a + 1, b)] += sgn * h[1];
                    d.lxx[(a + 1, b + 1)] += sgn * h[2];
                }
            }
        }
    }

    fn terminal(&self, x: &[f64]) -> f64 {
        self.agents
            .iter()
            .enumerate()
            .map(|(i, a)| Self::goal_cost_nonzero(a, &a.qf, &x[4 * i..4 * i + 4]))
            .sum()
    }

    fn terminal_derivatives(&self, x: &[f64], vx: &mut DVector<f64>, vxx: &mut DMatrix<f64>) {
        for (i, a) in self.agents.iter().enumerate() {
            let o = 4 * i;
            for k in 0..4 {
                vx[o + k] += 2.0 * a.qf[k] * goal_diff(k, x[o + k], a.goal[k]);
                vxx[(o + k, o + k)] += 2.0 * a.qf[k];
            }
        }
    }
}

/// Hard versions of the game's safety terms, for the augmented-Lagrangian solver:
/// every pair at least `pair_distance` apart, every agent at least `obstacle_distance`
/// from every obstacle (centre to surface).
#[derive(Debug, Clone, Copy)]
pub struct GameConstraints<'a> {
    pub game: &'a Game,
    pub pair_distance: f64,
    pub obstacle_distance: f64,
}

impl GameConstraints<'_> {
    fn pairs(&self) -> usize {
        let n = self.game.n();
        n * (n - 1) / 2
    }
}

impl crate::ilqr::Constraints for GameConstraints<'_> {
    fn count(&self) -> usize {
        self.pairs() + self.game.n() * self.game.obstacles.len()
    }
    fn values(&self, _t: usize, x: &[f64], _u: &[f64], c: &mut [f64]) {
        let n = self.game.n();
        let mut k = 0;
        for i in 0..n {
            for j in i + 1..n {
                c[k] =
                    self.pair_distance - (x[4 * i] - x[4 * j]).hypot(x[4 * i + 1] - x[4 * j + 1]);
                k += 1;
            }
        }
        for i in 0..n {
            let p = Vec2::new(x[4 * i], x[4 * i + 1]);
            for o in &self.game.obstacles {
                c[k] = self.obstacle_distance - o.shape.signed_distance(p).0;
                k += 1;
            }
        }
    }
    fn jacobians(
        &self,
        _t: usize,
        x: &[f64],
        _u: &[f64],
        cx: &mut DMatrix<f64>,
        _cu: &mut DMatrix<f64>,
    ) {
        let n = self.game.n();
        let mut k = 0;
        for i in 0..n {
            for j in i + 1..n {
                let (dx, dy) = (x[4 * i] - x[4 * j], x[4 * i + 1] - x[4 * j + 1]);
                let d = dx.hypot(dy).max(1e-9);
                cx[(k, 4 * i)] = -dx / d;
                cx[(k, 4 * i + 1)] = -dy / d;
                cx[(k, 4 * j)] = dx / d;
                cx[(k, 4 * j + 1)] = dy / d;
                k += 1;
            }
        }
        for i in 0..n {
            let p = Vec2::new(x[4 * i], x[4 * i + 1]);
            for o in &self.game.obstacles {
                let (_, g) = o.shape.signed_distance(p);
                cx[(k, 4 * i)] = -g.x;
                cx[(k, 4 * i + 1)] = -g.y;
                k += 1;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ilqr::StageDerivatives;

    fn agent(x0: [f64; 4], goal: [f64; 4]) -> GameAgent {
        GameAgent {
            x0,
            goal,
            q: [0.01, 0.02, 0.03, 0.04],
            r: [1.0, 0.5],
            qf: [0.1, 0.1, 0.0, 0.0],
            bounds: InputBounds {
                a_max: 1.0,
                w_max: 1.0,
                v_max: 1.0,
                v_min: Some(-0.3),
            },
        }
    }

    fn base() -> Game {
        Game {
            dt: 0.1,
            agents: vec![
                agent([0.0, 0.0, 0.3, 1.3], [5.0, 1.0, 0.0, 0.0]),
                agent([0.7, 0.4, 2.0, -0.5], [-5.0, 0.0, 3.0, 0.0]),
                agent([0.2, -0.9, -1.0, 0.2], [0.0, 4.0, 1.0, 0.0]),
            ],
            pair_weight: 0.0,
            safety_distance: 1.5,
            reverse_weight: 0.0,
            obstacles: vec![],
            walls: None,
            bounds_weight: 0.0,
        }
    }

    const X: [f64; 12] = [
        0.0, 0.0, 0.3, 1.3, 0.7, 0.4, 2.0, -0.5, 0.2, -0.9, -1.0, 0.2,
    ];
    const U: [f64; 6] = [1.4, -0.2, -0.3, 1.6, 0.1, -1.2];

    fn analytic(g: &Game) -> StageDerivatives {
        let (nx, nu) = (12, 6);
        let mut d = StageDerivatives {
            lx: DVector::zeros(nx),
            lu: DVector::zeros(nu),
            lxx: DMatrix::zeros(nx, nx),
            luu: DMatrix::zeros(nu, nu),
            lux: DMatrix::zeros(nu, nx),
        };
        g.stage_derivatives(0, &X, &U, &mut d);
        d
    }

    /// Central differences of the stage cost over z = [x, u].
    fn numeric(g: &Game) -> (DVector<f64>, DMatrix<f64>) {
        let n = 18;
        let f = |z: &[f64]| g.stage(0, &z[..12], &z[12..]);
        let z0: Vec<f64> = X.iter().chain(U.iter()).copied().collect();
        let h = 1e-5;
        let mut grad = DVector::zeros(n);
        let mut hess = DMatrix::zeros(n, n);
        for i in 0..n {
            let mut zp = z0.clone();
            let mut zm = z0.clone();
            zp[i] += h;
            zm[i] -= h;
            grad[i] = (f(&zp) - f(&zm)) / (2.0 * h);
        }
        let h = 1e-4;
        for i in 0..n {
            for j in 0..n {
                let mut z = [z0.clone(), z0.clone(), z0.clone(), z0.clone()];
                z[0][i] += h;
                z[0][j] += h;
                z[1][i] += h;
                z[1][j] -= h;
                z[2][i] -= h;
                z[2][j] += h;
                z[3][i] -= h;
                z[3][j] -= h;
                hess[(i, j)] = (f(&z[0]) - f(&z[1]) - f(&z[2]) + f(&z[3])) / (4.0 * h * h);
            }
        }
        (grad, hess)
    }

    fn clip_psd(m: &DMatrix<f64>) -> DMatrix<f64> {
        let sym = 0.5 * (m + m.transpose());
        let e = sym.symmetric_eigen();
        let vals = e.eigenvalues.map(|v| v.max(0.0));
        &e.eigenvectors * DMatrix::from_diagonal(&vals) * e.eigenvectors.transpose()
    }

    fn check_gradient(name: &str, g: &Game) {
        let d = analytic(g);
        let (grad, _) = numeric(g);
        for i in 0..12 {
            assert!(
                (d.lx[i] - grad[i]).abs() < 1e-6,
                "{name}: lx[{i}] {} vs {}",
                d.lx[i],
                grad[i]
            );
        }
        for i in 0..6 {
            assert!((d.lu[i] - grad[12 + i]).abs() < 1e-6, "{name}: lu[{i}]");
        }
    }

    /// Gradient equals finite differences; Hessian equals the PSD-clipped FD Hessian.
    fn check(name: &str, g: &Game) {
        check_gradient(name, g);
        let d = analytic(g);
        let (_, hess) = numeric(g);
        let clipped = clip_psd(&hess);
        let mut full = DMatrix::zeros(18, 18);
        full.view_mut((0, 0), (12, 12)).copy_from(&d.lxx);
        full.view_mut((12, 12), (6, 6)).copy_from(&d.luu);
        full.view_mut((12, 0), (6, 12)).copy_from(&d.lux);
        full.view_mut((0, 12), (12, 6))
            .copy_from(&d.lux.transpose());
        let diff = (&full - &clipped).abs();
        let err = diff.max();
        let at = diff.iamax_full();
        assert!(
            err < 1e-3,
            "{name}: Hessian differs by {err} at {at:?}: {} vs {}",
            full[at],
            clipped[at]
        );
        assert!(
            full.clone().symmetric_eigen().eigenvalues.min() > -1e-9,
            "{name}: PSD"
        );
    }

    /// Obstacles near the test agents: round parts, sides and an agent inside a box.
    fn term_shapes() -> Vec<Shape> {
        vec![
            Shape::Circle {
                center: [0.6, 0.0],
                radius: 0.3,
            },
            Shape::Rectangle {
                center: [0.52, 0.5],
                size: [0.6, 0.4],
                angle: 0.0,
            },
            Shape::Rectangle {
                center: [0.4, -0.3],
                size: [0.5, 0.3],
                angle: 0.7,
            },
            // Agent 0 at the origin inside this box.
            Shape::Rectangle {
                center: [0.1, 0.05],
                size: [0.6, 0.5],
                angle: 0.3,
            },
            Shape::Polygon {
                vertices: vec![[0.3, -0.2], [0.9, 0.1], [0.4, 0.6]],
            },
            Shape::Polygon {
                vertices: vec![[-0.3, -0.3], [0.4, -0.2], [0.2, 0.4], [-0.2, 0.3]],
            },
        ]
    }

    /// The PSD Hessians plus `stage_curvature` equal the unclipped central-difference
    /// Hessian: the exact Hessian of Newton steps.
    fn check_exact(name: &str, g: &Game) {
        let mut d = analytic(g);
        g.stage_curvature(0, &X, &U, &mut d);
        let (_, hess) = numeric(g);
        let err = (&d.lxx - hess.view((0, 0), (12, 12))).abs().max();
        assert!(err < 1e-3, "{name}: exact lxx differs by {err}");
        let err = (&d.luu - hess.view((12, 12), (6, 6))).abs().max();
        assert!(err < 1e-3, "{name}: exact luu differs by {err}");
        let err = (&d.lux - hess.view((12, 0), (6, 12))).abs().max();
        assert!(err < 1e-3, "{name}: exact lux differs by {err}");
    }

    #[test]
    fn curvature_completes_the_exact_hessian_of_every_term() {
        let mut g = base();
        g.pair_weight = 40.0;
        g.reverse_weight = 10.0;
        g.bounds_weight = 10.0;
        // All three pairs inside d_safe, each with a negative tangential eigenvalue.
        check_exact("pairs", &g);
        let mut rounded_cases = 0;
        for s in term_shapes() {
            let mut g = base();
            g.obstacles.push(ObstacleTerm {
                shape: ObstacleShape::from_shape(&s),
                weight: 40.0,
                clearance: 0.5,
            });
            // Somewhere the curvature is not zero, so the check is not of a no-op.
            let rounded = (0..3).any(|i| {
                let p = Vec2::new(X[4 * i], X[4 * i + 1]);
                g.obstacles[0].shape.signed_distance(p).0 < 0.5
                    && g.obstacles[0].shape.signed_distance_hessian(p) != [0.0; 3]
            });
            check_exact(&format!("{s:?}"), &g);
            rounded_cases += usize::from(rounded);
        }
        assert!(
            rounded_cases >= 2,
            "round parts penalised in {rounded_cases} cases"
        );
    }

    /// Corner, vertex and circle curvature equal central differences of the signed
    /// distance's gradient; sides and interiors are straight.
    #[test]
    fn signed_distance_hessian_equals_differences_of_the_gradient() {
        let mut rounded = 0;
        for s in map_shapes() {
            let shape = ObstacleShape::from_shape(&s);
            for k in 0..400 {
                let f = k as f64;
                let p = Vec2::new(
                    0.5 + 2.5 * (0.37 * f).sin(),
                    0.5 + 2.5 * (0.23 * f + 1.0).cos(),
                );
                let h = 1e-6;
                let g = |q: Vec2| shape.signed_distance(q).1;
                let dx = (g(p + Vec2::new(h, 0.0)) - g(p - Vec2::new(h, 0.0))) / (2.0 * h);
                let dy = (g(p + Vec2::new(0.0, h)) - g(p - Vec2::new(0.0, h))) / (2.0 * h);
                // Skip points within 1e-4 of a feature boundary (the differences straddle it).
                let near_kink = (g(p + Vec2::new(1e-4, 1e-4)) - g(p)).norm() > 1e-2
                    || (g(p - Vec2::new(1e-4, 1e-4)) - g(p)).norm() > 1e-2;
                if near_kink {
                    continue;
                }
                let a = shape.signed_distance_hessian(p);
                if a != [0.0; 3] {
                    rounded += 1;
                }
                for (an, fd) in [(a[0], dx.x), (a[1], dx.y), (a[1], dy.x), (a[2], dy.y)] {
                    assert!((an - fd).abs() < 1e-5, "{s:?} at {p}: {a:?} vs {dx} {dy}");
                }
            }
        }
        assert!(rounded > 100, "round parts visited {rounded} times");
    }

    #[test]
    fn weighted_dynamics_hessians_equal_central_differences() {
        use crate::ilqr::Dynamics;
        let g = base();
        let x: Vec<f64> = X.to_vec();
        let u: Vec<f64> = U.to_vec();
        let (nx, nu) = (g.state_dim(), g.control_dim());
        let w: Vec<f64> = (0..nx).map(|k| 0.7 * k as f64 - 3.0).collect();
        let (mut hxx, mut hux, mut huu) = (
            DMatrix::zeros(nx, nx),
            DMatrix::zeros(nu, nx),
            DMatrix::zeros(nu, nu),
        );
        g.add_weighted_hessians(&x, &u, &w, &mut hxx, &mut hux, &mut huu);
        let wf = |z: &[f64]| {
            let mut n = vec![0.0; nx];
            g.step(&z[..nx], &z[nx..], &mut n);
            n.iter().zip(&w).map(|(a, b)| a * b).sum::<f64>()
        };
        let z0: Vec<f64> = x.iter().chain(&u).copied().collect();
        let h = 1e-4;
        let mut curved = 0;
        for i in 0..nx + nu {
            for j in 0..nx + nu {
                let mut z = [z0.clone(), z0.clone(), z0.clone(), z0.clone()];
                z[0][i] += h;
                z[0][j] += h;
                z[1][i] += h;
                z[1][j] -= h;
                z[2][i] -= h;
                z[2][j] += h;
                z[3][i] -= h;
                z[3][j] -= h;
                let fd = (wf(&z[0]) - wf(&z[1]) - wf(&z[2]) + wf(&z[3])) / (4.0 * h * h);
                let an = match (i < nx, j < nx) {
                    (true, true) => hxx[(i, j)],
                    (false, true) => hux[(i - nx, j)],
                    (true, false) => hux[(j - nx, i)],
                    (false, false) => huu[(i - nx, j - nx)],
                };
                assert!((an - fd).abs() < 1e-5, "({i}, {j}): {an} vs {fd}");
                if an != 0.0 {
                    curved += 1;
                }
            }
        }
        assert_eq!(curved, 3 * g.n(), "(th, th), (th, v), (v, th) per agent");
    }

    #[test]
    fn sparse_jacobians_equal_the_dense_ones() {
        use crate::ilqr::{Dynamics, nonzeros};
        let g = base();
        let x = g.x0();
        let u: Vec<f64> = (0..2 * g.n()).map(|k| 0.1 * k as f64 - 0.3).collect();
        let (nx, nu) = (g.state_dim(), g.control_dim());
        let (mut fx, mut fu) = (DMatrix::zeros(nx, nx), DMatrix::zeros(nx, nu));
        g.jacobians(&x, &u, &mut fx, &mut fu);
        let (mut dense_x, mut dense_u) = (Vec::new(), Vec::new());
        nonzeros(&fx, &mut dense_x);
        nonzeros(&fu, &mut dense_u);
        let (mut sx, mut su) = (Vec::new(), Vec::new());
        assert!(g.jacobian_nonzeros(&x, &u, &mut sx, &mut su));
        assert_eq!(sx, dense_x);
        assert_eq!(su, dense_u);
        assert!(sx.len() > nx, "the heading/speed couplings are present");
    }

    #[test]
    fn dynamics_jacobians_equal_central_differences() {
        use crate::ilqr::Dynamics;
        let g = base();
        let x = g.x0();
        let u: Vec<f64> = (0..2 * g.n()).map(|k| 0.1 * k as f64 - 0.3).collect();
        let (nx, nu) = (g.state_dim(), g.control_dim());
        let (mut fx, mut fu) = (DMatrix::zeros(nx, nx), DMatrix::zeros(nx, nu));
        g.jacobians(&x, &u, &mut fx, &mut fu);
        let h = 1e-6;
        let step = |x: &[f64], u: &[f64]| {
            let mut n = vec![0.0; nx];
            g.step(x, u, &mut n);
            n
        };
        for c in 0..nx + nu {
            let (mut xp, mut xm, mut up, mut um) = (x.clone(), x.clone(), u.clone(), u.clone());
            if c < nx {
                xp[c] += h;
                xm[c] -= h;
            } else {
                up[c - nx] += h;
                um[c - nx] -= h;
            }
            let (p, m) = (step(&xp, &up), step(&xm, &um));
            for r in 0..nx {
                let fd = (p[r] - m[r]) / (2.0 * h);
                let an = if c < nx { fx[(r, c)] } else { fu[(r, c - nx)] };
                assert!((fd - an).abs() < 1e-7, "d f{r} / d{c}: {an} vs {fd}");
            }
        }
    }

    /// The line search's stage cost is the diagnostics' sum, bit for bit, in every branch
    /// (pairs inside and outside d_safe, obstacles, walls, bounds, reversing).
    #[test]
    fn fast_stage_cost_equals_the_sum_of_the_terms() {
        let mut g = base();
        g.pair_weight = 40.0;
        g.reverse_weight = 10.0;
        g.bounds_weight = 10.0;
        g.agents[1].q[2] = 0.0;
        g.agents[2].qf = [0.0; 4];
        g.walls = Some(Walls {
            x_min: Some(-0.2),
            x_max: Some(1.0),
            y_min: Some(-1.2),
            y_max: Some(0.8),
            weight: 40.0,
            clearance: 0.5,
        });
        for s in [
            Shape::Circle {
                center: [0.6, 0.0],
                radius: 0.3,
            },
            Shape::Rectangle {
                center: [0.4, -0.3],
                size: [0.5, 0.3],
                angle: 0.7,
            },
            Shape::Polygon {
                vertices: vec![[0.3, -0.2], [0.9, 0.1], [0.4, 0.6]],
            },
        ] {
            g.obstacles.push(ObstacleTerm {
                shape: ObstacleShape::from_shape(&s),
                weight: 40.0,
                clearance: 0.5,
            });
        }
        assert!(g.nonnegative());
        for k in 0..200 {
            let f = k as f64;
            let x: Vec<f64> = X
                .iter()
                .enumerate()
                .map(|(i, v)| v + 0.8 * (0.37 * f + 1.3 * i as f64).sin())
                .collect();
            let u: Vec<f64> = U.iter().map(|v| v * (0.21 * f).cos() * 1.5).collect();
            let t = g.stage_terms(&x, &u);
            let sum = t.goal + t.input + t.safety + t.reverse + t.obstacles + t.bounds;
            assert_eq!(g.stage(0, &x, &u).to_bits(), sum.to_bits(), "sample {k}");
            let terms = g.trajectory_terms(&x, &[]);
            assert_eq!(g.terminal(&x).to_bits(), terms.goal.to_bits(), "sample {k}");
        }
        g.pair_weight = -1.0;
        assert!(!g.nonnegative());
    }

    /// A solve run in rounds (`Solve::run` a few iterations at a time, as the planner does
    /// to drop duplicate initialisations) takes exactly the steps of one whole `solve`.
    #[test]
    fn a_solve_in_rounds_is_the_same_solve() {
        use crate::ilqr::{Settings, Solve, Workspace, solve};
        let mut g = base();
        g.pair_weight = 40.0;
        g.reverse_weight = 10.0;
        g.bounds_weight = 10.0;
        let x0 = g.x0();
        let settings = Settings::default();
        let mut ws = Workspace::new(12, 6, 20);
        let whole = solve(&g, &g, &x0, &settings, &mut ws);
        assert!(whole.iterations > 7, "{whole:?}");
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        for round in [1, 2, 3, 7] {
            let mut w = Workspace::new(12, 6, 20);
            let mut s = Solve::start(&g, &g, &x0, &settings, &mut w);
            while !s.run(&g, &g, &x0, &settings, &mut w, round) {}
            assert_eq!(s.report(), whole, "rounds of {round}");
            assert_eq!(bits(&w.xs), bits(&ws.xs), "rounds of {round}");
            assert_eq!(bits(&w.us), bits(&ws.us), "rounds of {round}");
        }
    }

    #[test]
    fn goal_and_input_terms() {
        check("goal+input", &base());
    }

    #[test]
    fn pair_safety_term() {
        let mut g = base();
        g.pair_weight = 40.0;
        for a in &mut g.agents {
            a.q = [0.0; 4];
            a.r = [0.0; 2];
        }
        // All three pairs inside d_safe: clipping is per pair block, so only the
        // gradient can be compared with the clipped sum.
        check_gradient("pair (three pairs)", &g);
        // One pair inside d_safe.
        let mut g3 = base();
        g3.pair_weight = 40.0;
        g3.safety_distance = 0.85; // only the (0, 1) pair at 0.81 m is inside
        for a in &mut g3.agents {
            a.q = [0.0; 4];
            a.r = [0.0; 2];
        }
        check("pair", &g3);
    }

    #[test]
    fn reverse_and_bounds_terms() {
        let mut g = base();
        g.reverse_weight = 10.0;
        g.bounds_weight = 10.0;
        check("reverse+bounds", &g);
    }

    #[test]
    fn obstacle_terms_for_every_shape() {
        for s in &term_shapes() {
            let mut g = base();
            for a in &mut g.agents {
                a.q = [0.0; 4];
                a.r = [0.0; 2];
            }
            // Agents 1 and 2 keep only the obstacle term: clipping then acts on it alone.
            g.obstacles.push(ObstacleTerm {
                shape: ObstacleShape::from_shape(s),
                weight: 40.0,
                clearance: 0.5,
            });
            check(&format!("{s:?}"), &g);
        }
    }

    #[test]
    fn wall_terms() {
        let mut g = base();
        g.walls = Some(Walls {
            x_min: Some(-0.2),
            x_max: Some(1.0),
            y_min: Some(-1.2),
            y_max: Some(0.8),
            weight: 40.0,
            clearance: 0.5,
        });
        check("walls", &g);
    }

    /// One shape of each kind (the box rotated), for the geometry tests.
    fn map_shapes() -> Vec<Shape> {
        vec![
            Shape::Circle {
                center: [1.0, 2.0],
                radius: 0.7,
            },
            Shape::Rectangle {
                center: [0.5, -0.5],
                size: [2.0, 1.0],
                angle: 0.4,
            },
            Shape::Polygon {
                vertices: vec![[0.0, 0.0], [2.0, 0.5], [1.0, 2.0], [-0.5, 1.0]],
            },
        ]
    }

    #[test]
    fn signed_distance_matches_the_map_geometry() {
        use crate::geometry::Collider;
        for s in &map_shapes() {
            let o = ObstacleShape::from_shape(s);
            let c = Collider::new(s.clone()).unwrap();
            for k in 0..200 {
                let a = k as f64 * 0.731;
                let r = 0.05 * k as f64 % 3.0;
                let p = Vec2::new(0.7 + r * a.cos(), 0.6 + r * a.sin());
                let (sd, _) = o.signed_distance(p);
                assert!(
                    (sd - c.signed_distance(p)).abs() < 1e-9,
                    "{s:?} at {p:?}: {sd} vs {}",
                    c.signed_distance(p)
                );
            }
        }
    }

    #[test]
    fn clear_of_never_skips_a_penalised_point() {
        let mut shapes = map_shapes();
        // An axis-aligned wall of the standard hallway.
        shapes.push(Shape::Rectangle {
            center: [0.0, 1.55],
            size: [2.0, 1.9],
            angle: 0.0,
        });
        for s in &shapes {
            let o = ObstacleShape::from_shape(s);
            let (mut cleared, mut near) = (0, 0);
            for k in 0..4000 {
                let a = k as f64 * 0.731;
                let r = 0.0013 * k as f64 % 4.0;
                let p = Vec2::new(0.7 + r * a.cos(), 0.6 + r * a.sin());
                for limit in [0.05, 0.4, 0.45] {
                    let sd = o.signed_distance(p).0;
                    if o.clear_of(p, limit) {
                        cleared += 1;
                        assert!(sd >= limit, "{s:?} at {p:?}: cleared but sd {sd} < {limit}");
                    } else if sd < limit {
                        near += 1;
                    }
                }
            }
            // The bound is useful: it clears most far points, and the test saw both kinds.
            assert!(
                cleared > 1000 && near > 100,
                "{s:?}: {cleared} cleared, {near} near"
            );
        }
    }
}
