//! IPG speed: the reference T = 20 game solved from zero controls (median, one thread),
//! closed-loop episodes of the IPG hallway scenes (wall time, two threads), and a crowd:
//! 50 IPG agents in one hall, two counter-flowing blocks of 5 x 5 (wall time per active
//! agent per step, two threads; collisions and goals reached).
//! `cargo bench --bench ipg [-- crowd [N]]` (`crowd` alone runs only the crowd, N agents).

use ipgsim::sim::AgentStatus;

use std::time::Instant;

use ipgsim::Scene;
use ipgsim::ilqr::{Settings, Workspace, solve};
use ipgsim::ipg::reference;

/// Two blocks of `n / 2` IPG agents, 1.2 m apart across and 3 m along, crossing a
/// hall (24 m x 16 m for up to 50) toward each other (goals mirrored, shifted up to 1 m sideways).
fn crowd(n: usize) -> Scene {
    let half = n / 2;
    let rows = (half as f64).sqrt().ceil() as usize;
    let (hx, hy) = (
        (7.0 + 1.2 * (half / rows) as f64).max(12.0),
        (1.5 * rows as f64 + 1.0).max(8.0),
    );
    let mut yaml = format!(
        "name: hall_crowd\ndt: 0.1\nmax_steps: 400\nboundary: {{min: [{}, {}], max: [{hx}, {hy}]}}\nagents:\n",
        -hx, -hy
    );
    for k in 0..2 * half {
        let (side, i) = if k < half { (-1.0, k) } else { (1.0, k - half) };
        let x = side * (6.0 + 1.2 * (i / rows) as f64);
        let y =
            3.0 * (i % rows) as f64 - 1.5 * (rows - 1) as f64 + if side > 0.0 { 0.75 } else { 0.0 };
        // A fixed sideways shift per agent, spread over [-1, 1) m.
        let shift = ((k * 7919) % 200) as f64 / 100.0 - 1.0;
        let heading = if side > 0.0 {
            std::f64::consts::PI
        } else {
            0.0
        };
        yaml.push_str(&format!(
            "  - {{profile: ipg, start: {{position: [{x}, {y}], heading: {heading}}}, goal: {{position: [{}, {}]}}}}\n",
            -x,
            y + shift
        ));
    }
    Scene::from_yaml(&yaml, "hall_crowd", None).expect("crowd scene")
}

/// How many of `sim`'s agents are in `status`.
fn count(sim: &ipgsim::Simulation, status: AgentStatus) -> usize {
    sim.world().status.iter().filter(|s| **s == status).count()
}

fn run_crowd(n: usize, pool: &rayon::ThreadPool) {
    let scene = crowd(n);
    let (wall, agent_steps, sim) = pool.install(|| {
        let mut sim = scene.simulation().unwrap();
        let (mut wall, mut agent_steps) = (0.0, 0usize);
        while !sim.is_done() {
            let active = count(&sim, AgentStatus::Active);
            let t = Instant::now();
            sim.step();
            wall += t.elapsed().as_secs_f64();
            agent_steps += active;
        }
        (wall, agent_steps, sim)
    });
    let collided: std::collections::BTreeSet<_> = sim
        .events()
        .iter()
        .filter(|e| e.kind.is_collision())
        .flat_map(|e| e.agents.iter().copied())
        .collect();
    let reached = count(&sim, AgentStatus::Reached);
    println!(
        "crowd of {n} IPG agents in a hall: {} steps, {:.2} s wall on 2 threads, {:.2} ms per active agent per step; {reached} reached, {} collided",
        sim.world().step,
        wall,
        wall * 1e3 / agent_steps.max(1) as f64,
        collided.len()
    );
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.iter().any(|a| a == "crowd") {
        let n = args.iter().find_map(|a| a.parse().ok()).unwrap_or(50);
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .unwrap();
        run_crowd(n, &pool);
        return;
    }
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
    run_crowd(50, &pool);
}
