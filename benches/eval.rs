//! Evaluation throughput: 100 random three-agent hallway episodes with IPG agents (the
//! paper's ablation setting, 400 steps), all cores. Prints the wall time and the outcome
//! counts. `cargo bench --bench eval [-- SEEDS]`

use std::time::Instant;

use ipgsim::eval::{EvalOptions, evaluate};

fn main() {
    let seeds: u64 = std::env::args()
        .skip(1)
        .find_map(|a| a.parse().ok())
        .unwrap_or(100);
    let dir = tempfile::tempdir().expect("temporary folder");
    let opts = EvalOptions {
        scene: "hallway_standard".into(),
        mixes: vec![vec!["ipg".into()]],
        agents: Some(3),
        seeds: 0..seeds,
        out: dir.path().join("eval"),
        steps: Some(400),
        solo: false,
        ..Default::default()
    };
    let t = Instant::now();
    let r = evaluate(&opts).expect("evaluation");
    let wall = t.elapsed().as_secs_f64();
    let row = &r.summary[0];
    println!(
        "{seeds} three-agent IPG hallway episodes (400 steps max, {} threads): {wall:.1} s wall \
         ({:.2} s per episode); success {} collision {} timeout {}",
        rayon::current_num_threads(),
        wall / seeds as f64,
        row.success,
        row.collision,
        row.timeout
    );
}
