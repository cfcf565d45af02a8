//! Solves one imagined potential game given in the reference JSON format.
//!
//! `cargo run --release --example ipg_game -- tests/data/ipg_game_T20.json [--horizon N] [--repeat K]`
//! prints `cost=<f64> iterations=<n> median_ms=<f64>` (median over K solves from zero
//! controls, single thread).

use std::time::Instant;

use ipgsim::ilqr::{Settings, Workspace, solve};
use ipgsim::ipg::reference;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let usage = "usage: ipg_game FILE [--horizon N] [--repeat K]";
    let Some(file) = args.first() else {
        eprintln!("{usage}");
        std::process::exit(2);
    };
    let mut horizon = None;
    let mut repeat = 1usize;
    let mut it = args[1..].iter();
    while let Some(a) = it.next() {
        let value = it
            .next()
            .and_then(|v| v.parse::<usize>().ok())
            .filter(|&v| v > 0);
        match (a.as_str(), value) {
            ("--horizon", Some(v)) => horizon = Some(v),
            ("--repeat", Some(v)) => repeat = v,
            _ => {
                eprintln!("error: bad argument `{a}` (flags take a positive integer)\n{usage}");
                std::process::exit(2);
            }
        }
    }
    let text = std::fs::read_to_string(file).unwrap_or_else(|e| {
        eprintln!("error: {file}: {e}");
        std::process::exit(2)
    });
    let r = reference::parse(&text).unwrap_or_else(|e| {
        eprintln!("error: {file}: {e}");
        std::process::exit(2)
    });
    let g = &r.game;
    let horizon = horizon.unwrap_or(r.horizon);
    let x0 = g.x0();
    let settings = Settings::default();
    let mut ws = Workspace::new(4 * g.n(), 2 * g.n(), horizon);
    let mut times = Vec::with_capacity(repeat);
    let mut report = None;
    for _ in 0..repeat {
        ws.us.fill(0.0);
        let t = Instant::now();
        report = Some(solve(g, g, &x0, &settings, &mut ws));
        times.push(t.elapsed().as_secs_f64() * 1e3);
    }
    times.sort_by(f64::total_cmp);
    let report = report.expect("repeat >= 1");
    println!(
        "cost={} iterations={} median_ms={:.4}",
        report.cost,
        report.iterations,
        times[times.len() / 2]
    );
}
