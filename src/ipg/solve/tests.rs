//! Tests of [`solve_merging`]: without tolerances every solve is `ilqr::solve` bit for
//! bit; the stall rule saves iterations.

use super::*;
use crate::geometry::Shape;
use crate::ipg::game::{GameAgent, InputBounds, ObstacleShape, ObstacleTerm, Walls};

/// The default solver settings of the `ipg` planner.
fn default_solver() -> Settings {
    IpgConfig::default().solver
}

/// Two agents head-on in a 3 m wide corridor, each with a box to pass.
fn head_on() -> Game {
    let agent = |x0: [f64; 4], gx: f64| GameAgent {
        x0,
        goal: [gx, 0.0, 0.0, 0.0],
        q: [0.05, 0.05, 0.0, 0.0],
        r: [0.5, 0.5],
        qf: [1.0, 1.0, 0.0, 0.5],
        bounds: InputBounds {
            a_max: 1.0,
            w_max: 1.5,
            v_max: 1.2,
            v_min: Some(-0.5),
        },
        u_ref: Vec::new(),
    };
    Game {
        dt: 0.1,
        agents: vec![
            agent([-2.0, 0.1, 0.0, 1.0], 4.0),
            agent([2.0, -0.1, std::f64::consts::PI, 1.0], -4.0),
        ],
        pair_weight: 40.0,
        safety_distance: 1.5,
        reverse_weight: 2.0,
        obstacles: vec![ObstacleTerm {
            shape: ObstacleShape::from_shape(&Shape::Rectangle {
                center: [0.0, 1.2],
                size: [1.0, 0.6],
                angle: 0.0,
            }),
            weight: 200.0,
            clearance: 0.4,
        }],
        walls: Some(Walls {
            x_min: None,
            x_max: None,
            y_min: Some(-1.5),
            y_max: Some(1.5),
            weight: 200.0,
            clearance: 0.4,
        }),
        bounds_weight: 10.0,
    }
}

fn inits(nu: usize, t_len: usize) -> Vec<(&'static str, Vec<f64>)> {
    let biased = |a: f64, w: f64| {
        (0..t_len * nu)
            .map(|k| if k % 2 == 0 { a } else { w })
            .collect::<Vec<_>>()
    };
    vec![
        ("zero", vec![0.0; t_len * nu]),
        ("left", biased(0.0, 0.8)),
        ("right", biased(0.0, -0.8)),
        ("decelerate", biased(-0.8, 0.0)),
    ]
}

const NX: usize = 8;
const NU: usize = 4;
const T_LEN: usize = 20;

/// `solve_merging` of the head-on game from [`inits`] with no merging and this stall
/// tolerance: the reports, which were dropped, and the workspaces.
fn solve_head_on(
    stall: f64,
    settings: &Settings,
) -> (Vec<ilqr::Report>, Vec<bool>, Vec<Workspace>) {
    let game = head_on();
    let inits = inits(NU, T_LEN);
    let mut wss: Vec<Workspace> = (0..inits.len())
        .map(|_| Workspace::new(NX, NU, T_LEN))
        .collect();
    let (reports, dropped) =
        solve_merging(&game, &game.x0(), settings, &inits, &mut wss, 0.0, stall);
    (reports, dropped, wss)
}

#[test]
fn without_tolerances_every_solve_is_ilqr_solve_bit_for_bit() {
    let game = head_on();
    let (nx, nu, t_len) = (NX, NU, T_LEN);
    let x0 = game.x0();
    let settings = default_solver();
    let inits = inits(nu, t_len);
    let (reports, dropped, wss) = solve_head_on(0.0, &settings);
    assert!(dropped.iter().all(|d| !d));
    for (k, (_, u0)) in inits.iter().enumerate() {
        let mut ws = Workspace::new(nx, nu, t_len);
        ws.us.copy_from_slice(u0);
        let r = ilqr::solve(&game, &game, &x0, &settings, &mut ws);
        assert_eq!(r.cost.to_bits(), reports[k].cost.to_bits(), "init {k}");
        assert_eq!(r.iterations, reports[k].iterations);
        assert_eq!(ws.us, wss[k].us);
    }
}

#[test]
fn stopping_stalled_solves_saves_iterations_and_keeps_the_best_plan_close() {
    let game = head_on();
    let x0 = game.x0();
    let start: Vec<f64> = inits(NU, T_LEN)
        .iter()
        .map(|(_, u)| ilqr::rollout(&game, &game, &x0, u, &mut vec![0.0; (T_LEN + 1) * NX]))
        .collect();
    // Gauss-Newton only: its linear convergence is what the stall rule cuts short (with
    // Newton steps, this game converges before the rule could act).
    let settings = Settings {
        newton_switch: 0.0,
        ..default_solver()
    };
    let (full, _, _) = solve_head_on(0.0, &settings);
    let (stalled, _, _) = solve_head_on(IpgConfig::default().stall_tolerance, &settings);
    let its = |r: &[ilqr::Report]| r.iter().map(|r| r.iterations).sum::<usize>();
    assert!(
        its(&stalled) < its(&full),
        "{} iterations with the stall rule, {} without",
        its(&stalled),
        its(&full)
    );
    for (k, r) in stalled.iter().enumerate() {
        assert!(r.cost < start[k], "init {k} did not descend: {r:?}");
        assert!(r.iterations <= full[k].iterations);
    }
    let best = |r: &[ilqr::Report]| r.iter().map(|r| r.cost).fold(f64::INFINITY, f64::min);
    let (b_full, b_stalled) = (best(&full), best(&stalled));
    assert!(
        b_stalled <= b_full * 1.02,
        "best cost {b_stalled} with the stall rule, {b_full} without"
    );
}
