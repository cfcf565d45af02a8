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
//! (chosen at run time, same bits: no fused multiply-add, no reassociation).
//! [`solve_constrained`] adds hard constraints by an augmented-Lagrangian outer loop.
//!
//! Files: `traits` (the [`Dynamics`] and [`Cost`] traits), `settings` ([`Settings`],
//! [`Status`], [`Report`]), `workspace` ([`Workspace`]), `backward` (the backward pass,
//! general and fixed-size), `forward` ([`rollout`] and the line search's trial rollout),
//! `linalg` (shared small kernels), `solve` ([`solve`], [`Solve`]), `augmented`
//! ([`solve_constrained`]).

// Index loops mirror the matrix formulas they implement.
#![allow(clippy::needless_range_loop)]

mod augmented;
mod backward;
mod forward;
mod linalg;
mod settings;
mod solve;
mod traits;
mod workspace;

#[cfg(test)]
mod tests;

pub use augmented::{AugmentedReport, AugmentedSettings, Constraints, solve_constrained};
pub use backward::nonzeros;
pub use forward::rollout;
pub use settings::{Report, Settings, Status};
pub use solve::{Solve, solve};
pub use traits::{Cost, Dynamics, StageDerivatives};
pub use workspace::Workspace;
