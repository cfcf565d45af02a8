//! The problem's interface: the [`Dynamics`] and [`Cost`] traits (analytic derivatives, with
//! defaulted extras for sparse Jacobians and Newton steps) and the [`StageDerivatives`]
//! buffers a cost writes into.

use nalgebra::{DMatrix, DVector};

/// System dynamics `x_{t+1} = f(x_t, u_t)` with analytic Jacobians.
pub trait Dynamics {
    /// The state dimension `nx`.
    fn state_dim(&self) -> usize;
    /// The control dimension `nu`.
    fn control_dim(&self) -> usize;
    /// Writes `f(x, u)` into `next`.
    fn step(&self, x: &[f64], u: &[f64], next: &mut [f64]);
    /// Writes `df/dx` (`nx x nx`) and `df/du` (`nx x nu`) into zeroed matrices.
    fn jacobians(&self, x: &[f64], u: &[f64], fx: &mut DMatrix<f64>, fu: &mut DMatrix<f64>);
    /// Optionally pushes the Jacobians' nonzeros `(row, col, value)` in column-major order
    /// into the (cleared) lists and returns true; the default returns false and the solver
    /// scans [`Dynamics::jacobians`] instead. Sparse systems skip the dense pass this way.
    fn jacobian_nonzeros(
        &self,
        _x: &[f64],
        _u: &[f64],
        _fx: &mut Vec<(usize, usize, f64)>,
        _fu: &mut Vec<(usize, usize, f64)>,
    ) -> bool {
        false
    }
    /// Adds `sum_k w[k] * d2 f_k / dz2` (each next-state component's second derivatives
    /// over `z = (x, u)`, weighted by the value gradient `w` at the next step) into the
    /// `nx x nx`, `nu x nx` and `nu x nu` blocks. Only Newton iterations call it (see
    /// [`Settings::newton_switch`](super::Settings::newton_switch)); the default adds nothing, which keeps them
    /// Gauss-Newton in the dynamics.
    fn add_weighted_hessians(
        &self,
        _x: &[f64],
        _u: &[f64],
        _w: &[f64],
        _hxx: &mut DMatrix<f64>,
        _hux: &mut DMatrix<f64>,
        _huu: &mut DMatrix<f64>,
    ) {
    }
}

/// Derivatives of a stage cost at one `(x, u)`; buffers arrive zeroed.
pub struct StageDerivatives {
    /// `dl/dx` (`nx`).
    pub lx: DVector<f64>,
    /// `dl/du` (`nu`).
    pub lu: DVector<f64>,
    /// `d2l/dx2` (`nx x nx`). Must be positive semidefinite (project indefinite blocks).
    pub lxx: DMatrix<f64>,
    /// `d2l/du2` (`nu x nu`). Must be positive semidefinite.
    pub luu: DMatrix<f64>,
    /// `d2l/du dx` (`nu x nx`).
    pub lux: DMatrix<f64>,
}

/// An objective with analytic first and second derivatives.
pub trait Cost {
    /// Stage cost at step `t` (0-based, `t < T`).
    fn stage(&self, t: usize, x: &[f64], u: &[f64]) -> f64;
    /// Adds the stage cost's derivatives into `d` (zeroed).
    fn stage_derivatives(&self, t: usize, x: &[f64], u: &[f64], d: &mut StageDerivatives);
    /// Terminal cost at `x_T`.
    fn terminal(&self, x: &[f64]) -> f64;
    /// Adds the terminal gradient and PSD Hessian into `vx`, `vxx` (zeroed).
    fn terminal_derivatives(&self, x: &[f64], vx: &mut DVector<f64>, vxx: &mut DMatrix<f64>);
    /// Adds to `d.lxx`, `d.luu`, `d.lux` what [`Cost::stage_derivatives`] left out to keep
    /// them positive semidefinite, so that the sum is the exact Hessian. Only Newton
    /// iterations call it (see [`Settings::newton_switch`](super::Settings::newton_switch)). Default: nothing (the PSD
    /// Hessians were exact).
    fn stage_curvature(&self, _t: usize, _x: &[f64], _u: &[f64], _d: &mut StageDerivatives) {}
    /// [`Cost::stage_curvature`] for the terminal cost. Default: nothing.
    fn terminal_curvature(&self, _x: &[f64], _vxx: &mut DMatrix<f64>) {}
    /// True when every stage and terminal cost is `>= 0`. The line search then stops a
    /// trial rollout as soon as its partial sum reaches the current cost (such a trial
    /// is rejected anyway: the partial sums only grow), without changing any result.
    /// Default false.
    fn nonnegative(&self) -> bool {
        false
    }
}
