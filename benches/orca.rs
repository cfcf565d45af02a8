//! ORCA speed: RVO2's Circle example scaled to N = 250, 1000, 5000 agents (circle radius
//! 200 m * N / 250, so the spacing stays that of the example), both solvers, 1 and 2
//! threads. Prints the median wall time per world step (perception + ORCA + move) over
//! the approach phase (steps 1-100), and for N = 250 also over the dense crossing
//! (steps 701-800, every agent surrounded) and over the whole episode (every step until all
//! agents have arrived, as RVO2's example runs it).
//! `cargo bench --bench orca` (all), or e.g. `cargo bench --bench orca -- lp2d dense 1`
//! (only configurations matching every word: solver, `N=250`-style size or `dense`, thread
//! count), for profiling one configuration; `ORCA_BENCH_STEPS=N` times N steps instead of 100;
//! `ORCA_BENCH_REPEAT=R` replays them R times from a fresh simulation (the median is over
//! all R x N steps), to give a profiler more than the scene build to look at.

use std::time::Instant;

use ipgsim::Scene;
use ipgsim::sim::EndReason;

fn circle(n: usize, solver: &str) -> Scene {
    let r = 200.0 * n as f64 / 250.0;
    let mut text = format!(
        "name: circle{n}\ndt: 0.25\nmax_steps: 100000\non_collision: continue\non_goal: continue\nboundary: {{min: [{a}, {a}], max: [{b}, {b}]}}\nagents:\n",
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

/// The median ms per step, and how the last run ended: steps taken, end reason (if any).
fn median_step_ms(
    scene: &Scene,
    threads: usize,
    skip: usize,
    count: usize,
    repeat: usize,
) -> (f64, u64, Option<EndReason>) {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        let mut times = Vec::new();
        let mut end = (0, None);
        for _ in 0..repeat.max(1) {
            let mut sim = scene.simulation().unwrap();
            for _ in 0..skip {
                sim.step();
            }
            for _ in 0..count {
                let t = Instant::now();
                if !sim.step() {
                    break; // the episode ended
                }
                times.push(t.elapsed().as_secs_f64() * 1e3);
            }
            end = (sim.world().step, sim.end_reason());
        }
        times.sort_by(f64::total_cmp);
        (times[times.len() / 2], end.0, end.1)
    })
}

fn main() {
    // cargo passes `--bench`; the other words filter.
    let words: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| !a.starts_with("--"))
        .collect();
    let wanted = |tags: &[String]| words.iter().all(|w| tags.contains(w));
    let steps: usize = std::env::var("ORCA_BENCH_STEPS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(100);
    let repeat: usize = std::env::var("ORCA_BENCH_REPEAT")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(1);
    println!("ORCA circle, median ms per step");
    for solver in ["lp2d", "clarabel"] {
        for (n, phase, skip) in [
            (250, "approach", 0),
            (1000, "approach", 0),
            (5000, "approach", 0),
            (250, "dense", 700),
            (250, "episode", 0),
        ] {
            let tags = |t: usize| {
                [
                    solver.to_string(),
                    format!("N={n}"),
                    phase.to_string(),
                    t.to_string(),
                ]
            };
            if !wanted(&tags(1)) && !wanted(&tags(2)) {
                continue;
            }
            let scene = circle(n, solver);
            let count = if phase == "episode" {
                usize::MAX
            } else {
                steps
            };
            // How an episode run ended (the same at any thread count).
            let mut ended = None;
            let mut ms = |t: usize| {
                if wanted(&tags(t)) {
                    let (median, steps, end) = median_step_ms(&scene, t, skip, count, repeat);
                    ended = Some((steps, end));
                    format!("{median:8.3} ms")
                } else {
                    format!("{:>8}   ", "-")
                }
            };
            let (one, two) = (ms(1), ms(2));
            let note = match ended {
                Some((steps, end)) if phase == "episode" => format!(
                    "  ({steps} steps, {})",
                    end.map_or("not ended", EndReason::name)
                ),
                _ => String::new(),
            };
            println!("{solver:>8} N={n:>5} {phase:<9} {one} (1 thread) {two} (2 threads){note}");
        }
    }
}
