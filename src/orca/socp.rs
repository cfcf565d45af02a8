//! Velocity selection as a convex program on clarabel (the only module that uses it).
//!
//! Feasible case: minimise `||v - v_pref||^2` subject to the ORCA half-planes and the speed
//! cone `||v|| <= v_max` (and optionally a reachability cone `||v - v_now|| <= r`).
//! Infeasible case, the reference library's fallback as a linear program in `(v, t)`:
//! minimise the largest violation `t >= 0` of the agent lines, obstacle lines kept hard.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};

use super::lines::Line;
use crate::geometry::Vec2;

/// A cone `||v - centre|| <= radius` on the velocity.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Disc {
    /// Centre of the cone (m/s).
    pub centre: Vec2,
    /// Its radius (m/s).
    pub radius: f64,
}

/// Why clarabel gave no velocity.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SolveError {
    #[error("the half-planes and speed limits leave no velocity")]
    /// No velocity meets every constraint.
    Infeasible,
    #[error("clarabel stopped with status {0}")]
    /// Clarabel ended with another status than solved (the status's name).
    Status(String),
    #[error("clarabel rejected the problem: {0}")]
    /// Clarabel refused the problem (its message).
    Setup(String),
}

/// `refine`: iterative refinement of the KKT solves, clarabel's default. These systems are
/// tiny and well scaled (`P = 2I`, unit line normals), and clarabel judges convergence from
/// its own residuals, not from the refined solves: without refinement a crowd solve takes
/// the same iterations at four fifths of the time (dense Circle: 15.0 -> 11.8 ms per step),
/// and a solve that then ends short of the full tolerances is repeated with it.
fn settings(refine: bool) -> DefaultSettings<f64> {
    DefaultSettings {
        verbose: false,
        // Tight enough to agree with the exact 2-D programs to well below 1e-6.
        tol_gap_abs: 1e-10,
        tol_gap_rel: 1e-10,
        tol_feas: 1e-10,
        max_iter: 100,
        // So that a kept solver accepts new data of the same shape (SolverCache).
        presolve_enable: false,
        input_sparse_dropzeros: false,
        iterative_refinement_enable: refine,
        ..DefaultSettings::default()
    }
}

/// Rows of `A x <= b` for the lines, with an optional `-1` in the `t` column (3-variable
/// form) for the lines from `soft_from` on.
struct Rows {
    cols: [Vec<(usize, f64)>; 3],
    b: Vec<f64>,
}

impl Rows {
    fn new() -> Self {
        Self {
            cols: [Vec::new(), Vec::new(), Vec::new()],
            b: Vec::new(),
        }
    }
    fn push(&mut self, coeffs: [f64; 3], b: f64) {
        let r = self.b.len();
        for (c, &v) in coeffs.iter().enumerate() {
            if v != 0.0 {
                self.cols[c].push((r, v));
            }
        }
        self.b.push(b);
    }
    fn line(&mut self, l: &Line, t_coeff: f64) {
        // det(d, p - v) <= t  <=>  d.y vx - d.x vy - t <= d.y p.x - d.x p.y.
        // Both velocity entries are kept even when zero: the pattern then depends only on
        // the problem's shape, as a kept solver needs.
        let d = l.direction;
        let r = self.b.len();
        self.cols[0].push((r, d.y));
        self.cols[1].push((r, -d.x));
        if t_coeff != 0.0 {
            self.cols[2].push((r, t_coeff));
        }
        self.b.push(d.y * l.point.x - d.x * l.point.y);
    }
    /// `s = (radius, v - centre)` in the second-order cone.
    fn disc(&mut self, disc: &Disc) {
        self.push([0.0, 0.0, 0.0], disc.radius);
        self.push([-1.0, 0.0, 0.0], -disc.centre.x);
        self.push([0.0, -1.0, 0.0], -disc.centre.y);
    }
    /// The nonzero values in the order of [`Rows::matrix`] (column by column).
    fn values(&self, n: usize) -> Vec<f64> {
        self.cols[..n].iter().flatten().map(|&(_, v)| v).collect()
    }
    fn matrix(&self, n: usize) -> CscMatrix<f64> {
        let mut colptr = vec![0];
        let (mut rowval, mut nzval) = (Vec::new(), Vec::new());
        for col in &self.cols[..n] {
            for &(r, v) in col {
                rowval.push(r);
                nzval.push(v);
            }
            colptr.push(rowval.len());
        }
        CscMatrix::new(self.b.len(), n, colptr, rowval, nzval)
    }
}

/// The shape of a problem: which program, how many lines (of them obstacle lines, for the
/// fallback), with or without the reach cone. Equal shapes have equal sparsity patterns.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct ProblemShape {
    fallback: bool,
    lines: usize,
    obstacle_lines: usize,
    reach: bool,
}

/// Clarabel solvers kept for the shapes an agent met lately: a solve of a known shape
/// overwrites the data of the kept solver instead of setting one up (ordering, symbolic
/// factorisation, allocation: a fifth of a crowd solve). Clarabel keeps the first
/// problem's equilibration, so answers differ from a fresh solver's within the
/// tolerances; one cache per agent keeps every run deterministic.
#[derive(Default)]
pub struct SolverCache {
    kept: Vec<(ProblemShape, DefaultSolver<f64>)>,
}

impl SolverCache {
    /// At most this many shapes (an agent's line count changes slowly).
    const CAPACITY: usize = 8;

    /// Drops the cached solvers.
    pub fn clear(&mut self) {
        self.kept.clear();
    }
}

impl std::fmt::Debug for SolverCache {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SolverCache")
            .field("shapes", &self.kept.iter().map(|k| k.0).collect::<Vec<_>>())
            .finish()
    }
}

fn run(
    p: &CscMatrix<f64>,
    q: &[f64],
    rows: &Rows,
    n: usize,
    cones: &[SupportedConeT<f64>],
    shape: ProblemShape,
    cache: Option<&mut SolverCache>,
) -> Result<Vec<f64>, SolveError> {
    let mut fresh;
    let solver = match cache {
        Some(cache) => {
            let kept = cache.kept.iter().position(|k| k.0 == shape);
            // Equal shapes have equal patterns: only the values change.
            let updated = kept.is_some_and(|k| {
                let s = &mut cache.kept[k].1;
                s.update_q(&q.to_vec()).is_ok()
                    && s.update_A(&rows.values(n)).is_ok()
                    && s.update_b(&rows.b).is_ok()
            });
            let k = match kept {
                Some(k) if updated => k,
                _ => {
                    if let Some(k) = kept {
                        cache.kept.remove(k);
                    }
                    let a = rows.matrix(n);
                    let s = DefaultSolver::new(p, q, &a, &rows.b, cones, settings(false))
                        .map_err(|e| SolveError::Setup(format!("{e:?}")))?;
                    if cache.kept.len() == SolverCache::CAPACITY {
                        cache.kept.remove(0);
                    }
                    cache.kept.push((shape, s));
                    cache.kept.len() - 1
                }
            };
            &mut cache.kept[k].1
        }
        None => {
            let a = rows.matrix(n);
            fresh = DefaultSolver::new(p, q, &a, &rows.b, cones, settings(false))
                .map_err(|e| SolveError::Setup(format!("{e:?}")))?;
            &mut fresh
        }
    };
    solver.solve();
    if !matches!(
        solver.solution.status,
        SolverStatus::Solved | SolverStatus::PrimalInfeasible
    ) && solver.update_settings(settings(true)).is_ok()
    {
        // Short of the full tolerances (1 solve in 10 000 in a dense crowd): again, with
        // refined KKT solves.
        solver.solve();
        // Only mutable settings change, so going back cannot fail.
        let _ = solver.update_settings(settings(false));
    }
    let sol = &solver.solution;
    match sol.status {
        SolverStatus::Solved | SolverStatus::AlmostSolved
            if sol.x.iter().all(|x| x.is_finite()) =>
        {
            Ok(sol.x.clone())
        }
        SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
            Err(SolveError::Infeasible)
        }
        s => Err(SolveError::Status(format!("{s:?}"))),
    }
}

/// The velocity nearest `preferred` satisfying every line inside `speed` and `reach`.
pub fn nearest(
    lines: &[Line],
    speed: &Disc,
    reach: Option<&Disc>,
    preferred: Vec2,
    cache: Option<&mut SolverCache>,
) -> Result<Vec2, SolveError> {
    let mut rows = Rows::new();
    for l in lines {
        rows.line(l, 0.0);
    }
    let mut cones = vec![SupportedConeT::NonnegativeConeT(lines.len())];
    for d in std::iter::once(speed).chain(reach) {
        rows.disc(d);
        cones.push(SupportedConeT::SecondOrderConeT(3));
    }
    let p = CscMatrix::new(2, 2, vec![0, 1, 2], vec![0, 1], vec![2.0, 2.0]);
    let q = [-2.0 * preferred.x, -2.0 * preferred.y];
    let shape = ProblemShape {
        fallback: false,
        lines: lines.len(),
        obstacle_lines: 0,
        reach: reach.is_some(),
    };
    let x = run(&p, &q, &rows, 2, &cones, shape, cache)?;
    Ok(Vec2::new(x[0], x[1]))
}

/// The velocity inside `speed` and `reach` that keeps the first `n_obstacle` lines and
/// minimises the largest violation of the others; returns it and that violation.
pub fn least_violation(
    lines: &[Line],
    n_obstacle: usize,
    speed: &Disc,
    reach: Option<&Disc>,
    cache: Option<&mut SolverCache>,
) -> Result<(Vec2, f64), SolveError> {
    let mut rows = Rows::new();
    for (i, l) in lines.iter().enumerate() {
        rows.line(l, if i < n_obstacle { 0.0 } else { -1.0 });
    }
    rows.push([0.0, 0.0, -1.0], 0.0); // t >= 0
    let mut cones = vec![SupportedConeT::NonnegativeConeT(lines.len() + 1)];
    for d in std::iter::once(speed).chain(reach) {
        rows.disc(d);
        cones.push(SupportedConeT::SecondOrderConeT(3));
    }
    let p = CscMatrix::zeros((3, 3));
    let q = [0.0, 0.0, 1.0];
    let shape = ProblemShape {
        fallback: true,
        lines: lines.len(),
        obstacle_lines: n_obstacle,
        reach: reach.is_some(),
    };
    let x = run(&p, &q, &rows, 3, &cones, shape, cache)?;
    Ok((Vec2::new(x[0], x[1]), x[2]))
}
