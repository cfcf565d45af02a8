use ipgsim::Scene;

/// The repository root (where Cargo.toml is).
pub fn root() -> std::path::PathBuf {
    std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Runs the `ipgsim` binary from the repository root.
pub fn ipgsim(args: &[&str]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_ipgsim"))
        .args(args)
        .current_dir(root())
        .output()
        .unwrap()
}

/// Loads a scene from YAML text as if it were a file in scenarios/.
pub fn scene(yaml: &str) -> Result<Scene, ipgsim::SceneError> {
    Scene::from_yaml(yaml, "test.yaml", Some(&root().join("scenarios")))
}

/// A small open scene with the given agents block appended.
pub fn open_scene(extra: &str, agents: &str) -> String {
    format!(
        "name: open\ndt: 0.1\nmax_steps: 300\nboundary: {{min: [-10, -10], max: [10, 10]}}\n{extra}\nagents:\n{agents}"
    )
}

use ipgsim::geometry::Vec2;
use ipgsim::orca::{Body, Horizons, Obstacles, Selection, Solver};

/// The agent of RVO2's Circle example (radius 1.5 m, neighborDist 15 m, maxNeighbors 10,
/// timeHorizon and timeHorizonObst 10 s, timeStep 0.25 s, maxSpeed 2 m/s, preferred speed
/// 1 m/s): agent `i`'s new velocity as the bare RVO2 loop computes it from all agents'
/// positions and velocities. Returns (preferred velocity, new velocity, how it was found).
pub fn rvo2_example_velocity(
    pos: &[Vec2],
    vel: &[Vec2],
    goal: Vec2,
    i: usize,
    solver: Solver,
) -> (Vec2, Vec2, Selection) {
    const RADIUS: f64 = 1.5;
    let ego = Body {
        position: pos[i],
        velocity: vel[i],
        radius: RADIUS,
    };
    let mut near: Vec<(f64, usize)> = (0..pos.len())
        .filter(|&j| j != i)
        .map(|j| ((pos[j] - pos[i]).norm_squared(), j))
        .filter(|&(d, _)| d < 15.0 * 15.0)
        .collect();
    near.sort_by(|a, b| a.0.total_cmp(&b.0));
    let neighbours: Vec<Body> = near
        .iter()
        .take(10)
        .map(|&(_, j)| Body {
            position: pos[j],
            velocity: vel[j],
            radius: RADIUS,
        })
        .collect();
    let h = Horizons {
        agents: 10.0,
        obstacles: 10.0,
        step: 0.25,
    };
    let mut out = Vec::new();
    let n_obst = ipgsim::orca::lines::build_lines(
        &ego,
        &Obstacles::default(),
        &[],
        &[],
        &neighbours,
        &h,
        &mut out,
    );
    let pref = ipgsim::orca::preferred_velocity(ego.position, goal, 1.0);
    let (v, how, _) = ipgsim::orca::select_velocity(solver, &out, n_obst, 2.0, pref, None);
    (pref, v, how)
}

/// Runs `f` in a fresh rayon pool of `threads` threads (results must not depend on it).
pub fn in_pool<T: Send>(threads: usize, f: impl FnOnce() -> T + Send) -> T {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("a thread pool")
        .install(f)
}

/// Every agent's state as bit patterns (x, y, theta, v), appended to `bits`.
pub fn push_state_bits(sim: &ipgsim::Simulation, bits: &mut Vec<u64>) {
    for s in &sim.world().states {
        bits.extend([
            s.x.to_bits(),
            s.y.to_bits(),
            s.theta.to_bits(),
            s.v.to_bits(),
        ]);
    }
}
