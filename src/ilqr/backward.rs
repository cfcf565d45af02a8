//! The backward pass: Q-function expansion, regularised gains and value function, on the
//! Jacobians' nonzeros. A general path for any size and fixed-size kernels for 1-4 stacked
//! unicycles (`nx, nu` = 4, 2 to 16, 8), multiversioned, with the same bits.

use nalgebra::DMatrix;

use super::linalg::{axpy, cholesky_in_place, cholesky_solve, cols, cols_mut};
use super::{Cost, Dynamics, Workspace};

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

/// One backward pass: gains into the workspace; returns the norm of dJ/dU, or `None`
/// when the regularised Q_uu is not positive definite.
///
/// Layout: every `nx x nu` quantity (Q_ux', K', M') is stored transposed, column-major, so
/// that the O(nx^2 nu) work is contiguous AXPYs over columns of length `nx`.
pub(super) fn backward<D: Dynamics, C: Cost>(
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
pub(super) fn backward_general<D: Dynamics, C: Cost>(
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
