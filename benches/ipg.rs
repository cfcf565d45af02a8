//! IPG speed: the reference T = 20 game solved from zero controls (median, one thread),
//! and closed-loop episodes of the IPG hallway scenes (wall time, two threads).
//! `cargo bench --bench ipg`

use std::time::Instant;

use ipgsim::Scene;
use ipgsim::ilqr::{Settings, Workspace, solve};
use ipgsim::ipg::reference;

fn main() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/ipg_game_T20.json");
    match std::fs::read_to_string(path) {
        Ok(text) => {
            let r = reference::parse(&text).expect("reference game");
            let g = &r.game;
            let x0 = g.x0();
            let mut ws = Workspace::new(4 * g.n(), 2 * g.n(), r.horizon);
            let mut times = Vec::new();
            let mut report = None;
            for _ in 0..200 {
                ws.us.fill(0.0);
                let t = Instant::now();
                report = Some(solve(g, g, &x0, &Settings::default(), &mut ws));
                times.push(t.elapsed().as_secs_f64() * 1e3);
            }
            times.sort_by(f64::total_cmp);
            let rep = report.unwrap();
            println!(
                "reference game T=20: median {:.3} ms per solve (cost {:.6}, {} iterations)",
                times[times.len() / 2],
                rep.cost,
                rep.iterations
            );
        }
        Err(e) => println!("reference game: skipped ({path}: {e})"),
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap();
    for name in ["ipg_hallway", "ipg_hallway_three", "ipg_t_intersection"] {
        let scene = Scene::load(&format!(
            "{}/scenarios/{name}.yaml",
            env!("CARGO_MANIFEST_DIR")
        ))
        .unwrap();
        let (secs, steps, end) = pool.install(|| {
            let mut sim = scene.simulation().unwrap();
            let t = Instant::now();
            let end = sim.run(|_| {});
            (t.elapsed().as_secs_f64(), sim.world().step, end)
        });
        println!(
            "{name}: {steps} steps, {:.2} s wall on 2 threads ({:.2} ms/step), end {end:?}",
            secs,
            secs * 1e3 / steps as f64
        );
    }
}
