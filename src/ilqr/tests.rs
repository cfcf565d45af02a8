//! Unit tests of the solver: closed-form LQR, fixed-size kernels against the general path
//! bit for bit, and the Cholesky kernels.

use nalgebra::{DMatrix, DVector};

use super::backward::{backward, backward_general};
use super::forward::{forward, forward_sized};
use super::linalg::{cholesky_in_place, cholesky_solve};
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
        let n = &self.a * DVector::from_column_slice(x) + &self.b * DVector::from_column_slice(u);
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
    let j_ref =
        (DVector::from_column_slice(&x0).transpose() * &pm * DVector::from_column_slice(&x0))[0];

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
