//! Solving the imagined game from every initialisation (in parallel, one workspace
//! each): by the augmented-Lagrangian loop under hard constraints, else in rounds that
//! stop stalled solves and drop duplicates ([`solve_merging`]); then picking the
//! cheapest collision-free plan ([`pick`]).

use rayon::prelude::*;

use super::config::IpgConfig;
use super::game::{Game, GameConstraints};
use crate::geometry::Vec2;
use crate::ilqr::{self, Settings, Status, Workspace};

/// Every initialisation of `inits` solved, each in its workspace of `wss` (as many):
/// the reports and which solves were dropped as duplicates. `radius` is the ego's,
/// `radii` every player's (ego first).
pub(super) fn solve_all(
    cfg: &IpgConfig,
    radius: f64,
    game: &Game,
    radii: &[f64],
    inits: &[(&'static str, Vec<f64>)],
    wss: &mut [Workspace],
) -> (Vec<ilqr::Report>, Vec<bool>) {
    let x0 = game.x0();
    let settings = cfg.solver;
    let hard = cfg.hard_constraints;
    let r_max = radii.iter().copied().fold(0.0f64, f64::max);
    let cons = GameConstraints {
        game,
        pair_distance: 2.0 * r_max + hard.margin,
        obstacle_distance: radius + hard.margin,
    };
    if hard.enabled {
        let results: Vec<ilqr::Report> = wss
            .par_iter_mut()
            .zip(inits.par_iter())
            .map(|(ws, (_, u0))| {
                ws.us.copy_from_slice(u0);
                ilqr::solve_constrained(game, game, &cons, &x0, &settings, &hard.outer, ws).inner
            })
            .collect();
        let n = results.len();
        (results, vec![false; n])
    } else {
        let merge = cfg.multiple_solutions.merge_tolerance;
        solve_merging(game, &x0, &settings, inits, wss, merge, cfg.stall_tolerance)
    }
}

/// The cheapest usable solve (not dropped, finite cost, status not `non_finite`) whose
/// plan in `wss` is collision-free, and `true`; else the cheapest usable one and `false`;
/// `None` if none is usable. Ties go to the earlier solve.
pub(super) fn pick(
    game: &Game,
    results: &[ilqr::Report],
    dropped: &[bool],
    wss: &[Workspace],
    radii: &[f64],
) -> Option<(usize, bool)> {
    // Cheapest collision-free solution; the cheapest of all if none is.
    let usable = |k: usize| {
        !dropped[k] && results[k].status != Status::NonFinite && results[k].cost.is_finite()
    };
    let cheapest = |feasible_only: bool| {
        (0..results.len())
            .filter(|&k| usable(k))
            .filter(|&k| !feasible_only || collision_free(game, &wss[k].xs, radii))
            .min_by(|&a, &b| results[a].cost.total_cmp(&results[b].cost).then(a.cmp(&b)))
    };
    match cheapest(true) {
        Some(k) => Some((k, true)),
        None => cheapest(false).map(|k| (k, false)),
    }
}

/// Iterations between duplicate checks of [`solve_merging`].
const MERGE_ROUND: usize = 3;

/// Solves every initialisation (in parallel, one workspace each) in rounds of
/// [`MERGE_ROUND`] iterations. After each round, of two solves whose controls are within
/// `tolerance` of each other at every step (they are descending into the same local
/// minimum), the costlier stops and is dropped (the earlier one on a tie): most
/// initialisations of a closed-loop game end in the same plan, and most of them used to
/// run to the iteration limit. Returns the reports and which solves were dropped.
/// A solve whose cost fell by less than the fraction `stall` over a round stops.
/// With both at 0 nothing is dropped or stopped: every solve runs to its end, bit for bit
/// as `ilqr::solve` would.
fn solve_merging(
    game: &Game,
    x0: &[f64],
    settings: &Settings,
    inits: &[(&'static str, Vec<f64>)],
    wss: &mut [Workspace],
    tolerance: f64,
    stall: f64,
) -> (Vec<ilqr::Report>, Vec<bool>) {
    let mut solves: Vec<ilqr::Solve> = wss
        .par_iter_mut()
        .zip(inits.par_iter())
        .map(|(ws, (_, u0))| {
            ws.us.copy_from_slice(u0);
            ilqr::Solve::start(game, game, x0, settings, ws)
        })
        .collect();
    let n = solves.len();
    let mut dropped = vec![false; n];
    let round = if tolerance > 0.0 || stall > 0.0 {
        MERGE_ROUND
    } else {
        settings.max_iterations
    };
    loop {
        let running = (0..n).filter(|&k| !dropped[k] && !solves[k].done()).count();
        if running == 0 {
            break;
        }
        wss.par_iter_mut()
            .zip(solves.par_iter_mut())
            .zip(dropped.par_iter())
            .filter(|((_, s), d)| !**d && !s.done())
            .for_each(|((ws, s), _)| {
                let before = s.report().cost;
                s.run(game, game, x0, settings, ws, round);
                if (before - s.report().cost) < stall * s.report().cost.abs() {
                    s.stop();
                }
            });
        if tolerance <= 0.0 {
            continue;
        }
        for a in 0..n {
            for b in a + 1..n {
                if dropped[a] || dropped[b] || (solves[a].done() && solves[b].done()) {
                    continue;
                }
                let close = wss[a]
                    .us
                    .iter()
                    .zip(&wss[b].us)
                    .all(|(p, q)| (p - q).abs() <= tolerance);
                if close {
                    let (ca, cb) = (solves[a].report().cost, solves[b].report().cost);
                    // NaN costs never merge (not close in any useful sense).
                    if cb >= ca {
                        dropped[b] = true;
                    } else if ca > cb {
                        dropped[a] = true;
                    }
                }
            }
        }
    }
    (solves.iter().map(|s| s.report()).collect(), dropped)
}

/// True when no two agents overlap and no agent is inside an obstacle along the plan.
fn collision_free(game: &Game, xs: &[f64], radii: &[f64]) -> bool {
    let n = game.n();
    let nx = 4 * n;
    let steps = xs.len() / nx;
    for t in 1..steps {
        let x = &xs[t * nx..(t + 1) * nx];
        for i in 0..n {
            let pi = Vec2::new(x[4 * i], x[4 * i + 1]);
            for j in i + 1..n {
                let pj = Vec2::new(x[4 * j], x[4 * j + 1]);
                if (pi - pj).norm() < radii[i] + radii[j] {
                    return false;
                }
            }
            for o in &game.obstacles {
                if o.shape.signed_distance(pi).0 < radii[i] {
                    return false;
                }
            }
        }
    }
    true
}

#[cfg(test)]
mod tests;
