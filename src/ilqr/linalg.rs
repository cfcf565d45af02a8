//! Small dense kernels shared by the passes: AXPY, dot product, fixed-size column views
//! and an in-place Cholesky factorisation and solve (column-major, no fused multiply-add).

/// `y += a * x` on equal-length slices (the inner kernel of the backward pass; contiguous so
/// that it vectorises).
#[inline(always)]
pub(super) fn axpy(a: f64, x: &[f64], y: &mut [f64]) {
    for (o, xi) in y.iter_mut().zip(x) {
        *o += a * xi;
    }
}

#[inline(always)]
pub(super) fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// Columns of a column-major buffer holding `N`-row matrices.
#[inline(always)]
pub(super) fn cols<const N: usize>(m: &[f64]) -> &[[f64; N]] {
    m.as_chunks::<N>().0
}
#[inline(always)]
pub(super) fn cols_mut<const N: usize>(m: &mut [f64]) -> &mut [[f64; N]] {
    m.as_chunks_mut::<N>().0
}

/// Lower Cholesky factor in place of the column-major `n x n` matrix `a` (upper part
/// left as is). False if not positive definite.
#[inline(always)]
pub(super) fn cholesky_in_place(a: &mut [f64], n: usize) -> bool {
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
pub(super) fn cholesky_solve(l: &[f64], n: usize, b: &mut [f64]) {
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
