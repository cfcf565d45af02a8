//! The `ipgsim` binary: outputs, exit codes, listings.

use crate::common::ipgsim;
use std::process::Command;

#[test]
fn run_writes_its_four_outputs() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("o");
    let o = ipgsim(&[
        "run",
        "scenarios/hallway_standard.yaml",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        stdout.contains("collided") && stdout.contains("left") && stdout.contains("right"),
        "{stdout}"
    );

    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("episode.json")).unwrap()).unwrap();
    assert_eq!(json["scene"], "hallway_standard");
    let agents = json["agents"].as_array().unwrap();
    assert_eq!(agents.len(), 2);
    for a in agents {
        for k in [
            "id",
            "name",
            "planner",
            "outcome",
            "time_to_goal",
            "path_length",
            "min_clearance",
        ] {
            assert!(a.get(k).is_some(), "agent lacks {k}: {a}");
        }
        assert_eq!(a["planner"], "blind");
        assert_eq!(a["outcome"], "collided");
        assert!(a["min_clearance"].as_f64().unwrap() < 0.0);
    }
    let events = json["events"].as_array().unwrap();
    let hit = events
        .iter()
        .find(|e| e["kind"] == "agent_collision")
        .expect("collision event");
    assert_eq!(hit["agents"], serde_json::json!([0, 1]));
    let steps = json["steps"].as_u64().unwrap();
    assert_eq!(
        hit["step"].as_u64().unwrap(),
        steps,
        "the episode stopped at the collision"
    );

    let csv = std::fs::read_to_string(out.join("trajectory.csv")).unwrap();
    let mut lines = csv.lines();
    let header = lines.next().unwrap();
    assert!(header.starts_with("step,time,agent,"), "{header}");
    for col in ["x", "y", "theta", "v", "vx", "vy"] {
        assert!(header.split(',').any(|c| c == col), "{header}");
    }
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(
        rows.len() as u64,
        2 * (steps + 1),
        "one row per agent per step from step 0"
    );
    assert_eq!(rows[0][0], "0");
    let last = rows.last().unwrap();
    assert_eq!(last[0].parse::<u64>().unwrap(), steps);

    let svg = std::fs::read_to_string(out.join("trajectory.svg")).unwrap();
    assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
    assert!(svg.contains("class=\"collision\""), "collision mark");
    assert!(svg.matches("<polygon").count() >= 2, "the two walls");
    assert!(svg.contains("polyline"), "paths");
    // No temporary files left behind.
    let names: Vec<String> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    let mut names = names;
    names.sort();
    assert_eq!(
        names,
        [
            "episode.json",
            "replay.html",
            "trajectory.csv",
            "trajectory.svg"
        ],
        "no temporary files, no plans file without --record plans"
    );
}

#[test]
fn run_without_a_scene_runs_the_builtin_demo_anywhere() {
    let dir = tempfile::tempdir().unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_ipgsim"))
        .args(["run", "--out", "demo", "--steps", "30"])
        .current_dir(dir.path())
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let json = std::fs::read_to_string(dir.path().join("demo/episode.json")).unwrap();
    assert!(json.contains("\"ipg_hallway\""), "{json}");
    assert!(json.contains("\"steps\": 30"), "--steps caps the episode");
}

#[test]
fn seed_and_builtin_names_are_accepted() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("o");
    let o = ipgsim(&[
        "run",
        "u_turn_wide",
        "--seed",
        "7",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let json = std::fs::read_to_string(out.join("episode.json")).unwrap();
    assert!(json.contains("\"seed\": 7"), "{json}");
}

#[test]
fn bad_input_exits_2_with_the_location() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.yaml");
    std::fs::write(&bad, "name: x\nboundary: {min: [0, 0], max: [5, 5]}\nagents:\n  - {profile: blind, radius: -1, start: {position: [1, 1]}, goal: {position: [4, 4]}}\n").unwrap();
    for cmd in ["run", "validate"] {
        let o = ipgsim(&[cmd, bad.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(2), "{cmd}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(
            err.contains("bad.yaml:4:") && err.contains("agents[0].radius"),
            "{cmd}: {err}"
        );
    }
    let o = ipgsim(&["run", "no/such/scene.yaml"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("built-in scenes"));
}

#[test]
fn validate_accepts_good_scenes() {
    let o = ipgsim(&["validate", "scenarios/t_intersection.yaml"]);
    assert!(o.status.success());
    assert!(String::from_utf8_lossy(&o.stdout).contains("ok (2 agents"));
}

#[test]
fn planners_lists_the_registered_types() {
    let o = ipgsim(&["planners"]);
    assert!(o.status.success());
    let s = String::from_utf8_lossy(&o.stdout);
    assert!(
        s.lines().any(|l| l.trim() == "blind") && s.lines().any(|l| l.trim() == "external"),
        "{s}"
    );
}

#[test]
fn an_unwritable_output_folder_is_an_error_not_a_panic() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("not_a_dir");
    std::fs::write(&file, "x").unwrap();
    let o = ipgsim(&["run", "hallway_standard", "--out", file.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    assert!(!String::from_utf8_lossy(&o.stderr).contains("panicked"));
}

#[test]
fn sample_prints_a_scene_that_runs() {
    let dir = tempfile::tempdir().unwrap();
    let o = ipgsim(&[
        "sample",
        "t_intersection",
        "--seed",
        "4",
        "--mix",
        "ipg,blind",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let yaml = String::from_utf8_lossy(&o.stdout).into_owned();
    assert!(yaml.starts_with("# Sampled by ipgsim"), "{yaml}");
    assert!(
        yaml.contains("seed: 4") && yaml.contains("profile: blind"),
        "{yaml}"
    );
    // The same seed gives the same bytes; the file runs as any scene.
    let again = ipgsim(&[
        "sample",
        "t_intersection",
        "--seed",
        "4",
        "--mix",
        "ipg,blind",
    ]);
    assert_eq!(o.stdout, again.stdout);
    let file = dir.path().join("s.yaml");
    let o = ipgsim(&[
        "sample",
        "t_intersection",
        "--seed",
        "4",
        "--mix",
        "ipg,blind",
        "--out",
        file.to_str().unwrap(),
    ]);
    assert!(o.status.success());
    assert_eq!(std::fs::read_to_string(&file).unwrap(), yaml);
    let o = ipgsim(&["validate", file.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

#[test]
fn eval_writes_summaries_and_rejects_bad_requests() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("ev");
    let o = ipgsim(&[
        "eval",
        "hallway_wide",
        "--mix",
        "blind",
        "--agents",
        "2",
        "--seeds",
        "0..=1",
        "--steps",
        "200",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(stdout.contains("| blind | 2 |"), "{stdout}");
    assert!(stdout.contains("2 episodes run, 0 resumed"), "{stdout}");
    for f in ["episodes.jsonl", "summary.md", "summary.csv", "summary.svg"] {
        assert!(out.join(f).is_file(), "{f}");
    }
    for (args, needle) in [
        (vec!["--seeds", "5..5"], "holds no seed"),
        (vec!["--seeds", "x"], "not a seed"),
        (vec!["--ablate", "courage"], "unknown strategy"),
        (
            vec!["--mix", "nobody"],
            "error: --mix: no agent profile `nobody`",
        ),
        (vec!["--mix", "ipg,orcaa"], "did you mean `orca`?"),
    ] {
        let mut a = vec!["eval", "hallway_wide", "--out", out.to_str().unwrap()];
        a.extend(args);
        let o = ipgsim(&a);
        assert_eq!(o.status.code(), Some(2), "{a:?}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains(needle), "{a:?}: {err}");
    }
    // The earlier results are still there.
    let lines = std::fs::read_to_string(out.join("episodes.jsonl")).unwrap();
    assert_eq!(lines.lines().count(), 2);
}

#[test]
fn show_prints_a_builtin_to_start_from() {
    let o = ipgsim(&["show", "t_intersection"]);
    assert!(o.status.success());
    let yaml = String::from_utf8_lossy(&o.stdout);
    assert_eq!(yaml, ipgsim::builtin::scenario("t_intersection").unwrap());
    let o = ipgsim(&["show", "ipg_cautious"]);
    assert!(String::from_utf8_lossy(&o.stdout).contains("planner:"));
    let o = ipgsim(&["show", "nothing_like_it"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("no built-in scene or profile"));
}

#[test]
fn builtins_and_planners_describe_themselves() {
    let o = ipgsim(&["builtins"]);
    let text = String::from_utf8_lossy(&o.stdout);
    for (name, _) in ipgsim::builtin::SCENARIOS
        .iter()
        .chain(ipgsim::builtin::PROFILES)
    {
        let line = text
            .lines()
            .find(|l| l.split_whitespace().next() == Some(name))
            .unwrap_or_else(|| panic!("{name} not listed:\n{text}"));
        assert!(
            line.split_whitespace().count() > 1,
            "no description: {line}"
        );
    }
    let o = ipgsim(&["planners"]);
    let text = String::from_utf8_lossy(&o.stdout);
    for param in [
        "  heading_gain: 2.0",
        "  neighbours: 3",
        "  neighbor_dist:",
        "  when_unset:",
    ] {
        assert!(text.contains(param), "`{param}` not in:\n{text}");
    }
}
