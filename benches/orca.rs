//! ORCA speed: RVO2's Circle example scaled to N = 250, 1000, 5000 agents (circle radius
//! 200 m * N / 250, so the spacing stays that of the example), both solvers, 1 and 2
//! threads. Prints the median wall time per world step (perception + ORCA + move) over
//! the approach phase (steps 1-100), and for N = 250 also over the dense crossing
//! (steps 701-800, every agent surrounded).
//! `cargo bench --bench orca`

use std::time::Instant;

use ipgsim::Scene;

fn circle(n: usize, solver: &str) -> Scene {
    let r = 200.0 * n as f64 / 250.0;
    let mut text = format!(
        "name: circle{n}\ndt: 0.25\nmax_steps: 100000\non_collision: continue\nboundary: {{min: [{a}, {a}], max: [{b}, {b}]}}\nagents:\n",
        a = -r - 50.0,
        b = r + 50.0
    );
    for i in 0..n {
        let t = i as f64 * std::f64::consts::TAU / n as f64;
        let (x, y) = (r * t.cos(), r * t.sin());
        text.push_str(&format!(
            "  - {{profile: orca_holonomic, planner: {{type: orca, pref_speed: 1.0, follow_route: false, solver: {solver}}}, start: {{position: [{x}, {y}], velocity: [0, 0]}}, goal: {{position: [{}, {}]}}}}\n",
            -x, -y
        ));
    }
    let dir = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("scenarios");
    Scene::from_yaml(&text, "circle.yaml", Some(&dir)).expect("bench scene")
}

fn median_step_ms(scene: &Scene, threads: usize, skip: usize, count: usize) -> f64 {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        let mut sim = scene.simulation().unwrap();
        for _ in 0..skip {
            sim.step();
        }
        let mut times: Vec<f64> = (0..count)
            .map(|_| {
                let t = Instant::now();
                sim.step();
                t.elapsed().as_secs_f64() * 1e3
            })
            .collect();
        times.sort_by(f64::total_cmp);
        times[times.len() / 2]
    })
}

fn main() {
    println!("ORCA circle, median ms per step");
    for solver in ["lp2d", "clarabel"] {
        for n in [250, 1000, 5000] {
            let scene = circle(n, solver);
            let one = median_step_ms(&scene, 1, 0, 100);
            let two = median_step_ms(&scene, 2, 0, 100);
            println!(
                "{solver:>8} N={n:>5} approach: {one:8.3} ms (1 thread) {two:8.3} ms (2 threads)"
            );
        }
        let scene = circle(250, solver);
        let one = median_step_ms(&scene, 1, 700, 100);
        let two = median_step_ms(&scene, 2, 700, 100);
        println!("{solver:>8} N=  250 dense:    {one:8.3} ms (1 thread) {two:8.3} ms (2 threads)");
    }
}
