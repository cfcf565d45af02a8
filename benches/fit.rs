//! Fitting two agents' three parameters each (`v_max`, `safety_distance` or ORCA's
//! `time_horizon`, `a_max`) to the shipped recording `recordings/hallway_meeting` (15 s,
//! 1 cm noise), with the default search (4 starts, 40 iterations) and a quick one (2
//! starts, 20 iterations): wall time, episodes simulated, ADE before and after.
//! `cargo bench --bench fit [-- ipg|orca|blind ...]`.

use std::time::Instant;

use ipgsim::Scene;
use ipgsim::eval::fit::{FitOptions, fit};
use ipgsim::recording::Recording;

fn main() {
    let args: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| !a.starts_with("--"))
        .collect();
    let models: Vec<&str> = if args.is_empty() {
        vec!["ipg", "orca", "blind"]
    } else {
        args.iter().map(String::as_str).collect()
    };
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/recordings/hallway_meeting");
    let csv = format!("{dir}/recording.csv");
    let rec = Recording::load(csv.as_ref(), Recording::format_of(csv.as_ref())).unwrap();
    println!("threads {}; recording {csv}", rayon::current_num_threads());
    println!("model  search  params  episodes  seconds  ADE before -> after (m)  FDE after (m)");
    for model in models {
        let scene = Scene::load(&format!("{dir}/{model}.yaml")).unwrap();
        let grid = rec.resample(scene.settings.dt).unwrap();
        let params: Vec<String> = match model {
            "ipg" => vec!["v_max", "safety_distance", "a_max"],
            "orca" => vec!["v_max", "time_horizon", "a_max"],
            _ => vec!["v_max", "a_max"],
        }
        .into_iter()
        .map(String::from)
        .collect();
        for (label, starts, iterations) in [("default", 4, 40), ("quick", 2, 20)] {
            let options = FitOptions {
                params: params.clone(),
                starts,
                iterations,
                ..FitOptions::default()
            };
            let t0 = Instant::now();
            let f = fit(&scene, &grid, &csv, &options).unwrap();
            let r = &f.report;
            println!(
                "{model}  {label} ({starts}x{iterations})  {}  {}  {:.1}  {:.3} -> {:.3}  {:.3}",
                r.parameters.len(),
                r.evaluations,
                t0.elapsed().as_secs_f64(),
                r.before.ade,
                r.after.ade,
                r.after.fde
            );
        }
    }
}
