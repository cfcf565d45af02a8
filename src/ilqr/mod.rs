//! Iterative LQR for discrete-time optimal control, generic over dynamics and cost.
//!
//! Minimises `J = sum_{t<T} l(t, x_t, u_t) + l_T(x_T)` subject to `x_{t+1} = f(x_t, u_t)`,
//! `x_0` given. Each iteration linearises the dynamics, takes the cost's gradient and
//! (positive semidefinite) Hessian blocks, solves the LQR backward pass with
//! Levenberg-Marquardt regularisation on `Q_uu`, and rolls out with a backtracking line
//! search (alpha = 1, 1/2, ...) that accepts any decrease. Near a minimum (see
//! [`Settings::newton_switch`]) the backward pass also takes the curvature the PSD model
//! leaves out and the dynamics' second derivatives (DDP), so that convergence turns from
//! linear to quadratic; a Newton `Q_uu` that is not positive definite falls back to the
//! PSD model for that iteration.
//!
//! Knows nothing of games or agents. [`solve`] allocates nothing (buffers live in a
//! [`Workspace`]); the Jacobians' zero pattern is exploited (the stacked unicycles of a
//! game are sparse, see [`Dynamics::jacobian_nonzeros`]), the backward pass works on
//! contiguous columns, is specialised for the common sizes and compiled also for AVX2
//! (chosen at run time, same bits: no fused multiply-add, no reassociation). [`solve_constrained`] adds hard constraints by an augmented-Lagrangian
//! outer loop.

// Index loops mirror the matrix formulas they implement.
#![allow(clippy::needless_range_loop)]

mod augmented;

pub use augmented::{AugmentedReport, AugmentedSettings, Constraints, solve_constrained};

use nalgebra::{DMatrix, DVector};

/// System dynamics `x_{t+1} = f(x_t, u_t)` with analytic Jacobians.
pub trait Dynamics {
    fn state_dim(&self) -> usize;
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
    /// [`Settings::newton_switch`]); the default adds nothing, which keeps them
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
    pub lx: DVector<f64>,
    pub lu: DVector<f64>,
    /// Must be positive semidefinite (project indefinite blocks).
    pub lxx: DMatrix<f64>,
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
    /// iterations call it (see [`Settings::newton_switch`]). Default: nothing (the PSD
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

/// Solver settings.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Settings {
    /// Iteration limit. Default 100.
    pub max_iterations: usize,
    /// Stop when the 2-norm of dJ/dU falls below this. Default 1e-4.
    pub gradient_tolerance: f64,
    /// Stop when an accepted step lowers the cost by less than this fraction. Default 1e-12.
    pub relative_tolerance: f64,
    /// Line-search halvings tried (alpha down to 2^-n). Default 14.
    pub line_search_halvings: u32,
    /// Initial regularisation added to Q_uu. Default 1e-6.
    pub initial_regularization: f64,
    /// Give up when the regularisation exceeds this. Default 1e8.
    pub max_regularization: f64,
    /// Newton steps near a minimum: once an accepted full step (alpha = 1) lowers the
    /// cost by less than this fraction, the next backward pass also takes the curvature
    /// that the positive semidefinite (Gauss-Newton) model leaves out
    /// ([`Cost::stage_curvature`], [`Dynamics::add_weighted_hessians`]), so that the
    /// linear convergence of iLQR becomes quadratic (DDP). When that `Q_uu` is not
    /// positive definite, the iteration falls back to the Gauss-Newton model; any step
    /// shorter than alpha = 1 returns to it too. 0 = Gauss-Newton only. Default 1e-2.
    pub newton_switch: f64,
}

impl Default for Settings {
    fn default() -> Self {
        Self {
            max_iterations: 100,
            gradient_tolerance: 1e-4,
            relative_tolerance: 1e-12,
            line_search_halvings: 14,
            initial_regularization: 1e-6,
            max_regularization: 1e8,
            newton_switch: 1e-2,
        }
    }
}

impl Settings {
    /// Checks every field; names the first bad one.
    pub fn validate(&self) -> Result<(), (&'static str, String)> {
        if self.max_iterations == 0 {
            return Err(("max_iterations", "must be at least 1".into()));
        }
        for (name, v) in [
            ("gradient_tolerance", self.gradient_tolerance),
            ("relative_tolerance", self.relative_tolerance),
            ("initial_regularization", self.initial_regularization),
            ("newton_switch", self.newton_switch),
        ] {
            if !(v >= 0.0) || !v.is_finite() {
                return Err((name, format!("must be finite and >= 0 (got {v})")));
            }
        }
        if !(self.max_regularization > self.initial_regularization) {
            return Err((
                "max_regularization",
                "must exceed initial_regularization".into(),
            ));
        }
        Ok(())
    }
}

/// How a solve ended. All but [`Status::NonFinite`] leave a usable trajectory.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Status {
    /// Gradient norm below tolerance.
    Converged,
    /// Cost change below the relative tolerance.
    Stalled,
    /// No step size lowered the cost even with the largest regularisation.
    LineSearchFailed,
    /// Iteration limit reached.
    MaxIterations,
    /// The initial rollout or a derivative was not finite.
    NonFinite,
}

impl Status {
    pub fn name(self) -> &'static str {
        match self {
            Status::Converged => "converged",
            Status::Stalled => "stalled",
            Status::LineSearchFailed => "line_search_failed",
            Status::MaxIterations => "max_iterations",
            Status::NonFinite => "non_finite",
        }
    }
}

/// The outcome of one solve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Report {
    pub status: Status,
    pub cost: f64,
    pub iterations: usize,
    pub gradient_norm: f64,
}

/// Buffers for problems of one size, allocated once and reused across solves.
pub struct Workspace {
    nx: usize,
    nu: usize,
    horizon: usize,
    /// States `x_0..x_T`, flattened.
    pub xs: Vec<f64>,
    /// Controls `u_0..u_{T-1}`, flattened.
    pub us: Vec<f64>,
    new_xs: Vec<f64>,
    new_us: Vec<f64>,
    gains_k: Vec<f64>,
    /// Feedback gains `K_t'` (`nx x nu`, column-major), flattened over t.
    gains_kt: Vec<f64>,
    fx: DMatrix<f64>,
    fu: DMatrix<f64>,
    nz_fx: Vec<(usize, usize, f64)>,
    nz_fu: Vec<(usize, usize, f64)>,
    d: StageDerivatives,
    vx: DVector<f64>,
    vxx: DMatrix<f64>,
    lam: DVector<f64>,
    lam_next: DVector<f64>,
    qx: DVector<f64>,
    qu: DVector<f64>,
    vf: DMatrix<f64>,
    vg: DMatrix<f64>,
    qxx: DMatrix<f64>,
    quu: DMatrix<f64>,
    vft: DMatrix<f64>,
    quxt: DMatrix<f64>,
    chol: DMatrix<f64>,
    pt: DMatrix<f64>,
    dx: Vec<f64>,
}

impl Workspace {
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

/// Total cost of controls `us` from `x0`, writing the rollout into `xs`.
pub fn rollout<D: Dynamics, C: Cost>(
    dynamics: &D,
    cost: &C,
    x0: &[f64],
    us: &[f64],
    xs: &mut [f64],
) -> f64 {
    let nx = dynamics.state_dim();
    let nu = dynamics.control_dim();
    let horizon = us.len() / nu;
    xs[..nx].copy_from_slice(x0);
    let mut j = 0.0;
    for t in 0..horizon {
        let (done, rest) = xs.split_at_mut((t + 1) * nx);
        let x = &done[t * nx..];
        let u = &us[t * nu..(t + 1) * nu];
        j += cost.stage(t, x, u);
        dynamics.step(x, u, &mut rest[..nx]);
    }
    j + cost.terminal(&xs[horizon * nx..(horizon + 1) * nx])
}

/// Solves from the controls already in `ws.us` (a warm start; zeros for a cold one).
/// On return `ws.xs`, `ws.us` hold the best trajectory found.
pub fn solve<D: Dynamics, C: Cost>(
    dynamics: &D,
    cost: &C,
    x0: &[f64],
    settings: &Settings,
    ws: &mut Workspace,
) -> Report {
    let mut s = Solve::start(dynamics, cost, x0, settings, ws);
    s.run(dynamics, cost, x0, settings, ws, settings.max_iterations);
    s.report()
}

/// A solve paused between iterations, so that a caller can run several in rounds and
/// stop some early. [`solve`] is [`Solve::start`] then [`Solve::run`] to the iteration
/// limit; a solve run in rounds of any length takes exactly the same steps.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Solve {
    j: f64,
    mu: f64,
    iter: usize,
    early_exit: bool,
    /// The next backward pass takes the exact curvature (see [`Settings::newton_switch`]).
    newton: bool,
    done: bool,
    report: Report,
}

impl Solve {
    /// Rolls out the controls in `ws.us`.
    pub fn start<D: Dynamics, C: Cost>(
        dynamics: &D,
        cost: &C,
        x0: &[f64],
        settings: &Settings,
        ws: &mut Workspace,
    ) -> Self {
        debug_assert!(ws.fits(dynamics.state_dim(), dynamics.control_dim(), ws.horizon));
        let j = rollout(dynamics, cost, x0, &ws.us, &mut ws.xs);
        let mut s = Solve {
            j,
            mu: settings.initial_regularization,
            iter: 0,
            early_exit: cost.nonnegative(),
            newton: false,
            done: false,
            report: Report {
                status: Status::MaxIterations,
                cost: j,
                iterations: 0,
                gradient_norm: f64::INFINITY,
            },
        };
        if !j.is_finite() {
            s.report.status = Status::NonFinite;
            s.done = true;
        }
        s
    }

    /// True once the solve has ended (any status, the iteration limit included).
    pub fn done(&self) -> bool {
        self.done
    }

    /// Ends a running solve as [`Status::Stalled`] (its caller judged the progress too slow).
    pub fn stop(&mut self) {
        if !self.done {
            self.done = true;
            self.report.status = Status::Stalled;
        }
    }

    /// The outcome so far (`MaxIterations` while running).
    pub fn report(&self) -> Report {
        self.report
    }

    /// Runs up to `n` more iterations (never past `settings.max_iterations`); returns
    /// [`Solve::done`]. `ws` must be the workspace the solve started in.
    pub fn run<D: Dynamics, C: Cost>(
        &mut self,
        dynamics: &D,
        cost: &C,
        x0: &[f64],
        settings: &Settings,
        ws: &mut Workspace,
        n: usize,
    ) -> bool {
        let end = self.iter.saturating_add(n).min(settings.max_iterations);
        while !self.done && self.iter < end {
            self.iterate(dynamics, cost, x0, settings, ws);
        }
        if self.iter >= settings.max_iterations {
            self.done = true;
        }
        self.done
    }

    /// One iteration: backward pass, then the line search.
    fn iterate<D: Dynamics, C: Cost>(
        &mut self,
        dynamics: &D,
        cost: &C,
        x0: &[f64],
        settings: &Settings,
        ws: &mut Workspace,
    ) {
        let iter = self.iter;
        self.iter += 1;
        let report = &mut self.report;
        // Backward pass (repeated with more regularisation if Q_uu is not positive definite;
        // a Newton pass first falls back to the Gauss-Newton model).
        let mut newton = std::mem::take(&mut self.newton);
        let grad = loop {
            match backward(dynamics, cost, ws, self.mu, newton) {
                Some(r) => break r,
                None if newton => newton = false,
                None => {
                    self.mu = (self.mu * 10.0).max(1e-6);
                    if self.mu > settings.max_regularization {
                        report.status = Status::LineSearchFailed;
                        self.done = true;
                        return;
                    }
                }
            }
        };
        report.gradient_norm = grad;
        if !grad.is_finite() {
            report.status = Status::NonFinite;
            self.done = true;
            return;
        }
        if grad < settings.gradient_tolerance {
            report.status = Status::Converged;
            self.done = true;
            return;
        }
        // Forward pass with backtracking.
        let j = self.j;
        let mut accepted = None;
        let mut alpha = 1.0;
        for _ in 0..=settings.line_search_halvings {
            let bound = if self.early_exit { j } else { f64::INFINITY };
            let jn = forward(dynamics, cost, x0, ws, alpha, bound);
            if jn.is_finite() && jn < j {
                accepted = Some(jn);
                break;
            }
            alpha *= 0.5;
        }
        match accepted {
            Some(jn) => {
                std::mem::swap(&mut ws.xs, &mut ws.new_xs);
                std::mem::swap(&mut ws.us, &mut ws.new_us);
                let rel = (j - jn) / j.abs().max(1e-12);
                self.j = jn;
                report.cost = jn;
                report.iterations = iter + 1;
                self.mu = (self.mu / 10.0).max(settings.initial_regularization);
                self.newton = alpha == 1.0 && rel < settings.newton_switch;
                if rel < settings.relative_tolerance {
                    report.status = Status::Stalled;
                    self.done = true;
                }
            }
            None => {
                report.iterations = iter + 1;
                self.mu *= 10.0;
                if self.mu > settings.max_regularization {
                    report.status = Status::LineSearchFailed;
                    self.done = true;
                }
            }
        }
    }
}

/// The nonzeros of `m` in column-major order.
pub fn nonzeros(m: &DMatrix<f64>, out: &mut Vec<(usize, usize, f64)>) {
    out.clear();
    for c in 0..m.ncols() {
        for r in 0..m.nrows() {
            let v = m[(r, c)];
            if v != 0.0 {
                out.push((r, c, v));
            }
        }
    }
}

/// `y += a * x` on equal-length slices (the inner kernel of the backward pass; contiguous so
/// that it vectorises).
#[inline(always)]
fn axpy(a: f64, x: &[f64], y: &mut [f64]) {
    for (o, xi) in y.iter_mut().zip(x) {
        *o += a * xi;
    }
}

/// One backward pass: gains into the workspace; returns the norm of dJ/dU, or `None`
/// when the regularised Q_uu is not positive definite.
///
/// Layout: every `nx x nu` quantity (Q_ux', K', M') is stored transposed, column-major, so
/// that the O(nx^2 nu) work is contiguous AXPYs over columns of length `nx`.
fn backward<D: Dynamics, C: Cost>(
    dynamics: &D,
    cost: &C,
    ws: &mut Workspace,
    mu: f64,
    newton: bool,
) -> Option<f64> {
    // Compile-time sizes for the games' common shapes (1-4 unicycles) let the compiler
    // keep columns in registers; other sizes take the general path (same bits).
    match (ws.nx, ws.nu) {
        (4, 2) => backward_fixed::<4, 2, D, C>(dynamics, cost, ws, mu, newton),
        (8, 4) => backward_fixed::<8, 4, D, C>(dynamics, cost, ws, mu, newton),
        (12, 6) => backward_fixed::<12, 6, D, C>(dynamics, cost, ws, mu, newton),
        (16, 8) => backward_fixed::<16, 8, D, C>(dynamics, cost, ws, mu, newton),
        _ => backward_general(dynamics, cost, ws, mu, newton),
    }
}

/// The start of every backward step at `t`: Jacobians (as nonzero lists), stage
/// derivatives (with the exact curvature for a Newton pass), the costate `lam_t` of the
/// exact gradient, and `Q_x`, `Q_u`. Returns `|dJ/du_t|^2`.
#[inline(always)]
fn expand_step<D: Dynamics, C: Cost>(
    dynamics: &D,
    cost: &C,
    ws: &mut Workspace,
    t: usize,
    newton: bool,
) -> f64 {
    let (nx, nu) = (ws.nx, ws.nu);
    let x = &ws.xs[t * nx..(t + 1) * nx];
    let u = &ws.us[t * nu..(t + 1) * nu];
    ws.nz_fx.clear();
    ws.nz_fu.clear();
    if !dynamics.jacobian_nonzeros(x, u, &mut ws.nz_fx, &mut ws.nz_fu) {
        ws.fx.as_mut_slice().fill(0.0);
        ws.fu.as_mut_slice().fill(0.0);
        dynamics.jacobians(x, u, &mut ws.fx, &mut ws.fu);
        nonzeros(&ws.fx, &mut ws.nz_fx);
        nonzeros(&ws.fu, &mut ws.nz_fu);
    }
    let d = &mut ws.d;
    d.lx.as_mut_slice().fill(0.0);
    d.lu.as_mut_slice().fill(0.0);
    d.lxx.as_mut_slice().fill(0.0);
    d.luu.as_mut_slice().fill(0.0);
    d.lux.as_mut_slice().fill(0.0);
    cost.stage_derivatives(t, x, u, d);
    if newton {
        // ws.vx is still V_x at t + 1: the weights of the dynamics' curvature.
        cost.stage_curvature(t, x, u, d);
        dynamics.add_weighted_hessians(x, u, ws.vx.as_slice(), &mut d.lxx, &mut d.lux, &mut d.luu);
    }

    // Costate of the exact gradient: lam_t = lx + fx' lam_{t+1}; g_t = lu + fu' lam_{t+1}.
    std::mem::swap(&mut ws.lam, &mut ws.lam_next);
    let (lam, lam_next) = (ws.lam.as_mut_slice(), ws.lam_next.as_slice());
    let qu = ws.qu.as_mut_slice();
    lam.copy_from_slice(d.lx.as_slice());
    qu.copy_from_slice(d.lu.as_slice()); // temporarily the gradient
    for &(r, c, v) in &ws.nz_fx {
        lam[c] += v * lam_next[r];
    }
    for &(r, c, v) in &ws.nz_fu {
        qu[c] += v * lam_next[r];
    }
    let grad2 = ws.qu.norm_squared();

    // Q-function expansion around the current trajectory.
    let (qx, qu, vx) = (ws.qx.as_mut_slice(), ws.qu.as_mut_slice(), ws.vx.as_slice());
    qx.copy_from_slice(d.lx.as_slice());
    qu.copy_from_slice(d.lu.as_slice());
    for &(r, c, v) in &ws.nz_fx {
        qx[c] += v * vx[r];
    }
    for &(r, c, v) in &ws.nz_fu {
        qu[c] += v * vx[r];
    }
    grad2
}

/// Starts the backward pass: `V_x`, `V_xx` and the costate from the terminal cost.
fn terminal_value<C: Cost>(cost: &C, ws: &mut Workspace, newton: bool) {
    let nx = ws.nx;
    ws.vx.as_mut_slice().fill(0.0);
    ws.vxx.as_mut_slice().fill(0.0);
    let x = &ws.xs[ws.horizon * nx..];
    cost.terminal_derivatives(x, &mut ws.vx, &mut ws.vxx);
    if newton {
        cost.terminal_curvature(x, &mut ws.vxx);
    }
    ws.lam.as_mut_slice().copy_from_slice(ws.vx.as_slice());
}

/// [`backward`] for any size.
fn backward_general<D: Dynamics, C: Cost>(
    dynamics: &D,
    cost: &C,
    ws: &mut Workspace,
    mu: f64,
    newton: bool,
) -> Option<f64> {
    let (nx, nu) = (ws.nx, ws.nu);
    let horizon = ws.horizon;
    terminal_value(cost, ws, newton);
    let mut grad2 = 0.0;
    for t in (0..horizon).rev() {
        grad2 += expand_step(dynamics, cost, ws, t, newton);
        // Qxx starts as lxx: take the buffer instead of copying it (expand_step zeroes
        // lxx again before the next step).
        std::mem::swap(&mut ws.qxx, &mut ws.d.lxx);
        let d = &ws.d;
        // VF = Vxx fx and VG = Vxx fu, column by column (Vxx symmetric: column r = row r);
        // then VF' = fx' Vxx, whose columns build Qxx = fx' Vxx fx and Qux' = fx' Vxx fu.
        let vxx = ws.vxx.as_slice();
        let vf = ws.vf.as_mut_slice();
        vf.fill(0.0);
        for &(r, c, v) in &ws.nz_fx {
            axpy(v, &vxx[r * nx..(r + 1) * nx], &mut vf[c * nx..(c + 1) * nx]);
        }
        let vg = ws.vg.as_mut_slice();
        vg.fill(0.0);
        for &(r, c, v) in &ws.nz_fu {
            axpy(v, &vxx[r * nx..(r + 1) * nx], &mut vg[c * nx..(c + 1) * nx]);
        }
        let vft = ws.vft.as_mut_slice();
        for j in 0..nx {
            for i in 0..nx {
                vft[i + j * nx] = vf[j + i * nx];
            }
        }
        let qxx = ws.qxx.as_mut_slice();
        for &(r, c, v) in &ws.nz_fx {
            axpy(
                v,
                &vft[r * nx..(r + 1) * nx],
                &mut qxx[c * nx..(c + 1) * nx],
            );
        }
        let quxt = ws.quxt.as_mut_slice();
        let lux = d.lux.as_slice();
        for l in 0..nu {
            for i in 0..nx {
                quxt[i + l * nx] = lux[l + i * nu];
            }
        }
        for &(r, c, v) in &ws.nz_fu {
            axpy(
                v,
                &vft[r * nx..(r + 1) * nx],
                &mut quxt[c * nx..(c + 1) * nx],
            );
        }
        // Quu = luu + fu' VG (nu x nu, small).
        ws.quu.as_mut_slice().copy_from_slice(d.luu.as_slice());
        let quu = ws.quu.as_mut_slice();
        for &(r, c, v) in &ws.nz_fu {
            for (o, a) in quu[c..]
                .iter_mut()
                .step_by(nu)
                .zip(vg[r..].iter().step_by(nx))
            {
                *o += v * a;
            }
        }

        // Gains: solve (Q_uu + mu I) [k K] = -[Q_u Q_ux] with the Cholesky factor L.
        ws.chol.as_mut_slice().copy_from_slice(ws.quu.as_slice());
        for i in 0..nu {
            ws.chol[(i, i)] += mu;
        }
        if !cholesky_in_place(ws.chol.as_mut_slice(), nu) {
            return None;
        }
        let k = &mut ws.gains_k[t * nu..(t + 1) * nu];
        for i in 0..nu {
            k[i] = -ws.qu[i];
        }
        cholesky_solve(ws.chol.as_slice(), nu, k);
        // K' (nx x nu): row i of K is column i of K'; substitution on whole columns.
        let l = ws.chol.as_slice();
        let kt = &mut ws.gains_kt[t * nx * nu..(t + 1) * nx * nu];
        for (o, a) in kt.iter_mut().zip(ws.quxt.as_slice()) {
            *o = -a;
        }
        for i in 0..nu {
            let (done, rest) = kt.split_at_mut(i * nx);
            let col = &mut rest[..nx];
            for kk in 0..i {
                axpy(-l[i + kk * nu], &done[kk * nx..(kk + 1) * nx], col);
            }
            let inv = 1.0 / l[i + i * nu];
            col.iter_mut().for_each(|c| *c *= inv);
        }
        for i in (0..nu).rev() {
            let (head, tail) = kt.split_at_mut((i + 1) * nx);
            let col = &mut head[i * nx..];
            for kk in i + 1..nu {
                let off = (kk - i - 1) * nx;
                axpy(-l[kk + i * nu], &tail[off..off + nx], col);
            }
            let inv = 1.0 / l[i + i * nu];
            col.iter_mut().for_each(|c| *c *= inv);
        }
        let kt = &ws.gains_kt[t * nx * nu..(t + 1) * nx * nu];
        let k = &ws.gains_k[t * nu..(t + 1) * nu];

        // Value function. With S = Quu + mu I, k = -S^-1 Qu and K = -S^-1 Qux, the exact
        // expansion Vx = Qx + K'Quu k + K'Qu + Qux'k, Vxx = Qxx + K'Quu K + K'Qux + Qux'K
        // simplifies (Quu k + Qu = -mu k, Quu K + Qux = -mu K) to
        // Vx = Qx + P k, Vxx = Qxx + P K with P = Qux' - mu K'.
        let p = ws.pt.as_mut_slice();
        for (o, (q, kv)) in p.iter_mut().zip(ws.quxt.as_slice().iter().zip(kt)) {
            *o = q - mu * kv;
        }
        let p = ws.pt.as_slice();
        ws.vx.as_mut_slice().copy_from_slice(ws.qx.as_slice());
        let vx = ws.vx.as_mut_slice();
        for c in 0..nu {
            axpy(k[c], &p[c * nx..(c + 1) * nx], vx);
        }
        // Upper triangle column by column (rows 0..=j), then mirrored: exactly symmetric.
        let qxx = ws.qxx.as_slice();
        let vxx = ws.vxx.as_mut_slice();
        for j in 0..nx {
            let col = &mut vxx[j * nx..j * nx + j + 1];
            col.copy_from_slice(&qxx[j * nx..j * nx + j + 1]);
            for c in 0..nu {
                let base = c * nx;
                axpy(kt[j + base], &p[base..base + j + 1], col);
            }
        }
        for j in 0..nx {
            for i in 0..j {
                vxx[j + i * nx] = vxx[i + j * nx];
            }
        }
    }
    Some(grad2.sqrt())
}

/// `dst[c] += v * src[r]` for every nonzero `(r, c, v)` in order, each run of one column
/// accumulated in registers (the same operations, in the same order, as one AXPY each).
#[inline(always)]
fn accumulate_columns<const N: usize>(
    nz: &[(usize, usize, f64)],
    src: &[[f64; N]],
    dst: &mut [[f64; N]],
) {
    let mut k = 0;
    while k < nz.len() {
        let c = nz[k].1;
        k = add_run(nz, k, src, &mut dst[c]);
    }
}

/// Adds `v * src[r]` into `acc` for the run of nonzeros of one column that starts at `k`
/// (in registers, written back once); returns where the next run starts.
#[inline(always)]
fn add_run<const N: usize>(
    nz: &[(usize, usize, f64)],
    mut k: usize,
    src: &[[f64; N]],
    out: &mut [f64; N],
) -> usize {
    let c = nz[k].1;
    let mut acc = *out;
    while k < nz.len() && nz[k].1 == c {
        let (r, _, v) = nz[k];
        let s = &src[r];
        for i in 0..N {
            acc[i] += v * s[i];
        }
        k += 1;
    }
    *out = acc;
    k
}

/// `dst = 0` then [`accumulate_columns`], without the separate zeroing pass: each column
/// is zeroed when its run starts (the same bits: every sum starts from +0.0).
#[inline(always)]
fn assign_columns<const N: usize>(
    nz: &[(usize, usize, f64)],
    src: &[[f64; N]],
    dst: &mut [[f64; N]],
) {
    let mut zeroed = 0; // columns below this hold their final start value
    let mut k = 0;
    while k < nz.len() {
        let c = nz[k].1;
        if c >= zeroed {
            dst[zeroed..=c].fill([0.0; N]);
            zeroed = c + 1;
        }
        k = add_run(nz, k, src, &mut dst[c]);
    }
    dst[zeroed..].fill([0.0; N]);
}

/// Columns of a column-major buffer holding `N`-row matrices.
#[inline(always)]
fn cols<const N: usize>(m: &[f64]) -> &[[f64; N]] {
    m.as_chunks::<N>().0
}
#[inline(always)]
fn cols_mut<const N: usize>(m: &mut [f64]) -> &mut [[f64; N]] {
    m.as_chunks_mut::<N>().0
}

/// [`backward_general`] with `nx = NX`, `nu = NU` known at compile time, on fixed-size
/// columns: every element goes through the same operations in the same order, so the
/// bits are the general path's (tested). Compiled also for AVX2 and chosen at run time:
/// the kernels are elementwise (no reassociation, no fused multiply-add), so every
/// version gives the same bits.
#[multiversion::multiversion(targets("x86_64+avx2", "aarch64+neon"))]
fn backward_fixed<const NX: usize, const NU: usize, D: Dynamics, C: Cost>(
    dynamics: &D,
    cost: &C,
    ws: &mut Workspace,
    mu: f64,
    newton: bool,
) -> Option<f64> {
    let horizon = ws.horizon;
    terminal_value(cost, ws, newton);
    let mut grad2 = 0.0;
    for t in (0..horizon).rev() {
        grad2 += expand_step(dynamics, cost, ws, t, newton);
        // Qxx starts as lxx: take the buffer instead of copying it (expand_step zeroes
        // lxx again before the next step).
        std::mem::swap(&mut ws.qxx, &mut ws.d.lxx);
        let d = &ws.d;
        // VF = Vxx fx, VG = Vxx fu (Vxx symmetric: column r = row r), VF' = fx' Vxx;
        // Qxx = lxx + fx' Vxx fx and Qux' = lux' + fx' Vxx fu from VF' columns.
        let vxx = cols::<NX>(ws.vxx.as_slice());
        let vf = cols_mut::<NX>(ws.vf.as_mut_slice());
        assign_columns(&ws.nz_fx, vxx, vf);
        let vg = cols_mut::<NX>(ws.vg.as_mut_slice());
        assign_columns(&ws.nz_fu, vxx, vg);
        let vft = cols_mut::<NX>(ws.vft.as_mut_slice());
        for j in 0..NX {
            for i in 0..NX {
                vft[j][i] = vf[i][j];
            }
        }
        let vft = cols::<NX>(ws.vft.as_slice());
        let qxx = cols_mut::<NX>(ws.qxx.as_mut_slice());
        accumulate_columns(&ws.nz_fx, vft, qxx);
        let quxt = cols_mut::<NX>(ws.quxt.as_mut_slice());
        let lux = d.lux.as_slice();
        for l in 0..NU {
            for i in 0..NX {
                quxt[l][i] = lux[l + i * NU];
            }
        }
        accumulate_columns(&ws.nz_fu, vft, quxt);
        // Quu = luu + fu' VG.
        let quu = cols_mut::<NU>(ws.quu.as_mut_slice());
        quu.copy_from_slice(cols::<NU>(d.luu.as_slice()));
        let vg = cols::<NX>(ws.vg.as_slice());
        for &(r, c, v) in &ws.nz_fu {
            for kk in 0..NU {
                quu[kk][c] += v * vg[kk][r];
            }
        }

        // Gains: solve (Q_uu + mu I) [k K] = -[Q_u Q_ux] with the Cholesky factor L.
        let chol = ws.chol.as_mut_slice();
        chol.copy_from_slice(ws.quu.as_slice());
        for i in 0..NU {
            chol[i + i * NU] += mu;
        }
        if !cholesky_in_place(chol, NU) {
            return None;
        }
        let l = cols::<NU>(ws.chol.as_slice());
        let k = &mut ws.gains_k[t * NU..(t + 1) * NU];
        for i in 0..NU {
            k[i] = -ws.qu[i];
        }
        cholesky_solve(ws.chol.as_slice(), NU, k);
        // K' (nx x nu): row i of K is column i of K'; substitution on whole columns.
        let kt = cols_mut::<NX>(&mut ws.gains_kt[t * NX * NU..(t + 1) * NX * NU]);
        let quxt = cols::<NX>(ws.quxt.as_slice());
        for i in 0..NU {
            let mut col = [0.0; NX];
            for r in 0..NX {
                col[r] = -quxt[i][r];
            }
            for kk in 0..i {
                let a = -l[kk][i];
                for r in 0..NX {
                    col[r] += a * kt[kk][r];
                }
            }
            let inv = 1.0 / l[i][i];
            for r in 0..NX {
                kt[i][r] = col[r] * inv;
            }
        }
        for i in (0..NU).rev() {
            let mut col = kt[i];
            for kk in i + 1..NU {
                let a = -l[i][kk];
                for r in 0..NX {
                    col[r] += a * kt[kk][r];
                }
            }
            let inv = 1.0 / l[i][i];
            for r in 0..NX {
                kt[i][r] = col[r] * inv;
            }
        }
        let kt = cols::<NX>(&ws.gains_kt[t * NX * NU..(t + 1) * NX * NU]);
        let k = &ws.gains_k[t * NU..(t + 1) * NU];

        // Value function: Vx = Qx + P k, Vxx = Qxx + P K with P = Qux' - mu K' (see
        // backward_general).
        let p = cols_mut::<NX>(ws.pt.as_mut_slice());
        for c in 0..NU {
            for i in 0..NX {
                p[c][i] = quxt[c][i] - mu * kt[c][i];
            }
        }
        let p = cols::<NX>(ws.pt.as_slice());
        let vx: &mut [f64; NX] = ws.vx.as_mut_slice().try_into().unwrap();
        vx.copy_from_slice(ws.qx.as_slice());
        let k: &[f64; NU] = k.try_into().unwrap();
        for c in 0..NU {
            for i in 0..NX {
                vx[i] += k[c] * p[c][i];
            }
        }
        // Whole columns (rows past the diagonal are overwritten below), then the upper
        // triangle mirrored: exactly symmetric.
        let qxx = cols::<NX>(ws.qxx.as_slice());
        let vxx = cols_mut::<NX>(ws.vxx.as_mut_slice());
        const { assert!(NX.is_multiple_of(4)) };
        for j in 0..NX {
            // Rows 0..=j, in whole blocks of four (a vector register).
            for b in 0..=j / 4 {
                let mut acc: [f64; 4] = qxx[j][4 * b..4 * b + 4].try_into().unwrap();
                for c in 0..NU {
                    let a = kt[c][j];
                    let pc: &[f64; 4] = p[c][4 * b..4 * b + 4].try_into().unwrap();
                    for q in 0..4 {
                        acc[q] += a * pc[q];
                    }
                }
                vxx[j][4 * b..4 * b + 4].copy_from_slice(&acc);
            }
        }
        for j in 0..NX {
            for i in 0..j {
                vxx[i][j] = vxx[j][i];
            }
        }
    }
    Some(grad2.sqrt())
}

#[inline(always)]
fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// Rolls out `u = u_bar + alpha k + K (x - x_bar)` into the `new_*` buffers; returns its cost,
/// or, for a nonnegative cost, a partial sum `>= bound` as soon as one reaches `bound` (the
/// rollout is then unfinished and must not be used).
fn forward<D: Dynamics, C: Cost>(
    dynamics: &D,
    cost: &C,
    x0: &[f64],
    ws: &mut Workspace,
    alpha: f64,
    bound: f64,
) -> f64 {
    match (ws.nx, ws.nu) {
        (4, 2) => forward_sized::<4, 2, D, C>(dynamics, cost, x0, ws, alpha, bound),
        (8, 4) => forward_sized::<8, 4, D, C>(dynamics, cost, x0, ws, alpha, bound),
        (12, 6) => forward_sized::<12, 6, D, C>(dynamics, cost, x0, ws, alpha, bound),
        (16, 8) => forward_sized::<16, 8, D, C>(dynamics, cost, x0, ws, alpha, bound),
        _ => forward_sized::<0, 0, D, C>(dynamics, cost, x0, ws, alpha, bound),
    }
}

/// [`forward`] with `nx = NX`, `nu = NU` known at compile time (`0, 0`: read from `ws`).
/// The feedback `K dx` is summed row by row in order from -0.0 (as `Iterator::sum`), the
/// sized version for all controls at once: the same bits, without one latency-bound
/// chain per control.
#[inline(always)]
fn forward_sized<const NX: usize, const NU: usize, D: Dynamics, C: Cost>(
    dynamics: &D,
    cost: &C,
    x0: &[f64],
    ws: &mut Workspace,
    alpha: f64,
    bound: f64,
) -> f64 {
    let (nx, nu) = if NX == 0 { (ws.nx, ws.nu) } else { (NX, NU) };
    let horizon = ws.horizon;
    ws.new_xs[..nx].copy_from_slice(x0);
    let mut j = 0.0;
    for t in 0..horizon {
        let (done, rest) = ws.new_xs.split_at_mut((t + 1) * nx);
        let x = &done[t * nx..];
        for i in 0..nx {
            ws.dx[i] = x[i] - ws.xs[t * nx + i];
        }
        let kt = &ws.gains_kt[t * nx * nu..(t + 1) * nx * nu];
        let u = &mut ws.new_us[t * nu..(t + 1) * nu];
        let ubar = &ws.us[t * nu..(t + 1) * nu];
        let k = &ws.gains_k[t * nu..(t + 1) * nu];
        if NX > 0 {
            let kt = cols::<NX>(kt);
            let dx = &ws.dx[..NX];
            let mut acc = [-0.0; NU];
            for r in 0..NX {
                for i in 0..NU {
                    acc[i] += kt[i][r] * dx[r];
                }
            }
            for i in 0..NU {
                u[i] = ubar[i] + alpha * k[i] + acc[i];
            }
        } else {
            for i in 0..nu {
                u[i] = ubar[i] + alpha * k[i] + dot(&kt[i * nx..(i + 1) * nx], &ws.dx);
            }
        }
        j += cost.stage(t, x, u);
        if j >= bound {
            return j;
        }
        dynamics.step(x, u, &mut rest[..nx]);
    }
    j + cost.terminal(&ws.new_xs[horizon * nx..])
}

/// Lower Cholesky factor in place of the column-major `n x n` matrix `a` (upper part
/// left as is). False if not positive definite.
#[inline(always)]
fn cholesky_in_place(a: &mut [f64], n: usize) -> bool {
    let a = &mut a[..n * n]; // (i, j) at i + j*n
    for j in 0..n {
        let mut d = a[j + j * n];
        for k in 0..j {
            d -= a[j + k * n] * a[j + k * n];
        }
        if !(d > 0.0) || !d.is_finite() {
            return false;
        }
        let d = d.sqrt();
        a[j + j * n] = d;
        for i in j + 1..n {
            let mut s = a[i + j * n];
            for k in 0..j {
                s -= a[i + k * n] * a[j + k * n];
            }
            a[i + j * n] = s / d;
        }
    }
    true
}

/// Solves `L L' x = b` in place with the factor from [`cholesky_in_place`].
#[inline(always)]
fn cholesky_solve(l: &[f64], n: usize, b: &mut [f64]) {
    let l = &l[..n * n];
    let b = &mut b[..n];
    for i in 0..n {
        let mut s = b[i];
        for k in 0..i {
            s -= l[i + k * n] * b[k];
        }
        b[i] = s / l[i + i * n];
    }
    // L' is upper triangular; row i of L' is column i of L (contiguous).
    for i in (0..n).rev() {
        let col = &l[i * n..(i + 1) * n];
        let s = b[i] - dot(&col[i + 1..], &b[i + 1..]);
        b[i] = s / col[i];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// x+ = A x + B u, cost x'Qx + u'Ru, terminal x'Qf x.
    struct Lq {
        a: DMatrix<f64>,
        b: DMatrix<f64>,
        q: DMatrix<f64>,
        r: DMatrix<f64>,
        qf: DMatrix<f64>,
    }

    impl Dynamics for Lq {
        fn state_dim(&self) -> usize {
            self.a.nrows()
        }
        fn control_dim(&self) -> usize {
            self.b.ncols()
        }
        fn step(&self, x: &[f64], u: &[f64], next: &mut [f64]) {
            let n =
                &self.a * DVector::from_column_slice(x) + &self.b * DVector::from_column_slice(u);
            next.copy_from_slice(n.as_slice());
        }
        fn jacobians(&self, _: &[f64], _: &[f64], fx: &mut DMatrix<f64>, fu: &mut DMatrix<f64>) {
            fx.copy_from(&self.a);
            fu.copy_from(&self.b);
        }
    }

    impl Cost for Lq {
        fn stage(&self, _: usize, x: &[f64], u: &[f64]) -> f64 {
            let x = DVector::from_column_slice(x);
            let u = DVector::from_column_slice(u);
            (x.transpose() * &self.q * &x)[0] + (u.transpose() * &self.r * &u)[0]
        }
        fn stage_derivatives(&self, _: usize, x: &[f64], u: &[f64], d: &mut StageDerivatives) {
            let x = DVector::from_column_slice(x);
            let u = DVector::from_column_slice(u);
            d.lx += 2.0 * &self.q * x;
            d.lu += 2.0 * &self.r * u;
            d.lxx += 2.0 * &self.q;
            d.luu += 2.0 * &self.r;
        }
        fn terminal(&self, x: &[f64]) -> f64 {
            let x = DVector::from_column_slice(x);
            (x.transpose() * &self.qf * &x)[0]
        }
        fn terminal_derivatives(&self, x: &[f64], vx: &mut DVector<f64>, vxx: &mut DMatrix<f64>) {
            *vx += 2.0 * &self.qf * DVector::from_column_slice(x);
            *vxx += 2.0 * &self.qf;
        }
    }

    #[test]
    fn linear_quadratic_problem_matches_closed_form_lqr() {
        let dt = 0.1;
        let p = Lq {
            a: DMatrix::from_row_slice(3, 3, &[1.0, dt, 0.0, 0.0, 1.0, dt, 0.0, 0.0, 1.0]),
            b: DMatrix::from_row_slice(3, 2, &[0.0, 0.0, 0.0, 0.1, dt, 0.0]),
            q: DMatrix::from_diagonal(&DVector::from_vec(vec![1.0, 0.5, 0.1])),
            r: DMatrix::from_diagonal(&DVector::from_vec(vec![0.3, 0.2])),
            qf: DMatrix::from_diagonal(&DVector::from_vec(vec![10.0, 5.0, 1.0])),
        };
        let horizon = 25;
        let x0 = [2.0, -1.0, 0.5];
        // Closed form: Riccati recursion P_T = Qf, K_t = (R + B'PB)^-1 B'PA.
        let mut pm = p.qf.clone();
        let mut gains = vec![DMatrix::zeros(2, 3); horizon];
        for t in (0..horizon).rev() {
            let bt_p = p.b.transpose() * &pm;
            let s = &p.r + &bt_p * &p.b;
            let k = s.clone().cholesky().unwrap().solve(&(&bt_p * &p.a));
            pm = &p.q + p.a.transpose() * &pm * (&p.a - &p.b * &k);
            pm = 0.5 * (&pm + pm.transpose());
            gains[t] = k;
        }
        let mut x = DVector::from_column_slice(&x0);
        let mut us_ref = Vec::new();
        for k in &gains {
            let u = -(k * &x);
            x = &p.a * &x + &p.b * &u;
            us_ref.extend_from_slice(u.as_slice());
        }
        let j_ref = (DVector::from_column_slice(&x0).transpose()
            * &pm
            * DVector::from_column_slice(&x0))[0];

        let mut ws = Workspace::new(3, 2, horizon);
        let exact = Settings {
            gradient_tolerance: 1e-10,
            initial_regularization: 0.0,
            ..Settings::default()
        };
        let r = solve(&p, &p, &x0, &exact, &mut ws);
        assert!(matches!(r.status, Status::Converged), "{r:?}");
        assert!(r.iterations <= 2, "LQ is solved in one Newton step: {r:?}");
        assert!(
            (r.cost - j_ref).abs() < 1e-9 * j_ref,
            "{} vs {j_ref}",
            r.cost
        );
        for (a, b) in ws.us.iter().zip(&us_ref) {
            assert!((a - b).abs() < 1e-9, "{a} vs {b}");
        }
    }

    /// A dense random LQ problem with a random trajectory in the workspace.
    fn random_problem(nx: usize, nu: usize, horizon: usize, seed: u64) -> (Lq, Workspace) {
        let mut state = seed;
        let mut next = move || {
            // xorshift: enough for test data.
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state % 2000) as f64 / 1000.0 - 1.0
        };
        let spd = |n: usize, next: &mut dyn FnMut() -> f64| {
            let m = DMatrix::from_fn(n, n, |_, _| next());
            &m * m.transpose() + DMatrix::identity(n, n) * 0.1
        };
        let a = DMatrix::identity(nx, nx) + DMatrix::from_fn(nx, nx, |_, _| 0.1 * next());
        let mut b = DMatrix::from_fn(nx, nu, |_, _| next());
        b[(0, 0)] = 0.0; // a structural zero, skipped by the nonzero lists
        let p = Lq {
            a,
            b,
            q: spd(nx, &mut next),
            r: spd(nu, &mut next),
            qf: spd(nx, &mut next),
        };
        let mut ws = Workspace::new(nx, nu, horizon);
        for u in ws.us.iter_mut() {
            *u = next();
        }
        let x0: Vec<f64> = (0..nx).map(|_| next()).collect();
        let us = ws.us.clone();
        rollout(&p, &p, &x0, &us, &mut ws.xs);
        (p, ws)
    }

    #[test]
    fn fixed_size_kernels_give_the_general_paths_bits() {
        for (nx, nu) in [(4, 2), (8, 4), (12, 6), (16, 8)] {
            let (p, mut ws) = random_problem(nx, nu, 7, 0x9e37 + nx as u64);
            let mut general = Workspace::new(nx, nu, 7);
            general.xs.copy_from_slice(&ws.xs);
            general.us.copy_from_slice(&ws.us);
            let mu = 1e-3;
            let newton = nx == 8; // no curvature in an LQ problem: the same either way
            let g1 = backward(&p, &p, &mut ws, mu, newton).unwrap();
            let g2 = backward_general(&p, &p, &mut general, mu, newton).unwrap();
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(g1.to_bits(), g2.to_bits(), "gradient norm, {nx}x{nu}");
            assert_eq!(bits(&ws.gains_k), bits(&general.gains_k), "k, {nx}x{nu}");
            assert_eq!(bits(&ws.gains_kt), bits(&general.gains_kt), "K, {nx}x{nu}");
            assert_eq!(bits(ws.vxx.as_slice()), bits(general.vxx.as_slice()));
            assert!(ws.gains_kt.iter().any(|&v| v != 0.0));
            let x0 = ws.xs[..nx].to_vec();
            let j1 = forward(&p, &p, &x0, &mut ws, 0.5, f64::INFINITY);
            let j2 = forward_sized::<0, 0, _, _>(&p, &p, &x0, &mut general, 0.5, f64::INFINITY);
            assert_eq!(j1.to_bits(), j2.to_bits(), "trial cost, {nx}x{nu}");
            assert_eq!(bits(&ws.new_us), bits(&general.new_us), "trial controls");
        }
    }

    #[test]
    fn cholesky_solves() {
        let a = DMatrix::from_row_slice(3, 3, &[4.0, 1.0, 0.5, 1.0, 3.0, 0.2, 0.5, 0.2, 2.0]);
        let mut l = a.clone();
        assert!(cholesky_in_place(l.as_mut_slice(), 3));
        let mut b = [1.0, 2.0, 3.0];
        cholesky_solve(l.as_slice(), 3, &mut b);
        let back = &a * DVector::from_column_slice(&b);
        assert!((back - DVector::from_vec(vec![1.0, 2.0, 3.0])).norm() < 1e-12);
        let mut bad = DMatrix::from_row_slice(2, 2, &[1.0, 2.0, 2.0, 1.0]);
        assert!(!cholesky_in_place(bad.as_mut_slice(), 2));
    }
}
