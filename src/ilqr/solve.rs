//! The solve loop: [`solve`] and the pausable [`Solve`] (backward pass, then the
//! backtracking line search, with the regularisation and Newton-switch bookkeeping).

use super::backward::backward;
use super::forward::{forward, rollout};
use super::{Cost, Dynamics, Report, Settings, Status, Workspace};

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
    /// Cost of the current trajectory (the one in the workspace's `xs`, `us`).
    j: f64,
    /// Regularisation added to the diagonal of `Q_uu`.
    mu: f64,
    /// Iterations started.
    iter: usize,
    /// The cost is nonnegative: trial rollouts stop once they reach `j`.
    early_exit: bool,
    /// The next backward pass takes the exact curvature (see [`Settings::newton_switch`]).
    newton: bool,
    /// The solve has ended; `report` is final.
    done: bool,
    /// The outcome so far.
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
