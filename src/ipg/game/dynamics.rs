//! The game's dynamics: N stacked unicycles `(px, py, theta, v)` driven by `(a, w)`,
//! with their Jacobians (dense and sparse, from one source) and second derivatives.

use nalgebra::DMatrix;

use super::Game;
use crate::ilqr::Dynamics;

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
