//! Tests of the game: analytic derivatives against differences, the fast stage cost
//! against the terms, the obstacle geometry against the map's.

use super::*;
use crate::geometry::Shape;
use crate::ilqr::StageDerivatives;

fn agent(x0: [f64; 4], goal: [f64; 4]) -> GameAgent {
    GameAgent {
        x0,
        goal,
        q: [0.01, 0.02, 0.03, 0.04],
        r: [1.0, 0.5],
        qf: [0.1, 0.1, 0.0, 0.0],
        bounds: InputBounds {
            a_max: 1.0,
            w_max: 1.0,
            v_max: 1.0,
            v_min: Some(-0.3),
        },
        u_ref: Vec::new(),
    }
}

fn base() -> Game {
    Game {
        dt: 0.1,
        agents: vec![
            agent([0.0, 0.0, 0.3, 1.3], [5.0, 1.0, 0.0, 0.0]),
            agent([0.7, 0.4, 2.0, -0.5], [-5.0, 0.0, 3.0, 0.0]),
            agent([0.2, -0.9, -1.0, 0.2], [0.0, 4.0, 1.0, 0.0]),
        ],
        pair_weight: 0.0,
        safety_distance: 1.5,
        reverse_weight: 0.0,
        obstacles: vec![],
        walls: None,
        bounds_weight: 0.0,
    }
}

const X: [f64; 12] = [
    0.0, 0.0, 0.3, 1.3, 0.7, 0.4, 2.0, -0.5, 0.2, -0.9, -1.0, 0.2,
];
const U: [f64; 6] = [1.4, -0.2, -0.3, 1.6, 0.1, -1.2];

fn analytic(g: &Game) -> StageDerivatives {
    let (nx, nu) = (12, 6);
    let mut d = StageDerivatives {
        lx: DVector::zeros(nx),
        lu: DVector::zeros(nu),
        lxx: DMatrix::zeros(nx, nx),
        luu: DMatrix::zeros(nu, nu),
        lux: DMatrix::zeros(nu, nx),
    };
    g.stage_derivatives(0, &X, &U, &mut d);
    d
}

/// Central differences of the stage cost over z = [x, u].
fn numeric(g: &Game) -> (DVector<f64>, DMatrix<f64>) {
    let n = 18;
    let f = |z: &[f64]| g.stage(0, &z[..12], &z[12..]);
    let z0: Vec<f64> = X.iter().chain(U.iter()).copied().collect();
    let h = 1e-5;
    let mut grad = DVector::zeros(n);
    let mut hess = DMatrix::zeros(n, n);
    for i in 0..n {
        let mut zp = z0.clone();
        let mut zm = z0.clone();
        zp[i] += h;
        zm[i] -= h;
        grad[i] = (f(&zp) - f(&zm)) / (2.0 * h);
    }
    let h = 1e-4;
    for i in 0..n {
        for j in 0..n {
            let mut z = [z0.clone(), z0.clone(), z0.clone(), z0.clone()];
            z[0][i] += h;
            z[0][j] += h;
            z[1][i] += h;
            z[1][j] -= h;
            z[2][i] -= h;
            z[2][j] += h;
            z[3][i] -= h;
            z[3][j] -= h;
            hess[(i, j)] = (f(&z[0]) - f(&z[1]) - f(&z[2]) + f(&z[3])) / (4.0 * h * h);
        }
    }
    (grad, hess)
}

fn clip_psd(m: &DMatrix<f64>) -> DMatrix<f64> {
    let sym = 0.5 * (m + m.transpose());
    let e = sym.symmetric_eigen();
    let vals = e.eigenvalues.map(|v| v.max(0.0));
    &e.eigenvectors * DMatrix::from_diagonal(&vals) * e.eigenvectors.transpose()
}

fn check_gradient(name: &str, g: &Game) {
    let d = analytic(g);
    let (grad, _) = numeric(g);
    for i in 0..12 {
        assert!(
            (d.lx[i] - grad[i]).abs() < 1e-6,
            "{name}: lx[{i}] {} vs {}",
            d.lx[i],
            grad[i]
        );
    }
    for i in 0..6 {
        assert!((d.lu[i] - grad[12 + i]).abs() < 1e-6, "{name}: lu[{i}]");
    }
}

/// Gradient equals finite differences; Hessian equals the PSD-clipped FD Hessian.
fn check(name: &str, g: &Game) {
    check_gradient(name, g);
    let d = analytic(g);
    let (_, hess) = numeric(g);
    let clipped = clip_psd(&hess);
    let mut full = DMatrix::zeros(18, 18);
    full.view_mut((0, 0), (12, 12)).copy_from(&d.lxx);
    full.view_mut((12, 12), (6, 6)).copy_from(&d.luu);
    full.view_mut((12, 0), (6, 12)).copy_from(&d.lux);
    full.view_mut((0, 12), (12, 6))
        .copy_from(&d.lux.transpose());
    let diff = (&full - &clipped).abs();
    let err = diff.max();
    let at = diff.iamax_full();
    assert!(
        err < 1e-3,
        "{name}: Hessian differs by {err} at {at:?}: {} vs {}",
        full[at],
        clipped[at]
    );
    assert!(
        full.clone().symmetric_eigen().eigenvalues.min() > -1e-9,
        "{name}: PSD"
    );
}

/// Obstacles near the test agents: round parts, sides and an agent inside a box.
fn term_shapes() -> Vec<Shape> {
    vec![
        Shape::Circle {
            center: [0.6, 0.0],
            radius: 0.3,
        },
        Shape::Rectangle {
            center: [0.52, 0.5],
            size: [0.6, 0.4],
            angle: 0.0,
        },
        Shape::Rectangle {
            center: [0.4, -0.3],
            size: [0.5, 0.3],
            angle: 0.7,
        },
        // Agent 0 at the origin inside this box.
        Shape::Rectangle {
            center: [0.1, 0.05],
            size: [0.6, 0.5],
            angle: 0.3,
        },
        Shape::Polygon {
            vertices: vec![[0.3, -0.2], [0.9, 0.1], [0.4, 0.6]],
        },
        Shape::Polygon {
            vertices: vec![[-0.3, -0.3], [0.4, -0.2], [0.2, 0.4], [-0.2, 0.3]],
        },
    ]
}

/// The PSD Hessians plus `stage_curvature` equal the unclipped central-difference
/// Hessian: the exact Hessian of Newton steps.
fn check_exact(name: &str, g: &Game) {
    let mut d = analytic(g);
    g.stage_curvature(0, &X, &U, &mut d);
    let (_, hess) = numeric(g);
    let err = (&d.lxx - hess.view((0, 0), (12, 12))).abs().max();
    assert!(err < 1e-3, "{name}: exact lxx differs by {err}");
    let err = (&d.luu - hess.view((12, 12), (6, 6))).abs().max();
    assert!(err < 1e-3, "{name}: exact luu differs by {err}");
    let err = (&d.lux - hess.view((12, 0), (6, 12))).abs().max();
    assert!(err < 1e-3, "{name}: exact lux differs by {err}");
}

#[test]
fn curvature_completes_the_exact_hessian_of_every_term() {
    let mut g = base();
    g.pair_weight = 40.0;
    g.reverse_weight = 10.0;
    g.bounds_weight = 10.0;
    // All three pairs inside d_safe, each with a negative tangential eigenvalue.
    check_exact("pairs", &g);
    let mut rounded_cases = 0;
    for s in term_shapes() {
        let mut g = base();
        g.obstacles.push(ObstacleTerm {
            shape: ObstacleShape::from_shape(&s),
            weight: 40.0,
            clearance: 0.5,
        });
        // Somewhere the curvature is not zero, so the check is not of a no-op.
        let rounded = (0..3).any(|i| {
            let p = Vec2::new(X[4 * i], X[4 * i + 1]);
            g.obstacles[0].shape.signed_distance(p).0 < 0.5
                && g.obstacles[0].shape.signed_distance_hessian(p) != [0.0; 3]
        });
        check_exact(&format!("{s:?}"), &g);
        rounded_cases += usize::from(rounded);
    }
    assert!(
        rounded_cases >= 2,
        "round parts penalised in {rounded_cases} cases"
    );
}

/// Corner, vertex and circle curvature equal central differences of the signed
/// distance's gradient; sides and interiors are straight.
#[test]
fn signed_distance_hessian_equals_differences_of_the_gradient() {
    let mut rounded = 0;
    for s in map_shapes() {
        let shape = ObstacleShape::from_shape(&s);
        for k in 0..400 {
            let f = k as f64;
            let p = Vec2::new(
                0.5 + 2.5 * (0.37 * f).sin(),
                0.5 + 2.5 * (0.23 * f + 1.0).cos(),
            );
            let h = 1e-6;
            let g = |q: Vec2| shape.signed_distance(q).1;
            let dx = (g(p + Vec2::new(h, 0.0)) - g(p - Vec2::new(h, 0.0))) / (2.0 * h);
            let dy = (g(p + Vec2::new(0.0, h)) - g(p - Vec2::new(0.0, h))) / (2.0 * h);
            // Skip points within 1e-4 of a feature boundary (the differences straddle it).
            let near_kink = (g(p + Vec2::new(1e-4, 1e-4)) - g(p)).norm() > 1e-2
                || (g(p - Vec2::new(1e-4, 1e-4)) - g(p)).norm() > 1e-2;
            if near_kink {
                continue;
            }
            let a = shape.signed_distance_hessian(p);
            if a != [0.0; 3] {
                rounded += 1;
            }
            for (an, fd) in [(a[0], dx.x), (a[1], dx.y), (a[1], dy.x), (a[2], dy.y)] {
                assert!((an - fd).abs() < 1e-5, "{s:?} at {p}: {a:?} vs {dx} {dy}");
            }
        }
    }
    assert!(rounded > 100, "round parts visited {rounded} times");
}

#[test]
fn weighted_dynamics_hessians_equal_central_differences() {
    use crate::ilqr::Dynamics;
    let g = base();
    let x: Vec<f64> = X.to_vec();
    let u: Vec<f64> = U.to_vec();
    let (nx, nu) = (g.state_dim(), g.control_dim());
    let w: Vec<f64> = (0..nx).map(|k| 0.7 * k as f64 - 3.0).collect();
    let (mut hxx, mut hux, mut huu) = (
        DMatrix::zeros(nx, nx),
        DMatrix::zeros(nu, nx),
        DMatrix::zeros(nu, nu),
    );
    g.add_weighted_hessians(&x, &u, &w, &mut hxx, &mut hux, &mut huu);
    let wf = |z: &[f64]| {
        let mut n = vec![0.0; nx];
        g.step(&z[..nx], &z[nx..], &mut n);
        n.iter().zip(&w).map(|(a, b)| a * b).sum::<f64>()
    };
    let z0: Vec<f64> = x.iter().chain(&u).copied().collect();
    let h = 1e-4;
    let mut curved = 0;
    for i in 0..nx + nu {
        for j in 0..nx + nu {
            let mut z = [z0.clone(), z0.clone(), z0.clone(), z0.clone()];
            z[0][i] += h;
            z[0][j] += h;
            z[1][i] += h;
            z[1][j] -= h;
            z[2][i] -= h;
            z[2][j] += h;
            z[3][i] -= h;
            z[3][j] -= h;
            let fd = (wf(&z[0]) - wf(&z[1]) - wf(&z[2]) + wf(&z[3])) / (4.0 * h * h);
            let an = match (i < nx, j < nx) {
                (true, true) => hxx[(i, j)],
                (false, true) => hux[(i - nx, j)],
                (true, false) => hux[(j - nx, i)],
                (false, false) => huu[(i - nx, j - nx)],
            };
            assert!((an - fd).abs() < 1e-5, "({i}, {j}): {an} vs {fd}");
            if an != 0.0 {
                curved += 1;
            }
        }
    }
    assert_eq!(curved, 3 * g.n(), "(th, th), (th, v), (v, th) per agent");
}

#[test]
fn sparse_jacobians_equal_the_dense_ones() {
    use crate::ilqr::{Dynamics, nonzeros};
    let g = base();
    let x = g.x0();
    let u: Vec<f64> = (0..2 * g.n()).map(|k| 0.1 * k as f64 - 0.3).collect();
    let (nx, nu) = (g.state_dim(), g.control_dim());
    let (mut fx, mut fu) = (DMatrix::zeros(nx, nx), DMatrix::zeros(nx, nu));
    g.jacobians(&x, &u, &mut fx, &mut fu);
    let (mut dense_x, mut dense_u) = (Vec::new(), Vec::new());
    nonzeros(&fx, &mut dense_x);
    nonzeros(&fu, &mut dense_u);
    let (mut sx, mut su) = (Vec::new(), Vec::new());
    assert!(g.jacobian_nonzeros(&x, &u, &mut sx, &mut su));
    assert_eq!(sx, dense_x);
    assert_eq!(su, dense_u);
    assert!(sx.len() > nx, "the heading/speed couplings are present");
}

#[test]
fn dynamics_jacobians_equal_central_differences() {
    use crate::ilqr::Dynamics;
    let g = base();
    let x = g.x0();
    let u: Vec<f64> = (0..2 * g.n()).map(|k| 0.1 * k as f64 - 0.3).collect();
    let (nx, nu) = (g.state_dim(), g.control_dim());
    let (mut fx, mut fu) = (DMatrix::zeros(nx, nx), DMatrix::zeros(nx, nu));
    g.jacobians(&x, &u, &mut fx, &mut fu);
    let h = 1e-6;
    let step = |x: &[f64], u: &[f64]| {
        let mut n = vec![0.0; nx];
        g.step(x, u, &mut n);
        n
    };
    for c in 0..nx + nu {
        let (mut xp, mut xm, mut up, mut um) = (x.clone(), x.clone(), u.clone(), u.clone());
        if c < nx {
            xp[c] += h;
            xm[c] -= h;
        } else {
            up[c - nx] += h;
            um[c - nx] -= h;
        }
        let (p, m) = (step(&xp, &up), step(&xm, &um));
        for r in 0..nx {
            let fd = (p[r] - m[r]) / (2.0 * h);
            let an = if c < nx { fx[(r, c)] } else { fu[(r, c - nx)] };
            assert!((fd - an).abs() < 1e-7, "d f{r} / d{c}: {an} vs {fd}");
        }
    }
}

/// The line search's stage cost is the diagnostics' sum, bit for bit, in every branch
/// (pairs inside and outside d_safe, obstacles, walls, bounds, reversing).
#[test]
fn fast_stage_cost_equals_the_sum_of_the_terms() {
    let mut g = base();
    g.pair_weight = 40.0;
    g.reverse_weight = 10.0;
    g.bounds_weight = 10.0;
    g.agents[1].q[2] = 0.0;
    g.agents[2].qf = [0.0; 4];
    g.walls = Some(Walls {
        x_min: Some(-0.2),
        x_max: Some(1.0),
        y_min: Some(-1.2),
        y_max: Some(0.8),
        weight: 40.0,
        clearance: 0.5,
    });
    for s in [
        Shape::Circle {
            center: [0.6, 0.0],
            radius: 0.3,
        },
        Shape::Rectangle {
            center: [0.4, -0.3],
            size: [0.5, 0.3],
            angle: 0.7,
        },
        Shape::Polygon {
            vertices: vec![[0.3, -0.2], [0.9, 0.1], [0.4, 0.6]],
        },
    ] {
        g.obstacles.push(ObstacleTerm {
            shape: ObstacleShape::from_shape(&s),
            weight: 40.0,
            clearance: 0.5,
        });
    }
    assert!(g.nonnegative());
    for k in 0..200 {
        let f = k as f64;
        let x: Vec<f64> = X
            .iter()
            .enumerate()
            .map(|(i, v)| v + 0.8 * (0.37 * f + 1.3 * i as f64).sin())
            .collect();
        let u: Vec<f64> = U.iter().map(|v| v * (0.21 * f).cos() * 1.5).collect();
        let t = g.stage_terms(0, &x, &u);
        let sum = t.goal + t.input + t.safety + t.reverse + t.obstacles + t.bounds;
        assert_eq!(g.stage(0, &x, &u).to_bits(), sum.to_bits(), "sample {k}");
        let terms = g.trajectory_terms(&x, &[]);
        assert_eq!(g.terminal(&x).to_bits(), terms.goal.to_bits(), "sample {k}");
    }
    g.pair_weight = -1.0;
    assert!(!g.nonnegative());
}

/// A solve run in rounds (`Solve::run` a few iterations at a time, as the planner does
/// to drop duplicate initialisations) takes exactly the steps of one whole `solve`.
#[test]
fn a_solve_in_rounds_is_the_same_solve() {
    use crate::ilqr::{Settings, Solve, Workspace, solve};
    let mut g = base();
    g.pair_weight = 40.0;
    g.reverse_weight = 10.0;
    g.bounds_weight = 10.0;
    let x0 = g.x0();
    let settings = Settings::default();
    let mut ws = Workspace::new(12, 6, 20);
    let whole = solve(&g, &g, &x0, &settings, &mut ws);
    assert!(whole.iterations > 7, "{whole:?}");
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    for round in [1, 2, 3, 7] {
        let mut w = Workspace::new(12, 6, 20);
        let mut s = Solve::start(&g, &g, &x0, &settings, &mut w);
        while !s.run(&g, &g, &x0, &settings, &mut w, round) {}
        assert_eq!(s.report(), whole, "rounds of {round}");
        assert_eq!(bits(&w.xs), bits(&ws.xs), "rounds of {round}");
        assert_eq!(bits(&w.us), bits(&ws.us), "rounds of {round}");
    }
}

#[test]
fn goal_and_input_terms() {
    check("goal+input", &base());
}

#[test]
fn pair_safety_term() {
    let mut g = base();
    g.pair_weight = 40.0;
    for a in &mut g.agents {
        a.q = [0.0; 4];
        a.r = [0.0; 2];
    }
    // All three pairs inside d_safe: clipping is per pair block, so only the
    // gradient can be compared with the clipped sum.
    check_gradient("pair (three pairs)", &g);
    // One pair inside d_safe.
    let mut g3 = base();
    g3.pair_weight = 40.0;
    g3.safety_distance = 0.85; // only the (0, 1) pair at 0.81 m is inside
    for a in &mut g3.agents {
        a.q = [0.0; 4];
        a.r = [0.0; 2];
    }
    check("pair", &g3);
}

#[test]
fn reverse_and_bounds_terms() {
    let mut g = base();
    g.reverse_weight = 10.0;
    g.bounds_weight = 10.0;
    check("reverse+bounds", &g);
}

#[test]
fn obstacle_terms_for_every_shape() {
    for s in &term_shapes() {
        let mut g = base();
        for a in &mut g.agents {
            a.q = [0.0; 4];
            a.r = [0.0; 2];
        }
        // Agents 1 and 2 keep only the obstacle term: clipping then acts on it alone.
        g.obstacles.push(ObstacleTerm {
            shape: ObstacleShape::from_shape(s),
            weight: 40.0,
            clearance: 0.5,
        });
        check(&format!("{s:?}"), &g);
    }
}

#[test]
fn wall_terms() {
    let mut g = base();
    g.walls = Some(Walls {
        x_min: Some(-0.2),
        x_max: Some(1.0),
        y_min: Some(-1.2),
        y_max: Some(0.8),
        weight: 40.0,
        clearance: 0.5,
    });
    check("walls", &g);
}

/// One shape of each kind (the box rotated), for the geometry tests.
fn map_shapes() -> Vec<Shape> {
    vec![
        Shape::Circle {
            center: [1.0, 2.0],
            radius: 0.7,
        },
        Shape::Rectangle {
            center: [0.5, -0.5],
            size: [2.0, 1.0],
            angle: 0.4,
        },
        Shape::Polygon {
            vertices: vec![[0.0, 0.0], [2.0, 0.5], [1.0, 2.0], [-0.5, 1.0]],
        },
    ]
}

#[test]
fn signed_distance_matches_the_map_geometry() {
    use crate::geometry::Collider;
    for s in &map_shapes() {
        let o = ObstacleShape::from_shape(s);
        let c = Collider::new(s.clone()).unwrap();
        for k in 0..200 {
            let a = k as f64 * 0.731;
            let r = 0.05 * k as f64 % 3.0;
            let p = Vec2::new(0.7 + r * a.cos(), 0.6 + r * a.sin());
            let (sd, _) = o.signed_distance(p);
            assert!(
                (sd - c.signed_distance(p)).abs() < 1e-9,
                "{s:?} at {p:?}: {sd} vs {}",
                c.signed_distance(p)
            );
        }
    }
}

#[test]
fn clear_of_never_skips_a_penalised_point() {
    let mut shapes = map_shapes();
    // An axis-aligned wall of the standard hallway.
    shapes.push(Shape::Rectangle {
        center: [0.0, 1.55],
        size: [2.0, 1.9],
        angle: 0.0,
    });
    for s in &shapes {
        let o = ObstacleShape::from_shape(s);
        let (mut cleared, mut near) = (0, 0);
        for k in 0..4000 {
            let a = k as f64 * 0.731;
            let r = 0.0013 * k as f64 % 4.0;
            let p = Vec2::new(0.7 + r * a.cos(), 0.6 + r * a.sin());
            for limit in [0.05, 0.4, 0.45] {
                let sd = o.signed_distance(p).0;
                if o.clear_of(p, limit) {
                    cleared += 1;
                    assert!(sd >= limit, "{s:?} at {p:?}: cleared but sd {sd} < {limit}");
                } else if sd < limit {
                    near += 1;
                }
            }
        }
        // The bound is useful: it clears most far points, and the test saw both kinds.
        assert!(
            cleared > 1000 && near > 100,
            "{s:?}: {cleared} cleared, {near} near"
        );
    }
}
