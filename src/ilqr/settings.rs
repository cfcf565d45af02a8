//! How a solve is set up and how it ended: [`Settings`] (one `Default`, [`Settings::validate`]),
//! the [`Status`] of a finished solve (a solve's outcome, not an error) and its [`Report`].

/// Solver settings. Every field has a default ([`Settings::default`]); check values from
/// outside with [`Settings::validate`].
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Settings {
    /// Iteration limit: backward passes (each followed by a line search) at most; at
    /// least 1. Default 100.
    pub max_iterations: usize,
    /// Converged when the 2-norm of dJ/dU (over all `T * nu` controls; cost units per
    /// control unit) falls below this; `>= 0`. Default 1e-4.
    pub gradient_tolerance: f64,
    /// Stalled when an accepted step lowers the cost by less than this fraction of it
    /// (dimensionless); `>= 0`. Default 1e-12.
    pub relative_tolerance: f64,
    /// Line-search halvings tried after the full step (alpha = 1, 1/2, ..., 2^-n).
    /// Default 14.
    pub line_search_halvings: u32,
    /// Levenberg-Marquardt regularisation `mu` added to the diagonal of `Q_uu` at the
    /// start, and its floor after accepted steps (units of `Q_uu`: cost per control unit
    /// squared); `>= 0`. Default 1e-6.
    pub initial_regularization: f64,
    /// Give up ([`Status::LineSearchFailed`]) when the regularisation, multiplied by 10
    /// after each failure, exceeds this; must exceed `initial_regularization`. Default 1e8.
    pub max_regularization: f64,
    /// Newton steps near a minimum: once an accepted full step (alpha = 1) lowers the
    /// cost by less than this fraction (dimensionless), the next backward pass also takes
    /// the curvature that the positive semidefinite (Gauss-Newton) model leaves out
    /// ([`Cost::stage_curvature`](super::Cost::stage_curvature),
    /// [`Dynamics::add_weighted_hessians`](super::Dynamics::add_weighted_hessians)), so
    /// that the linear convergence of iLQR becomes quadratic (DDP). When that `Q_uu` is
    /// not positive definite, the iteration falls back to the Gauss-Newton model; any step
    /// shorter than alpha = 1 returns to it too. 0 = Gauss-Newton only; `>= 0`.
    /// Default 1e-2.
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
    /// Checks every field; on failure names the first bad one and why.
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
    /// The snake_case name (as serialised).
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
    /// How it ended ([`Status::MaxIterations`] while a [`Solve`](super::Solve) runs).
    pub status: Status,
    /// Cost of the trajectory left in the workspace.
    pub cost: f64,
    /// Iterations that ran a line search (a backward pass that ends the solve is not
    /// counted).
    pub iterations: usize,
    /// 2-norm of dJ/dU from the last backward pass, at the trajectory it linearised;
    /// infinite before the first.
    pub gradient_norm: f64,
}
