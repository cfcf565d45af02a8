//! ORCA: the line builder on its own, the two solvers against each other, closed-loop
#![allow(clippy::needless_range_loop, clippy::manual_memcpy, clippy::err_expect)]
//! scenes and configuration errors.

use crate::common;

use common::{open_scene, scene};
use ipgsim::geometry::Vec2;
use ipgsim::orca::{Body, Horizons, Line, Obstacles, Selection, Solver, lines, select_velocity};
use ipgsim::sim::EndReason;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const H: Horizons = Horizons {
    agents: 2.0,
    obstacles: 1.0,
    step: 0.1,
};

fn body(x: f64, y: f64, vx: f64, vy: f64) -> Body {
    Body {
        position: Vec2::new(x, y),
        velocity: Vec2::new(vx, vy),
        radius: 0.5,
    }
}

#[test]
fn head_on_agents_each_take_half_and_keep_their_velocity_out() {
    let ego = body(0.0, 0.0, 1.0, 0.0);
    let other = body(4.0, 0.0, -1.0, 0.0);
    let mut out = Vec::new();
    let n_obst = lines::build_lines(
        &ego,
        &Obstacles::default(),
        &[],
        &[],
        &[other],
        &H,
        &mut out,
    );
    assert_eq!((n_obst, out.len()), (0, 1));
    // Closing at 2 m/s with 3 m of gap inside a 2 s horizon: the current velocity is
    // inadmissible, and the quickest way out of the cone is sideways (the line runs along
    // the approach).
    assert!(out[0].violation(ego.velocity) > 0.0);
    assert!(out[0].direction.x.abs() > 0.9, "{:?}", out[0]);
    // Half the responsibility: the line passes through v + u/2, and the mirrored agent's
    // line is the mirror image.
    let mut back = Vec::new();
    lines::build_lines(
        &other,
        &Obstacles::default(),
        &[],
        &[],
        &[ego],
        &H,
        &mut back,
    );
    assert!((out[0].point + back[0].point).norm() < 1e-12);
    assert!((out[0].direction + back[0].direction).norm() < 1e-12);
}

#[test]
fn overlapping_agents_separate_within_one_step() {
    let ego = body(0.0, 0.0, 0.0, 0.0);
    let other = body(0.8, 0.0, 0.0, 0.0); // 0.2 m overlap
    let mut out = Vec::new();
    lines::build_lines(
        &ego,
        &Obstacles::default(),
        &[],
        &[],
        &[other],
        &H,
        &mut out,
    );
    // Moving apart at the rate that removes half the overlap in one step is admissible.
    assert!(out[0].violation(Vec2::new(-1.0, 0.0)) <= 1e-12);
    assert!(out[0].violation(Vec2::new(0.5, 0.0)) > 0.0);
}

#[test]
fn obstacle_lines_stop_an_agent_driving_into_a_wall() {
    let mut obstacles = Obstacles::default();
    // A square block 1 m ahead, counter-clockwise.
    obstacles.add_polygon(&[
        Vec2::new(1.5, -1.0),
        Vec2::new(3.5, -1.0),
        Vec2::new(3.5, 1.0),
        Vec2::new(1.5, 1.0),
    ]);
    let ego = body(0.0, 0.0, 2.0, 0.0);
    let mut edges = Vec::new();
    lines::obstacle_neighbours(&obstacles, ego.position, 1.0 * 2.0 + 0.5, &mut edges);
    assert_eq!(
        edges.len(),
        1,
        "only the facing edge is in range and seen: {edges:?}"
    );
    let mut out = Vec::new();
    let n_obst = lines::build_lines(&ego, &obstacles, &edges, &[], &[], &H, &mut out);
    assert_eq!(n_obst, 1);
    for solver in [Solver::Lp2d, Solver::Clarabel] {
        let (v, how, _) = select_velocity(solver, &out, n_obst, 2.0, Vec2::new(2.0, 0.0), None);
        assert_eq!(how, Selection::Solved);
        // Reaching the face (1 m of room) takes at least the obstacle horizon.
        assert!(v.x <= 1.0 + 1e-6, "{solver:?}: {v:?}");
        assert!(
            v.x > 0.9,
            "{solver:?} keeps as much speed as allowed: {v:?}"
        );
    }
    // Behind the block nothing is seen.
    lines::obstacle_neighbours(&obstacles, Vec2::new(2.5, 0.0), 10.0, &mut edges);
    assert!(edges.is_empty(), "inside the block: {edges:?}");
}

fn random_lines(rng: &mut ChaCha8Rng, n: usize) -> Vec<Line> {
    (0..n)
        .map(|_| {
            let a: f64 = rng.random_range(0.0..std::f64::consts::TAU);
            let offset: f64 = rng.random_range(-1.5..1.0);
            let direction = Vec2::new(a.cos(), a.sin());
            // A line at signed distance `offset` from the origin (negative: origin cut off).
            let point = offset * Vec2::new(direction.y, -direction.x);
            Line { point, direction }
        })
        .collect()
}

#[test]
fn lp2d_and_clarabel_agree_on_random_problems() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let (mut feasible, mut infeasible, mut borderline) = (0, 0, 0);
    for case in 0..2000 {
        let n = rng.random_range(1..9);
        let lines = random_lines(&mut rng, n);
        let n_obst = if case % 3 == 0 { 1.min(n) } else { 0 };
        let pref = Vec2::new(rng.random_range(-3.0..3.0), rng.random_range(-3.0..3.0));
        let (a, how_a, _) = select_velocity(Solver::Lp2d, &lines, n_obst, 2.0, pref, None);
        let (b, how_b, why) = select_velocity(Solver::Clarabel, &lines, n_obst, 2.0, pref, None);
        if how_b == Selection::Failed {
            // Obstacle lines alone infeasible: lp2d keeps a best effort, clarabel reports.
            assert!(why.is_some());
            continue;
        }
        if how_a != how_b {
            // Only on the edge of feasibility may the two disagree about needing the
            // fallback: there the least possible violation is (numerically) zero.
            let speed = ipgsim::orca::Disc {
                centre: Vec2::zeros(),
                radius: 2.0,
            };
            let (_, t) =
                ipgsim::orca::socp::least_violation(&lines, n_obst, &speed, None, None).unwrap();
            assert!(
                t < 1e-6,
                "case {case}: {how_a:?} vs {how_b:?}, least violation {t}"
            );
            borderline += 1;
            continue;
        }
        assert!(
            (a - b).norm() < 1e-4,
            "case {case} ({how_a:?}): lp2d {a:?} vs clarabel {b:?}"
        );
        match how_a {
            Selection::Fallback => infeasible += 1,
            _ => feasible += 1,
        }
    }
    assert!(
        feasible > 300 && infeasible > 300,
        "{feasible} feasible, {infeasible} infeasible"
    );
    assert!(borderline < 20, "{borderline} borderline cases");
}

/// `n` holonomic ORCA agents (RVO2's example parameters) on a slightly irregular circle of
/// `radius`, each bound for the opposite point, with `solver`.
fn circle_crowd(n: usize, radius: f64, solver: &str) -> String {
    let mut agents = String::new();
    for i in 0..n {
        let a = (i as f64 + 0.05 * ((i * 7) % 5) as f64) * std::f64::consts::TAU / n as f64;
        let (x, y) = (radius * a.cos(), radius * a.sin());
        agents.push_str(&format!(
            "  - {{profile: orca_holonomic, planner: {{type: orca, pref_speed: 1.0, follow_route: false, solver: {solver}}}, start: {{position: [{x}, {y}], velocity: [0, 0]}}, goal: {{position: [{}, {}]}}}}\n",
            -x, -y
        ));
    }
    format!(
        "name: circle{n}\ndt: 0.25\nmax_steps: 400\non_collision: continue\nboundary: {{min: [-40, -40], max: [40, 40]}}\nagents:\n{agents}"
    )
}

/// The simulation adds nothing of its own: a scene of holonomic ORCA agents moves exactly
/// as the bare RVO2 update loop (all decide from one snapshot, velocity applied, position
/// += velocity dt) built from the same pure functions.
#[test]
fn simulated_orca_crowd_equals_the_bare_rvo2_loop() {
    let n = 8;
    let s = scene(&circle_crowd(n, 12.0, "lp2d")).unwrap();
    let mut sim = s.simulation().unwrap();
    let mut pos: Vec<Vec2> = (0..n).map(|i| sim.world().states[i].position()).collect();
    let goals: Vec<Vec2> = pos.iter().map(|p| -p).collect();
    let mut vel = vec![Vec2::zeros(); n];
    for k in 0..200 {
        let new: Vec<Vec2> = (0..n)
            .map(|i| common::rvo2_example_velocity(&pos, &vel, goals[i], i, Solver::Lp2d).1)
            .collect();
        for i in 0..n {
            vel[i] = new[i];
            pos[i] += new[i] * 0.25;
        }
        sim.step();
        for i in 0..n {
            let d = (sim.world().states[i].position() - pos[i]).norm();
            assert!(
                d < 1e-9,
                "step {k} agent {i}: simulation drifts from RVO2 loop by {d}"
            );
            // The planner reuses its previous plan: what it reports is this step's.
            let plan = sim.last_plan(ipgsim::AgentId(i)).unwrap();
            let reported = Vec2::new(
                plan.diagnostic("vx").unwrap(),
                plan.diagnostic("vy").unwrap(),
            );
            assert!((reported - new[i]).norm() < 1e-9, "step {k} agent {i}");
            let status = plan.status.as_deref().unwrap();
            assert!(["preferred", "solved", "fallback"].contains(&status));
        }
    }
    assert!(
        sim.events().iter().all(|e| !e.kind.is_collision()),
        "no collisions: {:?}",
        sim.events()
    );
}

/// The planner keeps its clarabel solvers between steps (new data into a solver of the
/// same shape): every step's velocity equals a fresh solve's from the same state, to 1e-6,
/// in the solved and in the fallback cases.
#[test]
fn kept_clarabel_solvers_choose_what_fresh_ones_do() {
    let n = 12;
    let mut sim = scene(&circle_crowd(n, 7.0, "clarabel"))
        .unwrap()
        .simulation()
        .unwrap();
    let goals: Vec<Vec2> = (0..n).map(|i| -sim.world().states[i].position()).collect();
    let (mut solved, mut fallback) = (0, 0);
    for k in 0..160 {
        let pos: Vec<Vec2> = sim.world().states.iter().map(|s| s.position()).collect();
        let vel: Vec<Vec2> = sim.world().states.iter().map(|s| s.velocity()).collect();
        sim.step();
        for i in 0..n {
            let (_, fresh, how) =
                common::rvo2_example_velocity(&pos, &vel, goals[i], i, Solver::Clarabel);
            let plan = sim.last_plan(ipgsim::AgentId(i)).unwrap();
            let kept = Vec2::new(
                plan.diagnostic("vx").unwrap(),
                plan.diagnostic("vy").unwrap(),
            );
            let d = (kept - fresh).norm();
            assert!(
                d < 1e-6,
                "step {k} agent {i}: kept solver {kept}, fresh {fresh} ({how:?})"
            );
            match how {
                Selection::Solved => solved += 1,
                Selection::Fallback => fallback += 1,
                _ => {}
            }
        }
    }
    assert!(
        solved > 50 && fallback > 20,
        "solved {solved}, fallback {fallback}"
    );
}

#[test]
fn orca_blocks_agents_never_enter_the_blocks() {
    let path = common::root().join("scenarios/orca_blocks.yaml");
    let text = std::fs::read_to_string(&path).unwrap();
    let s = scene(&text).unwrap();
    let mut sim = s.simulation().unwrap();
    let end = sim.run(|_| {});
    assert_eq!(end, EndReason::AllDone);
    for m in sim.metrics() {
        assert!(m.reached_step.is_some());
        assert!(
            m.min_obstacle_clearance > -1e-3,
            "an agent entered a block by {}",
            -m.min_obstacle_clearance
        );
    }
}

#[test]
fn unicycle_orca_baseline_scenes() {
    // T-junction: both pass without collision. Hallway, crossing and U-turn: reciprocal
    // avoidance never backs out (the paper's point; all three deadlock until max_steps),
    // but it must not collide either.
    for (name, all_reach) in [
        ("orca_t_intersection", true),
        ("orca_hallway", false),
        ("orca_intersection", false),
        ("orca_u_turn", false),
    ] {
        let s = ipgsim::Scene::load(name).unwrap();
        let mut sim = s.simulation().unwrap();
        sim.run(|_| {});
        assert!(
            sim.events().iter().all(|e| !e.kind.is_collision()),
            "{name}: {:?}",
            sim.events()
        );
        if all_reach {
            assert_eq!(sim.end_reason(), Some(EndReason::AllDone), "{name}");
        }
    }
}

#[test]
fn bad_orca_parameters_name_the_field() {
    for (field, value, expect) in [
        ("time_horizon", "0", "time_horizon"),
        ("time_horizon_obst", "-1", "time_horizon_obst"),
        ("neighbor_dist", "0", "neighbor_dist"),
        ("max_neighbors", "0", "max_neighbors"),
        ("pref_speed", "-2", "pref_speed"),
        ("radius_margin", "-0.1", "radius_margin"),
    ] {
        let text = open_scene(
            "",
            &format!(
                "  - {{profile: orca_holonomic, planner: {{type: orca, {field}: {value}}}, start: {{position: [0, 0]}}, goal: {{position: [5, 0]}}}}\n"
            ),
        );
        let err = scene(&text).err().expect("must be rejected").to_string();
        assert!(
            err.contains(expect) && err.contains("test.yaml:"),
            "{field}: {err}"
        );
    }
    let text = open_scene(
        "",
        "  - {profile: orca, planner: {type: orca, solver: lp2d, reachable: true}, start: {position: [0, 0]}, goal: {position: [5, 0]}}\n",
    );
    let err = scene(&text).err().unwrap().to_string();
    assert!(
        err.contains("reachable") && err.contains("clarabel"),
        "{err}"
    );
}
