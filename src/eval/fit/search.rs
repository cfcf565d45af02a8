//! The search: Nelder-Mead (argmin's) from several starts in the unit box, the starts in
//! parallel, each start's first simplex evaluated in parallel, every value cached so
//! that a point is simulated once. Successive halving: every start runs a few
//! iterations, then the better half (at least two) is restarted from its best point with a smaller
//! simplex for the rest of the iterations (a restarted simplex also escapes the
//! collapsed shapes Nelder-Mead falls into). Points outside the box are scored at the nearest
//! point inside plus a penalty that grows with the distance, which steers the simplex
//! back without a hard wall. Deterministic: the starts come from the seed, results are
//! gathered in start order, and the cache only saves work.

use std::collections::HashMap;
use std::sync::Mutex;

use argmin::core::{CostFunction, Error, Executor, State, TerminationReason, TerminationStatus};
use argmin::solver::neldermead::NelderMead;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Cost added per unit of distance outside the unit box (in the objective's unit, m).
const OUTSIDE_PENALTY: f64 = 1.0;
/// Edge of each start's first simplex, as a fraction of every range.
const SIMPLEX_EDGE: f64 = 0.15;
/// Iterations every start runs before the worse half is dropped.
const WARMUP_ITERATIONS: u64 = 8;
/// The cost of a point whose simulation failed or gave no number.
pub(super) const FAILED_COST: f64 = 1.0e6;

/// How a start's search ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StartStatus {
    /// The simplex's costs agree within the tolerance.
    Converged,
    /// The iteration limit came first.
    IterationLimit,
}

/// One start's search.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StartReport {
    /// The first point (parameter values).
    pub initial: Vec<f64>,
    /// The best point found (parameter values).
    pub best: Vec<f64>,
    /// Its cost.
    pub cost: f64,
    /// Nelder-Mead iterations.
    pub iterations: u64,
    /// How it ended.
    pub status: StartStatus,
    /// The best cost so far after each cost the search asked for (the first entry: the
    /// first simplex's best): the convergence curve.
    pub best_costs: Vec<f64>,
}

/// One evaluated point (parameter values, unclamped points mapped into the box).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Evaluation {
    /// The parameter values simulated.
    pub values: Vec<f64>,
    /// The objective there (m).
    pub cost: f64,
}

/// What a search is asked to do.
pub(super) struct Search<'a> {
    /// The objective at a point of the unit box (parameter values come from `to_values`).
    pub objective: &'a (dyn Fn(&[f64]) -> f64 + Sync),
    /// The given starts (unit-box points, e.g. the values the scene has).
    pub firsts: Vec<Vec<f64>>,
    /// Further starts drawn uniformly from the seed.
    pub random: usize,
    /// Iterations per start.
    pub iterations: u64,
    /// Stop a start when its simplex's costs have a standard deviation below this (m).
    pub tolerance: f64,
    /// Seed of the starts.
    pub seed: u64,
}

/// Points (inside the box) with their costs, in the order asked for.
type Asked = Vec<(Vec<f64>, f64)>;

/// Every point evaluated, keyed by its bits.
#[derive(Default)]
struct Cache {
    values: Mutex<HashMap<Vec<u64>, f64>>,
}

fn key(u: &[f64]) -> Vec<u64> {
    u.iter().map(|x| x.to_bits()).collect()
}

impl Cache {
    fn get(&self, u: &[f64]) -> Option<f64> {
        self.values.lock().unwrap().get(&key(u)).copied()
    }
    fn put(&self, u: &[f64], cost: f64) {
        self.values.lock().unwrap().insert(key(u), cost);
    }
}

fn clamp_box(u: &[f64]) -> (Vec<f64>, f64) {
    let mut outside = 0.0;
    let inside = u
        .iter()
        .map(|&x| {
            let c = x.clamp(0.0, 1.0);
            outside += (x - c).powi(2);
            c
        })
        .collect();
    (inside, outside.sqrt())
}

struct Problem<'a> {
    search: &'a Search<'a>,
    cache: &'a Cache,
    /// The points (inside the box) this start asked for, in order, with their costs.
    asked: Mutex<Asked>,
}

impl Problem<'_> {
    fn cost_at(&self, u: &[f64]) -> f64 {
        let (inside, outside) = clamp_box(u);
        let base = match self.cache.get(&inside) {
            Some(c) => c,
            None => {
                let c = (self.search.objective)(&inside);
                let c = if c.is_finite() { c } else { FAILED_COST };
                self.cache.put(&inside, c);
                c
            }
        };
        self.asked.lock().unwrap().push((inside, base));
        base + OUTSIDE_PENALTY * outside
    }
}

impl CostFunction for Problem<'_> {
    type Param = Vec<f64>;
    type Output = f64;
    fn cost(&self, u: &Self::Param) -> Result<f64, Error> {
        Ok(self.cost_at(u))
    }
}

/// The first simplex round `x`: `x` and one vertex per axis, `SIMPLEX_EDGE` along it
/// (inwards when that would leave the box).
fn simplex(x: &[f64], edge: f64) -> Vec<Vec<f64>> {
    let mut out = vec![x.to_vec()];
    for i in 0..x.len() {
        let mut v = x.to_vec();
        v[i] = if v[i] + edge <= 1.0 {
            v[i] + edge
        } else {
            v[i] - edge
        };
        out.push(v);
    }
    out
}

/// Runs the search: one report per start (unit-box points), and every distinct point
/// simulated (inside the box) with its cost, in the order the starts asked for them
/// (start by start: the same whatever the threads did).
pub(super) fn run(search: &Search<'_>) -> (Vec<StartReport>, Asked) {
    let n = search.firsts.first().map_or(0, Vec::len);
    let mut rng = ChaCha8Rng::seed_from_u64(search.seed);
    let mut firsts = search.firsts.clone();
    for _ in 0..search.random {
        firsts.push((0..n).map(|_| rng.random::<f64>()).collect());
    }
    let cache = Cache::default();
    let warmup = search.iterations.min(WARMUP_ITERATIONS);
    let (mut reports, mut asked): (Vec<StartReport>, Vec<Asked>) = firsts
        .par_iter()
        .map(|first| one_start(search, &cache, first, SIMPLEX_EDGE, warmup))
        .unzip();
    if search.iterations > warmup {
        let mut order: Vec<usize> = (0..reports.len()).collect();
        order.sort_by(|&a, &b| reports[a].cost.total_cmp(&reports[b].cost));
        // The better half, and never fewer than two (two cores stay busy).
        order.truncate(reports.len().div_ceil(2).max(2));
        order.sort_unstable();
        let rest = search.iterations - warmup;
        let more: Vec<(StartReport, Asked)> = order
            .par_iter()
            .map(|&i| one_start(search, &cache, &reports[i].best, SIMPLEX_EDGE / 2.0, rest))
            .collect();
        for (&i, (m, points)) in order.iter().zip(more) {
            asked[i].extend(points);
            let r = &mut reports[i];
            r.iterations += m.iterations;
            r.best_costs.extend(m.best_costs);
            r.status = m.status;
            if m.cost < r.cost {
                r.cost = m.cost;
                r.best = m.best;
            }
        }
    }
    let mut seen = std::collections::HashSet::new();
    let points = asked
        .into_iter()
        .flatten()
        .filter(|(u, _)| seen.insert(key(u)))
        .collect();
    (reports, points)
}

fn one_start(
    search: &Search<'_>,
    cache: &Cache,
    first: &[f64],
    edge: f64,
    iterations: u64,
) -> (StartReport, Asked) {
    let problem = Problem {
        search,
        cache,
        asked: Mutex::new(Vec::new()),
    };
    let vertices = simplex(first, edge);
    // The first simplex in parallel (argmin evaluates it one vertex at a time; it then
    // finds every value in the cache).
    vertices.par_iter().for_each(|v| {
        let (inside, _) = clamp_box(v);
        if cache.get(&inside).is_none() {
            let c = (search.objective)(&inside);
            cache.put(&inside, if c.is_finite() { c } else { FAILED_COST });
        }
    });
    let best_first = vertices
        .iter()
        .map(|v| problem.cost_at(v))
        .fold(f64::INFINITY, f64::min);
    let solver = NelderMead::new(vertices).with_sd_tolerance(search.tolerance);
    let fallback = |iterations| StartReport {
        initial: first.to_vec(),
        best: first.to_vec(),
        cost: problem.cost_at(first),
        iterations,
        status: StartStatus::IterationLimit,
        best_costs: vec![best_first],
    };
    let Ok(solver) = solver else {
        let r = fallback(0);
        return (r, problem.asked.into_inner().unwrap());
    };
    let best_costs = Mutex::new(vec![best_first]);
    let observed = Observed {
        problem: &problem,
        best_costs: &best_costs,
    };
    let result = Executor::new(observed, solver)
        .configure(|state| state.max_iters(iterations))
        .run();
    let Ok(result) = result else {
        let r = fallback(0);
        return (r, problem.asked.into_inner().unwrap());
    };
    let state = result.state();
    let best = state
        .get_best_param()
        .cloned()
        .unwrap_or_else(|| first.to_vec());
    let (best, _) = clamp_box(&best);
    let status = match state.get_termination_status() {
        TerminationStatus::Terminated(TerminationReason::SolverConverged) => StartStatus::Converged,
        _ => StartStatus::IterationLimit,
    };
    let report = StartReport {
        initial: first.to_vec(),
        cost: problem.cost_at(&best),
        best,
        iterations: state.get_iter(),
        status,
        best_costs: best_costs.into_inner().unwrap(),
    };
    (report, problem.asked.into_inner().unwrap())
}

/// The problem, noting the best cost so far after each cost asked for.
struct Observed<'a> {
    problem: &'a Problem<'a>,
    best_costs: &'a Mutex<Vec<f64>>,
}

impl CostFunction for Observed<'_> {
    type Param = Vec<f64>;
    type Output = f64;
    fn cost(&self, u: &Self::Param) -> Result<f64, Error> {
        let c = self.problem.cost_at(u);
        let mut b = self.best_costs.lock().unwrap();
        let so_far = b.last().copied().unwrap_or(f64::INFINITY);
        b.push(so_far.min(c));
        Ok(c)
    }
}
