//! ORCA against the reference library's own answers (tests/data/rvo2_circle8.csv,
//! RVO2 2.0.3 in double precision): every step is replayed from the recorded states and
//! the new velocities must match to 1e-6, with both solvers, including the fallback cases.

use crate::common;
use ipgsim::geometry::Vec2;

use common::rvo2_example_velocity;
use ipgsim::orca::{Selection, Solver};

struct Row {
    pos: Vec2,
    vel: Vec2,
    pref: Vec2,
    lp3: i32,
}

fn load() -> Vec<Vec<Row>> {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/rvo2_circle8.csv");
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{path}: {e}"));
    let mut steps: Vec<Vec<Row>> = Vec::new();
    for line in text.lines().skip(1) {
        let f: Vec<f64> = line.split(',').map(|x| x.parse().unwrap()).collect();
        let (k, i) = (f[0] as usize, f[1] as usize);
        if steps.len() <= k {
            steps.push(Vec::new());
        }
        assert_eq!(steps[k].len(), i, "rows ordered by step then agent");
        steps[k].push(Row {
            pos: Vec2::new(f[2], f[3]),
            vel: Vec2::new(f[4], f[5]),
            pref: Vec2::new(f[6], f[7]),
            lp3: f[8] as i32,
        });
    }
    steps
}

/// RVO2's example radius (m), as in [`rvo2_example_velocity`].
const RADIUS: f64 = 1.5;

/// One agent's new velocity from the recorded state of step `k`; each `(j, f)` of `nudge`
/// moves neighbour `j` radially to `f` times the combined radius.
fn replay(
    state: &[Row],
    goals: &[Vec2],
    i: usize,
    solver: Solver,
    nudge: &[(usize, f64)],
) -> (Vec2, Vec2, Selection) {
    let ego = state[i].pos;
    let pos: Vec<Vec2> = state
        .iter()
        .enumerate()
        .map(|(j, r)| match nudge.iter().find(|n| n.0 == j) {
            Some(&(_, f)) => ego + (r.pos - ego) * (f * 2.0 * RADIUS / (r.pos - ego).norm()),
            None => r.pos,
        })
        .collect();
    let vel: Vec<Vec2> = state.iter().map(|r| r.vel).collect();
    rvo2_example_velocity(&pos, &vel, goals[i], i, solver)
}

fn check(solver: Solver, tol: f64) {
    let steps = load();
    let goals: Vec<Vec2> = steps[0].iter().map(|r| -r.pos).collect();
    let (mut compared, mut fallbacks, mut worst, mut touching) = (0, 0, 0.0f64, 0);
    for k in 0..steps.len() - 1 {
        for i in 0..steps[k].len() {
            let (pref, mut v, mut how) = replay(&steps[k], &goals, i, solver, &[]);
            // The file rounds states to 9 digits: two bodies exactly touching (distance
            // equal to the combined radius within that rounding) may fall on either side
            // of ORCA's collision test. Then the reference must match one of the two sides.
            let want_v = steps[k + 1][i].vel;
            if (v - want_v).norm() >= tol {
                let touching_ids: Vec<usize> = (0..steps[k].len())
                    .filter(|&j| {
                        let gap = (steps[k][j].pos - steps[k][i].pos).norm() - 2.0 * RADIUS;
                        j != i && gap.abs() < 1e-7
                    })
                    .collect();
                // Every combination of sides for the touching neighbours.
                for mask in 0..(1u32 << touching_ids.len()) {
                    let nudge: Vec<(usize, f64)> = touching_ids
                        .iter()
                        .enumerate()
                        .map(|(b, &j)| {
                            (
                                j,
                                if mask >> b & 1 == 1 {
                                    1.0 + 1e-9
                                } else {
                                    1.0 - 1e-9
                                },
                            )
                        })
                        .collect();
                    let (_, v2, how2) = replay(&steps[k], &goals, i, solver, &nudge);
                    if (v2 - want_v).norm() < (v - want_v).norm() {
                        (v, how) = (v2, how2);
                    }
                }
                touching += usize::from(!touching_ids.is_empty());
            }
            assert!(
                (pref - steps[k][i].pref).norm() < 1e-6,
                "step {k} agent {i}: preferred velocity {pref:?} vs {:?}",
                steps[k][i].pref
            );
            let want = &steps[k + 1][i];
            let err = (v - want.vel).norm();
            worst = worst.max(err);
            assert!(
                err < tol,
                "{solver:?} step {k} agent {i}: new velocity {v:?} vs RVO2 {:?} (error {err:e}, {how:?}, RVO2 fallback {})",
                want.vel,
                want.lp3
            );
            assert_eq!(
                how == Selection::Fallback,
                want.lp3 == 1,
                "{solver:?} step {k} agent {i}: fallback use differs ({how:?})"
            );
            fallbacks += usize::from(how == Selection::Fallback);
            compared += 1;
        }
    }
    println!(
        "{solver:?}: {compared} agent-steps, {fallbacks} fallbacks, {touching} touching \
         cases resolved by side, worst error {worst:e}"
    );
    assert!(
        touching <= compared / 50,
        "only rare rounding-ambiguous cases ({touching})"
    );
    assert!(compared > 3000, "the whole file was replayed");
    assert!(
        fallbacks > 400,
        "the fallback cases were exercised ({fallbacks})"
    );
}

#[test]
fn lp2d_replays_rvo2_steps_to_1e_6() {
    check(Solver::Lp2d, 1e-6);
}

#[test]
fn clarabel_replays_rvo2_steps_to_1e_6() {
    check(Solver::Clarabel, 1e-6);
}

/// Free runs drift apart from the reference after ~100 steps (chaos), so whole runs are
/// compared by aggregates: everybody arrives, at roughly the reference's steps.
#[test]
fn free_run_arrives_like_rvo2() {
    let steps = load();
    let goals: Vec<Vec2> = steps[0].iter().map(|r| -r.pos).collect();
    let arrival = |traj: &dyn Fn(usize, usize) -> Option<Vec2>| -> Vec<usize> {
        (0..goals.len())
            .map(|i| {
                (0..)
                    .find(|&k| traj(k, i).is_none_or(|p| (p - goals[i]).norm() < RADIUS))
                    .unwrap()
            })
            .collect()
    };
    let reference = arrival(&|k, i| steps.get(k).map(|s| s[i].pos));
    for solver in [Solver::Lp2d, Solver::Clarabel] {
        let mut state: Vec<Row> = steps[0]
            .iter()
            .map(|r| Row {
                pos: r.pos,
                vel: r.vel,
                pref: r.pref,
                lp3: 0,
            })
            .collect();
        let mut traj = vec![state.iter().map(|r| r.pos).collect::<Vec<_>>()];
        for _ in 0..1000 {
            let v: Vec<Vec2> = (0..state.len())
                .map(|i| replay(&state, &goals, i, solver, &[]).1)
                .collect();
            for (r, v) in state.iter_mut().zip(v) {
                r.vel = v;
                r.pos += v * 0.25;
            }
            traj.push(state.iter().map(|r| r.pos).collect());
        }
        let ours = arrival(&|k, i| traj.get(k).map(|s| s[i]));
        for (i, (a, b)) in ours.iter().zip(&reference).enumerate() {
            let (a, b) = (*a as f64, *b as f64);
            assert!(
                (a - b).abs() <= 0.15 * b,
                "{solver:?} agent {i} arrives at step {a}, RVO2 at {b}"
            );
        }
        println!("{solver:?} arrivals {ours:?} vs RVO2 {reference:?}");
    }
}

/// The whole pipeline (scene file, perception, world step, `on_goal: continue` as in RVO2's
/// example) runs the reference circle as RVO2 does: the same trajectory until chaos sets
/// in, then arrivals and the episode's end at roughly the reference's steps. It starts from
/// the reference's step 1: at step 0 two agents overlap, which a scene file may not say.
#[test]
fn the_simulation_runs_the_reference_circle_like_rvo2() {
    let steps = load();
    let goals: Vec<Vec2> = steps[0].iter().map(|r| -r.pos).collect();
    let reference_end = steps.len() - 1;
    for solver in ["lp2d", "clarabel"] {
        let mut text = String::from(
            "name: rvo2_circle8\ndt: 0.25\nmax_steps: 1000\non_collision: continue\non_goal: continue\nboundary: {min: [-20, -20], max: [20, 20]}\nagents:\n",
        );
        for (r, g) in steps[1].iter().zip(&goals) {
            text.push_str(&format!(
                "  - {{profile: orca_holonomic, planner: {{type: orca, pref_speed: 1.0, follow_route: false, solver: {solver}}}, start: {{position: [{:e}, {:e}], velocity: [{:e}, {:e}]}}, goal: {{position: [{:e}, {:e}]}}}}\n",
                r.pos.x, r.pos.y, r.vel.x, r.vel.y, g.x, g.y
            ));
        }
        let mut sim = common::scene(&text).unwrap().simulation().unwrap();
        // Indexed by the reference's steps.
        let mut traj: Vec<Vec<Vec2>> = steps[..2]
            .iter()
            .map(|s| s.iter().map(|r| r.pos).collect())
            .collect();
        let end = sim.run(|s| traj.push(s.world().states.iter().map(|s| s.position()).collect()));
        // The largest position difference over the reference's steps.
        let deviation = (1..traj.len().min(steps.len()))
            .flat_map(|k| (0..goals.len()).map(move |i| (k, i)))
            .map(|(k, i)| (traj[k][i] - steps[k][i].pos).norm())
            .fold(0.0f64, f64::max);
        let arrivals: Vec<(usize, usize)> = (0..goals.len())
            .map(|i| {
                let first =
                    |p: &dyn Fn(usize) -> Vec2| (0..).find(|&k| (p(k) - goals[i]).norm() < RADIUS);
                let ours = first(&|k| traj.get(k).map_or(goals[i], |s| s[i])).unwrap();
                (
                    ours,
                    first(&|k| steps.get(k).map_or(goals[i], |s| s[i].pos)).unwrap(),
                )
            })
            .collect();
        let ended = sim.world().step as usize + 1;
        println!(
            "{solver}: ends at {ended} ({end:?}), RVO2 at {reference_end}; largest position difference {deviation:e}; arrivals (ours, RVO2) {arrivals:?}"
        );
        // Eight agents are few enough not to be chaotic: the run stays on RVO2's.
        assert!(
            deviation < 1e-3,
            "{solver}: {deviation} m off RVO2's trajectory"
        );
        assert_eq!(end, ipgsim::sim::EndReason::AllDone);
        let near = |a: usize, b: usize| a.abs_diff(b) <= 1;
        assert!(
            near(ended, reference_end),
            "{solver}: ends at step {ended}, RVO2 at {reference_end}"
        );
        for (i, &(a, b)) in arrivals.iter().enumerate() {
            assert!(
                near(a, b),
                "{solver}: agent {i} arrives at step {a}, RVO2 at {b}"
            );
        }
    }
}
