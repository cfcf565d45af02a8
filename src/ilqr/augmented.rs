//! Hard constraints `c(t, x_t, u_t) <= 0` by an augmented-Lagrangian outer loop around
//! [`solve`](super::solve) (as the paper's predecessor used for agent distances,
//! obstacles and state bounds).
//!
//! Each outer iteration minimises `J + sum (max(0, lambda + rho c)^2 - lambda^2) / (2 rho)`
//! with iLQR (Gauss-Newton Hessian `rho grad c grad c'` on active terms), then updates
//! `lambda <- max(0, lambda + rho c)` and grows `rho` while the violation falls too slowly.

use std::cell::RefCell;

use nalgebra::{DMatrix, DVector};

use super::{Cost, Dynamics, Report, Settings, StageDerivatives, Status, Workspace, solve};

/// Inequality constraints per stage, with analytic Jacobians.
pub trait Constraints {
    /// Constraints per stage.
    fn count(&self) -> usize;
    /// Writes `c(t, x, u)` (feasible where `<= 0`).
    fn values(&self, t: usize, x: &[f64], u: &[f64], c: &mut [f64]);
    /// Writes `dc/dx` (`count x nx`) and `dc/du` (`count x nu`) into zeroed matrices.
    fn jacobians(
        &self,
        t: usize,
        x: &[f64],
        u: &[f64],
        cx: &mut DMatrix<f64>,
        cu: &mut DMatrix<f64>,
    );
}

/// Outer-loop settings.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AugmentedSettings {
    /// Outer iterations at most. Default 10.
    pub outer_iterations: usize,
    /// Initial penalty rho. Default 10.
    pub initial_penalty: f64,
    /// rho is multiplied by this when the violation did not fall by a quarter. Default 10.
    pub penalty_growth: f64,
    /// Largest rho. Default 1e8.
    pub max_penalty: f64,
    /// Done when every constraint is at most this (same units as `c`). Default 1e-3.
    pub tolerance: f64,
}

impl Default for AugmentedSettings {
    fn default() -> Self {
        Self {
            outer_iterations: 10,
            initial_penalty: 10.0,
            penalty_growth: 10.0,
            max_penalty: 1e8,
            tolerance: 1e-3,
        }
    }
}

/// The outcome of a constrained solve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AugmentedReport {
    /// The last inner solve (its `cost` includes the augmented terms).
    pub inner: Report,
    /// The original objective at the solution.
    pub cost: f64,
    /// Largest constraint value at the solution (<= tolerance when satisfied).
    pub max_violation: f64,
    /// Outer (multiplier) iterations run.
    pub outer_iterations: usize,
    /// Total iLQR iterations over all outer iterations.
    pub inner_iterations: usize,
}

struct Buffers {
    c: Vec<f64>,
    cx: DMatrix<f64>,
    cu: DMatrix<f64>,
}

/// The objective plus augmented-Lagrangian terms for fixed multipliers and penalty.
struct Augmented<'a, C, G> {
    cost: &'a C,
    cons: &'a G,
    lambda: &'a [f64],
    rho: f64,
    buf: RefCell<Buffers>,
}

impl<C: Cost, G: Constraints> Cost for Augmented<'_, C, G> {
    fn stage(&self, t: usize, x: &[f64], u: &[f64]) -> f64 {
        let m = self.cons.count();
        let mut b = self.buf.borrow_mut();
        self.cons.values(t, x, u, &mut b.c);
        let mut j = self.cost.stage(t, x, u);
        for k in 0..m {
            let l = self.lambda[t * m + k];
            let s = (l + self.rho * b.c[k]).max(0.0);
            j += (s * s - l * l) / (2.0 * self.rho);
        }
        j
    }

    fn stage_derivatives(&self, t: usize, x: &[f64], u: &[f64], d: &mut StageDerivatives) {
        self.cost.stage_derivatives(t, x, u, d);
        let m = self.cons.count();
        let mut guard = self.buf.borrow_mut();
        let b = &mut *guard;
        self.cons.values(t, x, u, &mut b.c);
        b.cx.fill(0.0);
        b.cu.fill(0.0);
        self.cons.jacobians(t, x, u, &mut b.cx, &mut b.cu);
        let (nx, nu) = (x.len(), u.len());
        for k in 0..m {
            let s = (self.lambda[t * m + k] + self.rho * b.c[k]).max(0.0);
            if s <= 0.0 {
                continue;
            }
            for i in 0..nx {
                d.lx[i] += s * b.cx[(k, i)];
                for j in 0..nx {
                    d.lxx[(i, j)] += self.rho * b.cx[(k, i)] * b.cx[(k, j)];
                }
            }
            for i in 0..nu {
                d.lu[i] += s * b.cu[(k, i)];
                for j in 0..nu {
                    d.luu[(i, j)] += self.rho * b.cu[(k, i)] * b.cu[(k, j)];
                }
                for j in 0..nx {
                    d.lux[(i, j)] += self.rho * b.cu[(k, i)] * b.cx[(k, j)];
                }
            }
        }
    }

    fn terminal(&self, x: &[f64]) -> f64 {
        self.cost.terminal(x)
    }

    fn terminal_derivatives(&self, x: &[f64], vx: &mut DVector<f64>, vxx: &mut DMatrix<f64>) {
        self.cost.terminal_derivatives(x, vx, vxx);
    }
}

/// Largest constraint value along the trajectory in `ws`.
fn max_violation<G: Constraints>(cons: &G, ws: &Workspace, c: &mut [f64]) -> f64 {
    let mut worst = f64::NEG_INFINITY;
    for t in 0..ws.horizon() {
        cons.values(t, ws.state(t), ws.control(t), c);
        worst = c.iter().copied().fold(worst, f64::max);
    }
    worst
}

/// Minimises the cost subject to `c <= 0` at every stage, from the controls in `ws.us`.
pub fn solve_constrained<D: Dynamics, C: Cost, G: Constraints>(
    dynamics: &D,
    cost: &C,
    cons: &G,
    x0: &[f64],
    settings: &Settings,
    al: &AugmentedSettings,
    ws: &mut Workspace,
) -> AugmentedReport {
    let (nx, nu) = (dynamics.state_dim(), dynamics.control_dim());
    let m = cons.count();
    let mut lambda = vec![0.0; ws.horizon() * m];
    let mut rho = al.initial_penalty;
    let mut c = vec![0.0; m];
    let mut last = f64::INFINITY;
    let mut out = AugmentedReport {
        inner: Report {
            status: Status::MaxIterations,
            cost: f64::NAN,
            iterations: 0,
            gradient_norm: f64::INFINITY,
        },
        cost: f64::NAN,
        max_violation: f64::INFINITY,
        outer_iterations: 0,
        inner_iterations: 0,
    };
    for outer in 0..al.outer_iterations.max(1) {
        let aug = Augmented {
            cost,
            cons,
            lambda: &lambda,
            rho,
            buf: RefCell::new(Buffers {
                c: vec![0.0; m],
                cx: DMatrix::zeros(m, nx),
                cu: DMatrix::zeros(m, nu),
            }),
        };
        out.inner = solve(dynamics, &aug, x0, settings, ws);
        out.inner_iterations += out.inner.iterations;
        out.outer_iterations = outer + 1;
        if out.inner.status == Status::NonFinite {
            break;
        }
        let v = max_violation(cons, ws, &mut c);
        out.max_violation = v;
        if v <= al.tolerance {
            break;
        }
        for t in 0..ws.horizon() {
            cons.values(t, ws.state(t), ws.control(t), &mut c);
            for k in 0..m {
                lambda[t * m + k] = (lambda[t * m + k] + rho * c[k]).max(0.0);
            }
        }
        if v > 0.25 * last {
            rho = (rho * al.penalty_growth).min(al.max_penalty);
        }
        last = v;
    }
    let mut xs = ws.xs.clone();
    out.cost = super::rollout(dynamics, cost, x0, &ws.us, &mut xs);
    out
}
