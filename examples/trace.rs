//! Prints every agent's plan diagnostics each N steps: a window into what planners think.
//!
//! `cargo run --release --example trace -- SCENE [EVERY] [SEED]`

use ipgsim::{AgentId, Scene};

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let name = args
        .first()
        .map_or(ipgsim::builtin::DEFAULT_SCENARIO, String::as_str);
    let mut scene = Scene::load(name).unwrap_or_else(|e| {
        eprintln!("error: {e}");
        std::process::exit(2)
    });
    if let Some(seed) = args.get(2).and_then(|s| s.parse().ok()) {
        scene.set_seed(seed);
    }
    let every: u64 = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(10);
    let mut sim = scene.simulation().unwrap_or_else(|e| {
        eprintln!("error: {e}");
        std::process::exit(2)
    });
    while sim.step() {
        let step = sim.world().step;
        if !step.is_multiple_of(every.max(1)) {
            continue;
        }
        for a in &scene.agents {
            let s = sim.world().states[a.spec.id.0];
            let diag = sim
                .last_plan(a.spec.id)
                .map(|p| {
                    let d: Vec<String> = p
                        .diagnostics
                        .iter()
                        .map(|(k, v)| format!("{k}={v:.3}"))
                        .collect();
                    format!("{} {}", p.status.clone().unwrap_or_default(), d.join(" "))
                })
                .unwrap_or_default();
            println!(
                "{step:4} {:>8} x={:6.2} y={:6.2} th={:5.2} v={:5.2} {diag}",
                a.spec.name, s.x, s.y, s.theta, s.v
            );
        }
    }
    for a in &scene.agents {
        println!("{}: {:?}", a.spec.name, sim.outcome(AgentId(a.spec.id.0)));
    }
}
