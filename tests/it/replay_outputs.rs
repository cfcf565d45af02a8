//! Replays as a user meets them through the binary: `run` writes `replay.html` (and
//! `plans.safetensors` with `--record plans`) without changing the trajectory, `eval
//! --replays` keeps the chosen episodes, `view` finds the page.

use std::process::Command;

use ipgsim::output::replay;

fn ipgsim(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_ipgsim"))
        .args(args)
        .current_dir(crate::common::root())
        .output()
        .unwrap()
}

fn ok(o: &std::process::Output) -> String {
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    String::from_utf8_lossy(&o.stdout).into_owned()
}

#[test]
fn recording_plans_leaves_the_trajectory_bit_identical() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("a"), dir.path().join("b"));
    ok(&ipgsim(&[
        "run",
        "ipg_hallway",
        "--out",
        a.to_str().unwrap(),
    ]));
    let stdout = ok(&ipgsim(&[
        "run",
        "ipg_hallway",
        "--out",
        b.to_str().unwrap(),
        "--record",
        "plans",
    ]));
    assert!(stdout.contains("plans.safetensors"), "{stdout}");
    let csv = |d: &std::path::Path| std::fs::read(d.join("trajectory.csv")).unwrap();
    assert_eq!(csv(&a), csv(&b));
    assert!(!a.join(replay::PLANS_FILE).exists());
    let plans = replay::read_plans(&std::fs::read(b.join(replay::PLANS_FILE)).unwrap()).unwrap();
    assert!(!plans.records.is_empty());

    // Both pages hold the run; only the second its plans, the same as the plans file.
    let (ra, rb) = (replay::load_dir(&a).unwrap(), replay::load_dir(&b).unwrap());
    assert_eq!(ra.states, rb.states);
    assert!(!ra.meta.has_plans && rb.meta.has_plans);
    assert_eq!(rb.plans, plans);
    assert_eq!(rb.frames() as u64, rb.meta.steps + 1);
    // The frames are the CSV's rows (f32 of them).
    let text = String::from_utf8(csv(&b)).unwrap();
    let last = text.lines().last().unwrap();
    let f: Vec<&str> = last.split(',').collect();
    let (step, agent): (usize, usize) = (f[0].parse().unwrap(), f[2].parse().unwrap());
    let x: f64 = f[4].parse().unwrap();
    assert!(
        (rb.frame(step)[agent][0] as f64 - x).abs() <= 0.0005,
        "on the 1 mm grid"
    );
}

#[test]
fn eval_keeps_replays_of_failures_and_links_them() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("ev");
    // Blind agents in the hallway collide: every episode is a failure.
    let stdout = ok(&ipgsim(&[
        "eval",
        "hallway_standard",
        "--mix",
        "blind",
        "--seeds",
        "0..3",
        "--no-solo",
        "--out",
        out.to_str().unwrap(),
        "--replays",
        "failures",
    ]));
    assert!(stdout.contains("kept 3 replays"), "{stdout}");
    let index = std::fs::read_to_string(out.join("replays/index.html")).unwrap();
    let records = std::fs::read_to_string(out.join("episodes.jsonl")).unwrap();
    for line in records.lines() {
        let r: serde_json::Value = serde_json::from_str(line).unwrap();
        let page = format!("blind-seed{}.html", r["seed"]);
        assert!(index.contains(&format!("href=\"{page}\"")), "{index}");
        let rep = replay::load_dir(&out.join("replays").join(&page)).unwrap();
        // The replay is the recorded episode.
        assert_eq!(rep.meta.steps, r["steps"].as_u64().unwrap());
        assert!(rep.meta.has_plans);
        let collided = rep
            .meta
            .agents
            .iter()
            .filter(|a| a.outcome == "collided")
            .count();
        let recorded = r["agents"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|a| a["outcome"] == "collided")
            .count();
        assert_eq!(collided, recorded);
    }
    let summary = std::fs::read_to_string(out.join("summary.md")).unwrap();
    assert!(summary.contains("(replays/index.html)"), "{summary}");
    // `view` finds the index of an evaluation folder.
    let shown = ok(&ipgsim(&["view", out.to_str().unwrap(), "--no-open"]));
    assert!(shown.trim().ends_with("index.html"), "{shown}");
}

#[test]
fn view_names_what_it_expected_when_there_is_no_replay() {
    let dir = tempfile::tempdir().unwrap();
    let o = ipgsim(&["view", dir.path().to_str().unwrap(), "--no-open"]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("replay.html") && err.contains("--replays"),
        "{err}"
    );
}
