//! Runs a scene and writes its agents' positions as a recording (`time,agent,x,y`, the
//! CSV `ipgsim fit` reads), each position with Gaussian noise: a stand-in for tracked
//! data whose parameters are known.
//!
//! `cargo run --release --example noisy_recording -- SCENE NOISE_M SEED OUT.csv`

use std::fmt::Write;

use rand::SeedableRng;
use rand_distr::{Distribution, Normal};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [scene, noise, seed, out] = args.as_slice() else {
        return Err("usage: noisy_recording SCENE NOISE_M SEED OUT.csv".into());
    };
    let scene = ipgsim::Scene::load(scene)?;
    let noise: f64 = noise.parse()?;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed.parse()?);
    let normal = Normal::new(0.0, noise)?;
    let mut sim = scene.simulation()?;
    let mut csv = String::from("time,agent,x,y\n");
    let mut note = |sim: &ipgsim::Simulation, csv: &mut String| {
        for (a, s) in scene.agents.iter().zip(&sim.world().states) {
            let (dx, dy) = (normal.sample(&mut rng), normal.sample(&mut rng));
            let _ = writeln!(
                csv,
                "{:.1},{},{:.4},{:.4}",
                sim.time(),
                a.spec.name,
                s.x + dx,
                s.y + dy
            );
        }
    };
    note(&sim, &mut csv);
    sim.run(|s| note(s, &mut csv));
    std::fs::write(out, csv)?;
    Ok(())
}
