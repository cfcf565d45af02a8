//! The augmented-Lagrangian outer loop enforces hard constraints: on the reference game,
//! a minimum distance between every pair of agents at every stage.

use ipgsim::ilqr::{AugmentedSettings, Settings, Workspace, solve, solve_constrained};
use ipgsim::ipg::{GameConstraints, reference};

fn closest_pair(xs: &[f64], n: usize, steps: usize) -> f64 {
    let nx = 4 * n;
    let mut best = f64::INFINITY;
    for t in 0..steps {
        for i in 0..n {
            for j in i + 1..n {
                let (a, b) = (&xs[t * nx + 4 * i..], &xs[t * nx + 4 * j..]);
                best = best.min((a[0] - b[0]).hypot(a[1] - b[1]));
            }
        }
    }
    best
}

#[test]
fn hard_minimum_distance_on_the_reference_game() {
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/ipg_game_T20.json");
    let r = reference::parse(&std::fs::read_to_string(path).unwrap()).unwrap();
    let g = &r.game;
    let x0 = g.x0();
    let (nx, nu, h) = (4 * g.n(), 2 * g.n(), r.horizon);

    let mut free = Workspace::new(nx, nu, h);
    let plain = solve(g, g, &x0, &Settings::default(), &mut free);
    let d_free = closest_pair(&free.xs, g.n(), h);

    // Demand more room than the soft penalty gives (stages 1..T: x_0 is fixed).
    let d_min = d_free + 0.2;
    // Pair constraints only: the obstacle bound is set far out of reach.
    let cons = GameConstraints {
        game: g,
        pair_distance: d_min,
        obstacle_distance: -1e9,
    };
    let initial = closest_pair(&x0, g.n(), 1);
    assert!(
        initial >= d_min,
        "the start itself must be feasible ({initial} < {d_min})"
    );
    let mut ws = Workspace::new(nx, nu, h);
    let rep = solve_constrained(
        g,
        g,
        &cons,
        &x0,
        &Settings::default(),
        &AugmentedSettings::default(),
        &mut ws,
    );
    let d_con = closest_pair(&ws.xs, g.n(), h);
    println!(
        "free {d_free:.3} m, required {d_min:.3} m, constrained {d_con:.3} m; cost {:.3} -> {:.3}; {rep:?}",
        plain.cost, rep.cost
    );
    assert!(rep.max_violation <= 1e-3, "{rep:?}");
    assert!(d_con >= d_min - 1e-3, "closest pair {d_con} < {d_min}");
    // Extra room costs something, but not absurdly much.
    assert!(
        rep.cost >= plain.cost - 1e-9,
        "{} < {}",
        rep.cost,
        plain.cost
    );
    assert!(rep.cost < 2.0 * plain.cost, "{rep:?} vs {plain:?}");
}
