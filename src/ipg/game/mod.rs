//! One imagined potential game: N unicycle agents stacked into a single optimal-control
//! problem (paper, Appendix B), as [`ilqr::Dynamics`] and [`ilqr::Cost`].
//!
//! Stage cost at `(x_t, u_t)`, summed over agents `i` and pairs `i < j`:
//! goal `(x_i-g_i)' Q_i (x_i-g_i)`, input `(u_i-r_i)' R_i (u_i-r_i)` (the reference
//! `r_i` zero unless predicted), pair safety `D (d_ij - d_safe)^2` when `d_ij < d_safe`,
//! reverse driving `B |v_i|` when `v_i < 0`, obstacles `W (sd - clearance)^2` when
//! `sd < clearance`, walls, and soft input/speed bounds. Terminal cost:
//! `(x_i-g_i)' Qf_i (x_i-g_i)`.
//!
//! Hessian blocks are made positive semidefinite: the pair block by clipping the
//! tangential eigenvalue (exact eigenvalue clipping of that 4x4 block), obstacles by
//! Gauss-Newton (which equals eigenvalue clipping for discs and boxes).
//!
//! [`ilqr::Dynamics`]: crate::ilqr::Dynamics
//! [`ilqr::Cost`]: crate::ilqr::Cost

// Index loops mirror the matrix formulas they implement.
#![allow(clippy::needless_range_loop)]

use nalgebra::{DMatrix, DVector};

use crate::geometry::{Vec2, wrap_angle};
use crate::ilqr::{Cost, StageDerivatives};

mod constraints;
mod dynamics;
mod obstacles;

pub use constraints::GameConstraints;
pub use obstacles::{ObstacleShape, ObstacleTerm, Walls};
use obstacles::{sign, wall_violations};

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
    /// Reference inputs `[a, w]` per stage: the input cost is `(u - u_ref)' R (u - u_ref)`,
    /// so a heavy `R` makes the agent drive as predicted (an agent known not to react,
    /// along its route). Stages past its end, and an empty list, have reference zero.
    pub u_ref: Vec<[f64; 2]>,
}

/// `u_i - u_ref_i(t)`: the inputs as the input cost sees them.
#[inline]
fn input_offset(a: &GameAgent, t: usize, ui: &[f64]) -> [f64; 2] {
    match a.u_ref.get(t) {
        Some(r) => [ui[0] - r[0], ui[1] - r[1]],
        None => [ui[0], ui[1]],
    }
}

/// Soft limits penalised as `W * max(0, |a| - a_max)^2` etc.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InputBounds {
    /// Largest `|a|` without penalty (m/s^2).
    pub a_max: f64,
    /// Largest `|w|` without penalty (rad/s).
    pub w_max: f64,
    /// Largest speed `v` without penalty (m/s).
    pub v_max: f64,
    /// Penalise `v < v_min` too (`None`: no lower speed bound).
    pub v_min: Option<f64>,
}

/// The centralized problem one ego agent imagines (the ego is agent 0 by convention).
#[derive(Debug, Clone, PartialEq)]
pub struct Game {
    /// Sampling time (s).
    pub dt: f64,
    /// The players; agent 0 is the ego.
    pub agents: Vec<GameAgent>,
    /// Pair safety weight D.
    pub pair_weight: f64,
    /// Safety distance d_safe (m).
    pub safety_distance: f64,
    /// Reverse-driving weight B.
    pub reverse_weight: f64,
    /// Penalised obstacles (every agent is kept clear of each).
    pub obstacles: Vec<ObstacleTerm>,
    /// Penalised straight walls, if any.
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
    /// Input cost of all agents.
    pub input: f64,
    /// Pair safety (D_term).
    pub safety: f64,
    /// Reverse driving.
    pub reverse: f64,
    /// Obstacle and wall penalties.
    pub obstacles: f64,
    /// Soft input and speed bounds.
    pub bounds: f64,
}

impl Game {
    /// The number of players.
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

    /// The stage cost at stage `t` split into terms.
    pub fn stage_terms(&self, t_stage: usize, x: &[f64], u: &[f64]) -> CostTerms {
        let mut t = CostTerms::default();
        for (i, a) in self.agents.iter().enumerate() {
            let xi = &x[4 * i..4 * i + 4];
            let ui = &u[2 * i..2 * i + 2];
            let g = Self::goal_cost(a, &a.q, xi);
            t.goal += g;
            if i == 0 {
                t.ego_goal += g;
            }
            let e = input_offset(a, t_stage, ui);
            t.input += a.r[0] * e[0] * e[0] + a.r[1] * e[1] * e[1];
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
            let s = self.stage_terms(t, &xs[t * nx..(t + 1) * nx], &us[t * nu..(t + 1) * nu]);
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

impl Cost for Game {
    /// The sum of [`Game::stage_terms`], bit for bit (same terms, same accumulation order),
    /// but without the diagnostics split, obstacle gradients, or zero-weight goal entries:
    /// this runs in every line-search trial.
    fn stage(&self, t: usize, x: &[f64], u: &[f64]) -> f64 {
        let (mut goal, mut input, mut safety) = (0.0, 0.0, 0.0);
        let (mut reverse, mut obstacles, mut bounds) = (0.0, 0.0, 0.0);
        for (i, a) in self.agents.iter().enumerate() {
            let xi = &x[4 * i..4 * i + 4];
            let ui = &u[2 * i..2 * i + 2];
            goal += Self::goal_cost_nonzero(a, &a.q, xi);
            let e = input_offset(a, t, ui);
            input += a.r[0] * e[0] * e[0] + a.r[1] * e[1] * e[1];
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

    fn stage_derivatives(&self, t: usize, x: &[f64], u: &[f64], d: &mut StageDerivatives) {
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
            let e = input_offset(a, t, ui);
            for k in 0..2 {
                d.lu[2 * i + k] += 2.0 * a.r[k] * e[k];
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

#[cfg(test)]
mod tests;
