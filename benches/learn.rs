//! Learning-environment throughput: environment steps per second of a `BatchEnv` of 1 and
//! 16 T-intersection environments (one learner among two reactive agents), the learner
//! driven by a fixed pseudo-random action sequence, autoreset on. `cargo bench --bench
//! learn [-- OTHERS [STEPS]]` (OTHERS: a comma list of profiles, default `ipg,ipg`).

use std::time::Instant;

use ipgsim::learn::{Autoreset, BatchBuffers, BatchEnv, EnvConfig, TERMS};

fn run(others: &[String], n: usize, steps: usize, threads: usize) -> (f64, usize) {
    let cfg = EnvConfig {
        scene: "t_intersection".into(),
        others: others.to_vec(),
        ..EnvConfig::default()
    };
    let mut batch = BatchEnv::new(cfg, n, Autoreset::NextStep, Some(threads)).expect("env");
    let dim = batch.dim();
    let mut obs = vec![0.0; n * dim];
    let mut fo = vec![0.0; n * dim];
    let (mut r, mut te, mut tr) = (vec![0.0; n], vec![false; n], vec![false; n]);
    let (mut terms, mut ended) = (vec![0.0; n * TERMS.len()], vec![false; n]);
    batch.reset(Some(0), None, &mut obs).expect("reset");
    let mut episodes = 0;
    let mut state = 0x2545_F491_4F6C_DD1Du64;
    let t = Instant::now();
    for _ in 0..steps {
        let actions: Vec<f64> = (0..2 * n)
            .map(|k| {
                state ^= state << 13;
                state ^= state >> 7;
                state ^= state << 17;
                let u = (state >> 11) as f64 / (1u64 << 53) as f64;
                // Mostly forward, turning a little: episodes of realistic length.
                if k % 2 == 0 {
                    u * 1.2 - 0.2
                } else {
                    (u - 0.5) * 1.0
                }
            })
            .collect();
        batch
            .step(
                &actions,
                BatchBuffers {
                    obs: &mut obs,
                    reward: &mut r,
                    terminated: &mut te,
                    truncated: &mut tr,
                    terms: &mut terms,
                    final_obs: &mut fo,
                    ended: &mut ended,
                },
            )
            .expect("step");
        episodes += ended.iter().filter(|e| **e).count();
    }
    ((steps * n) as f64 / t.elapsed().as_secs_f64(), episodes)
}

fn main() {
    let args: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| a != "--bench")
        .collect();
    let others: Vec<String> = args
        .first()
        .map(|s| s.split(',').map(String::from).collect())
        .unwrap_or_else(|| vec!["ipg".into(), "ipg".into()]);
    let steps: usize = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(400);
    for (n, threads) in [(1, 1), (1, 2), (16, 2)] {
        let (rate, episodes) = run(&others, n, steps, threads);
        println!(
            "{} | {n} env(s), {threads} thread(s): {rate:.0} env steps/s ({episodes} episodes ended in {steps} steps)",
            others.join(",")
        );
    }
}
