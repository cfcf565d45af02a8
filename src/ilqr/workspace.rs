//! The [`Workspace`]: every buffer of a solve, allocated once per problem size and reused.

use nalgebra::{DMatrix, DVector};

use super::StageDerivatives;

/// Buffers for problems of one size, allocated once and reused across solves.
pub struct Workspace {
    /// The sizes this workspace fits: state, control, horizon (steps).
    pub(super) nx: usize,
    pub(super) nu: usize,
    pub(super) horizon: usize,
    /// States `x_0..x_T`, flattened.
    pub xs: Vec<f64>,
    /// Controls `u_0..u_{T-1}`, flattened.
    pub us: Vec<f64>,
    /// The line search's trial trajectory (swapped with `xs`, `us` when accepted).
    pub(super) new_xs: Vec<f64>,
    pub(super) new_us: Vec<f64>,
    /// Feedforward gains `k_t` (`nu`), flattened over t.
    pub(super) gains_k: Vec<f64>,
    /// Feedback gains `K_t'` (`nx x nu`, column-major), flattened over t.
    pub(super) gains_kt: Vec<f64>,
    /// Dense Jacobians `f_x`, `f_u`, for dynamics without
    /// [`Dynamics::jacobian_nonzeros`](super::Dynamics::jacobian_nonzeros).
    pub(super) fx: DMatrix<f64>,
    pub(super) fu: DMatrix<f64>,
    /// The Jacobians' nonzeros `(row, col, value)`, column-major.
    pub(super) nz_fx: Vec<(usize, usize, f64)>,
    pub(super) nz_fu: Vec<(usize, usize, f64)>,
    /// The stage cost's derivatives at the current step.
    pub(super) d: StageDerivatives,
    /// Value gradient and Hessian (at `t + 1` until step `t` overwrites them).
    pub(super) vx: DVector<f64>,
    pub(super) vxx: DMatrix<f64>,
    /// Costates of the exact gradient at `t` and `t + 1`.
    pub(super) lam: DVector<f64>,
    pub(super) lam_next: DVector<f64>,
    /// Q-function gradient.
    pub(super) qx: DVector<f64>,
    pub(super) qu: DVector<f64>,
    /// `V_xx f_x` (`nx x nx`) and `V_xx f_u` (`nx x nu`).
    pub(super) vf: DMatrix<f64>,
    pub(super) vg: DMatrix<f64>,
    /// Q-function Hessian blocks `Q_xx`, `Q_uu`.
    pub(super) qxx: DMatrix<f64>,
    pub(super) quu: DMatrix<f64>,
    /// `(V_xx f_x)'`.
    pub(super) vft: DMatrix<f64>,
    /// `Q_ux'` (`nx x nu`).
    pub(super) quxt: DMatrix<f64>,
    /// Cholesky factor of `Q_uu + mu I`.
    pub(super) chol: DMatrix<f64>,
    /// `P = Q_ux' - mu K'` (`nx x nu`).
    pub(super) pt: DMatrix<f64>,
    /// `x - x_bar` in the trial rollout.
    pub(super) dx: Vec<f64>,
}

impl Workspace {
    /// Zeroed buffers for `nx` states, `nu` controls and `horizon` steps.
    pub fn new(nx: usize, nu: usize, horizon: usize) -> Self {
        let z = |r, c| DMatrix::zeros(r, c);
        Self {
            nx,
            nu,
            horizon,
            xs: vec![0.0; (horizon + 1) * nx],
            us: vec![0.0; horizon * nu],
            new_xs: vec![0.0; (horizon + 1) * nx],
            new_us: vec![0.0; horizon * nu],
            gains_k: vec![0.0; horizon * nu],
            gains_kt: vec![0.0; horizon * nx * nu],
            fx: z(nx, nx),
            fu: z(nx, nu),
            nz_fx: Vec::with_capacity(nx * nx),
            nz_fu: Vec::with_capacity(nx * nu),
            d: StageDerivatives {
                lx: DVector::zeros(nx),
                lu: DVector::zeros(nu),
                lxx: z(nx, nx),
                luu: z(nu, nu),
                lux: z(nu, nx),
            },
            vx: DVector::zeros(nx),
            vxx: z(nx, nx),
            lam: DVector::zeros(nx),
            lam_next: DVector::zeros(nx),
            qx: DVector::zeros(nx),
            qu: DVector::zeros(nu),
            vf: z(nx, nx),
            vg: z(nx, nu),
            qxx: z(nx, nx),
            quu: z(nu, nu),
            vft: z(nx, nx),
            quxt: z(nx, nu),
            chol: z(nu, nu),
            pt: z(nx, nu),
            dx: vec![0.0; nx],
        }
    }

    /// True when this workspace fits a problem of these sizes.
    pub fn fits(&self, nx: usize, nu: usize, horizon: usize) -> bool {
        self.nx == nx && self.nu == nu && self.horizon == horizon
    }

    /// The number of steps `T`.
    pub fn horizon(&self) -> usize {
        self.horizon
    }
    /// `x_t` of the last solve.
    pub fn state(&self, t: usize) -> &[f64] {
        &self.xs[t * self.nx..(t + 1) * self.nx]
    }
    /// `u_t` of the last solve.
    pub fn control(&self, t: usize) -> &[f64] {
        &self.us[t * self.nu..(t + 1) * self.nu]
    }
}
