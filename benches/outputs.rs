//! Memory of a run with its outputs: `ipgsim run` of a crowd of N holonomic ORCA agents
//! (RVO2's parameters) for S steps, a square grid 5 m apart marching east to goals beyond
//! the run's reach (so that the rows, not collision events, make the outputs), writing trajectory.csv, episode.json, trajectory.svg and replay.html; beside it,
//! the same simulation stepped with no outputs, in a child process. Prints the time and
//! the peak memory (VmHWM) of each.
//! `cargo bench --bench outputs [-- N S]` (default 5000 agents, 200 steps).

use std::path::Path;
use std::time::Instant;

use ipgsim::Scene;
use ipgsim::app::{RunOptions, run};
use ipgsim::registry::Registry;

fn crowd_yaml(n: usize, steps: usize) -> String {
    let side = (n as f64).sqrt().ceil() as usize;
    let gap = 5.0;
    let half = 0.5 * gap * side as f64 + 10.0;
    // 1 m/s preferred speed, 0.25 s steps: goals a little beyond the run's reach.
    let march = 0.25 * steps as f64 + 10.0;
    let mut yaml = format!(
        "name: crowd{n}\ndt: 0.25\nmax_steps: {steps}\non_collision: continue\nboundary: {{min: [{}, {}], max: [{}, {half}]}}\nagents:\n",
        -half,
        -half,
        half + march
    );
    for k in 0..n {
        let x = gap * ((k / side) as f64 - 0.5 * side as f64);
        let y = gap * ((k % side) as f64 - 0.5 * side as f64);
        yaml.push_str(&format!(
            "  - {{profile: orca_holonomic, start: {{position: [{x}, {y}]}}, goal: {{position: [{}, {y}]}}}}\n",
            x + march
        ));
    }
    yaml
}

fn peak_memory() -> String {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmHWM"))
                .map(str::to_string)
        })
        .unwrap_or_else(|| "VmHWM unknown".into())
}

fn bare(scene: &Path) {
    let scene = Scene::load(scene.to_str().expect("a UTF-8 path")).expect("bench scene");
    let mut sim = scene.simulation().expect("a simulation");
    let t = Instant::now();
    let end = sim.run(|_| {});
    println!(
        "  simulation alone: {:.2} s, {end:?}, peak memory ({})",
        t.elapsed().as_secs_f64(),
        peak_memory()
    );
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if let [flag, scene] = &args[..]
        && flag == "--bare"
    {
        bare(Path::new(scene));
        return;
    }
    let numbers: Vec<usize> = args.iter().filter_map(|a| a.parse().ok()).collect();
    let n = numbers.first().copied().unwrap_or(5000);
    let steps = numbers.get(1).copied().unwrap_or(200);
    let dir = tempfile::tempdir().expect("a temporary folder");
    let scene = dir.path().join("crowd.yaml");
    std::fs::write(&scene, crowd_yaml(n, steps)).expect("writes the scene");
    println!("outputs bench: {n} ORCA agents, {steps} steps");
    let child = std::process::Command::new(std::env::current_exe().expect("this bench"))
        .arg("--bare")
        .arg(&scene)
        .status()
        .expect("runs the simulation alone");
    assert!(child.success(), "the simulation alone failed");
    let out = dir.path().join("out");
    let t = Instant::now();
    let opts = RunOptions {
        scene: Some(scene.to_string_lossy().into_owned()),
        out: Some(out.clone()),
        seed: None,
        steps: None,
        progress: false,
        record_plans: false,
    };
    let result = run(&Registry::linked(), &opts).expect("the run");
    let secs = t.elapsed().as_secs_f64();
    let size = |f: &str| std::fs::metadata(out.join(f)).map_or(0, |m| m.len()) as f64 / 1e6;
    println!(
        "  run with outputs: {secs:.2} s, {} steps, {} events, peak memory ({}); csv {:.1} MB, replay {:.1} MB, svg {:.1} MB",
        result.report.steps,
        result.report.events.len(),
        peak_memory(),
        size("trajectory.csv"),
        size("replay.html"),
        size("trajectory.svg")
    );
}
