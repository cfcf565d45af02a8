//! The reference imagined game (tests/data/ipg_game_T20.json) is solved to a cost at
//! or below the independent implementation's optimum.

use ipgsim::ilqr::{Settings, Status, Workspace, solve};
use ipgsim::ipg::reference;

fn reference_file() -> String {
    let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/ipg_game_T20.json");
    std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

#[test]
fn reference_game_reaches_the_reference_cost() {
    let r = reference::parse(&reference_file()).unwrap();
    let expected = r.result.unwrap();
    let g = &r.game;
    let mut ws = Workspace::new(4 * g.n(), 2 * g.n(), r.horizon);
    let x0 = g.x0();
    let zero_cost = ipgsim::ilqr::rollout(g, g, &x0, &ws.us.clone(), &mut ws.xs.clone());
    assert!(
        (zero_cost - 438.021).abs() < 1e-2,
        "cost at zero controls {zero_cost}"
    );
    let report = solve(g, g, &x0, &Settings::default(), &mut ws);
    println!("{report:?}");
    assert!(
        matches!(report.status, Status::Converged | Status::Stalled),
        "{report:?}"
    );
    // Same stopping rule as the reference (gradient norm 1e-4): the same optimum to 1e-9.
    assert!(
        report.cost <= expected.cost * (1.0 + 1e-9),
        "{} > reference {}",
        report.cost,
        expected.cost
    );
    // Solved a little tighter, it lands at or below the reference.
    let tight = Settings {
        gradient_tolerance: 1e-7,
        ..Settings::default()
    };
    let mut ws = Workspace::new(4 * g.n(), 2 * g.n(), r.horizon);
    let report = solve(g, g, &x0, &tight, &mut ws);
    println!("{report:?}");
    assert!(
        report.cost <= expected.cost,
        "{} > reference {}",
        report.cost,
        expected.cost
    );
    // The agents end the plan apart: the pair penalty did not stall the solver.
    let xs = &ws.xs;
    let nx = 4 * g.n();
    for t in 0..=r.horizon {
        for i in 0..g.n() {
            for j in i + 1..g.n() {
                let d = ((xs[t * nx + 4 * i] - xs[t * nx + 4 * j]).powi(2)
                    + (xs[t * nx + 4 * i + 1] - xs[t * nx + 4 * j + 1]).powi(2))
                .sqrt();
                assert!(d > 0.5, "agents {i} and {j} {d} m apart at t = {t}");
            }
        }
    }
}

/// Newton steps near the optimum (the default `newton_switch`) reach the same optimum as
/// Gauss-Newton iLQR alone, in far fewer iterations: the added curvature is exact.
#[test]
fn newton_steps_reach_the_same_optimum_in_fewer_iterations() {
    let r = reference::parse(&reference_file()).unwrap();
    let expected = r.result.unwrap();
    let g = &r.game;
    let x0 = g.x0();
    let run = |settings: &Settings| {
        let mut ws = Workspace::new(4 * g.n(), 2 * g.n(), r.horizon);
        let report = solve(g, g, &x0, settings, &mut ws);
        println!("{report:?}");
        assert_eq!(report.status, Status::Converged, "{report:?}");
        (report, ws.us)
    };
    let (newton, us_newton) = run(&Settings::default());
    let (gauss_newton, us_gn) = run(&Settings {
        newton_switch: 0.0,
        ..Settings::default()
    });
    for rep in [&newton, &gauss_newton] {
        assert!(
            (rep.cost - expected.cost).abs() < 1e-8 * expected.cost,
            "{} vs reference {}",
            rep.cost,
            expected.cost
        );
    }
    assert!(newton.cost <= expected.cost, "{newton:?}");
    assert!(newton.iterations <= 10, "{newton:?}");
    assert!(
        gauss_newton.iterations >= 2 * newton.iterations,
        "{gauss_newton:?} vs {newton:?}"
    );
    for (a, b) in us_newton.iter().zip(&us_gn) {
        assert!((a - b).abs() < 1e-4, "controls {a} vs {b}");
    }
}
