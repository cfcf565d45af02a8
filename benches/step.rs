//! World-step throughput: blind crowds crossing a square (planning, perception,
//! collision checks). `cargo bench --bench step [-- N...]` prints median ms per step for
//! crowds of N (default 100, 1000, 5000), the time to read the scene, and the process's
//! peak memory.

use std::time::Instant;

use ipgsim::Scene;

fn crowd(n: usize) -> Scene {
    let r = (n as f64 * 0.9 / std::f64::consts::PI).max(8.0);
    let half = r + 5.0;
    let mut yaml = format!(
        "name: crowd{n}\ndt: 0.1\nmax_steps: 100000\non_collision: continue\nboundary: {{min: [{}, {}], max: [{half}, {half}]}}\nagents:\n",
        -half, -half
    );
    for k in 0..n {
        let a = k as f64 * std::f64::consts::TAU / n as f64;
        let (x, y) = (r * a.cos(), r * a.sin());
        yaml.push_str(&format!(
            "  - {{profile: blind, start: {{position: [{x}, {y}]}}, goal: {{position: [{}, {}]}}}}\n",
            -x, -y
        ));
    }
    Scene::from_yaml(&yaml, "bench", None).expect("bench scene")
}

fn median_step_ms(scene: &Scene, threads: usize, steps: usize) -> f64 {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        let mut sim = scene.simulation().unwrap();
        let mut times = Vec::with_capacity(steps);
        for _ in 0..steps {
            let t = Instant::now();
            sim.step();
            times.push(t.elapsed().as_secs_f64() * 1e3);
        }
        times.sort_by(f64::total_cmp);
        times[times.len() / 2]
    })
}

fn main() {
    let sizes: Vec<usize> = std::env::args()
        .skip(1)
        .filter_map(|a| a.parse().ok())
        .collect();
    let sizes = if sizes.is_empty() {
        vec![100, 1000, 5000]
    } else {
        sizes
    };
    println!(
        "{:>7} {:>8} {:>14} {:>10}",
        "agents", "threads", "median_ms/step", "read_s"
    );
    for n in sizes {
        let t = Instant::now();
        let scene = crowd(n);
        let read = t.elapsed().as_secs_f64();
        // Fewer steps for big crowds: the median settles within a few.
        let steps = if n > 20_000 { 10 } else { 50 };
        for threads in [1, 2] {
            let ms = median_step_ms(&scene, threads, steps);
            println!("{n:>7} {threads:>8} {ms:>14.3} {read:>10.2}");
        }
    }
    if let Ok(status) = std::fs::read_to_string("/proc/self/status")
        && let Some(line) = status.lines().find(|l| l.starts_with("VmHWM"))
    {
        println!("peak memory ({line})");
    }
}
