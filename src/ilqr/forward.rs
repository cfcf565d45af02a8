//! Forward passes: the plain [`rollout`] of a control sequence, and the
//! line search's trial rollout under the feedback policy (fixed sizes for 1-4 stacked
//! unicycles, same bits as the general path).

use super::linalg::{cols, dot};
use super::{Cost, Dynamics, Workspace};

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

/// Rolls out `u = u_bar + alpha k + K (x - x_bar)` into the `new_*` buffers; returns its cost,
/// or, for a nonnegative cost, a partial sum `>= bound` as soon as one reaches `bound` (the
/// rollout is then unfinished and must not be used).
pub(super) fn forward<D: Dynamics, C: Cost>(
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
pub(super) fn forward_sized<const NX: usize, const NU: usize, D: Dynamics, C: Cost>(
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
