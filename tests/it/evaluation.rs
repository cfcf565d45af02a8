//! Random configurations (`ipgsim sample`), batch evaluation (`ipgsim eval`) and metrics.

use std::path::Path;

use crate::common;

use ipgsim::Scene;
use ipgsim::eval::{EpisodeOutcome, EpisodeRecord, EvalOptions, SampleSpec, evaluate, sample};
use ipgsim::geometry::Vec2;
use ipgsim::sim::Outcome;

fn spec(mix: &[&str], agents: Option<usize>, ablate: &[&str]) -> SampleSpec {
    SampleSpec {
        mix: mix.iter().map(|s| s.to_string()).collect(),
        agents,
        ablate: ablate.iter().map(|s| s.to_string()).collect(),
    }
}

fn zone_of(scene: &Scene, p: [f64; 2]) -> Vec<String> {
    scene
        .zones
        .iter()
        .filter(|(_, z)| z.contains(Vec2::new(p[0], p[1])))
        .map(|(n, _)| n.clone())
        .collect()
}

#[test]
fn samples_are_seeded_valid_and_interactive() {
    for name in [
        "hallway_standard",
        "t_intersection",
        "intersection",
        "u_turn",
    ] {
        let scene = Scene::load(name).unwrap();
        let s = spec(&["ipg", "blind"], Some(3), &[]);
        let a = sample(&scene, &s, 7).unwrap();
        let b = sample(&scene, &s, 7).unwrap();
        let c = sample(&scene, &s, 8).unwrap();
        assert_eq!(
            a.to_yaml().unwrap(),
            b.to_yaml().unwrap(),
            "{name}: same seed"
        );
        assert_ne!(
            a.to_yaml().unwrap(),
            c.to_yaml().unwrap(),
            "{name}: other seed"
        );
        assert_eq!(a.seed, 7);
        assert_eq!(a.agents.len(), 3);
        // The mix cycles: ipg, blind, ipg.
        let profiles: Vec<_> = a
            .agents
            .iter()
            .map(|e| e.profile.clone().unwrap())
            .collect();
        assert_eq!(profiles, ["ipg", "blind", "ipg"], "{name}");
        // Reads back as a valid scene (no overlaps, inside the boundary, clear of walls).
        let concrete = Scene::from_file(&a, "sampled", None).unwrap();
        for (i, e) in a.agents.iter().enumerate() {
            let zs = zone_of(&scene, e.start.position);
            let zg = zone_of(&scene, e.goal.position);
            assert_eq!(zs.len(), 1, "{name}: start {i} in one zone");
            assert_eq!(zg.len(), 1, "{name}: goal {i} in one zone");
            assert_ne!(zs, zg, "{name}: agent {i} starts and ends in one zone");
        }
        let pts: Vec<(Vec2, f64)> = concrete
            .agents
            .iter()
            .flat_map(|a| {
                [
                    (a.start.position(), a.spec.radius),
                    (a.spec.goal.position(), a.spec.radius),
                ]
            })
            .collect();
        for i in 0..pts.len() {
            for j in i + 1..pts.len() {
                assert!(
                    (pts[i].0 - pts[j].0).norm() >= pts[i].1 + pts[j].1,
                    "{name}: bodies {i} and {j} overlap"
                );
            }
        }
    }
}

#[test]
fn two_agents_in_a_hallway_come_from_both_sides() {
    let scene = Scene::load("hallway_standard").unwrap();
    for seed in 0..20 {
        let f = sample(&scene, &spec(&["ipg"], Some(2), &[]), seed).unwrap();
        let sides: Vec<bool> = f.agents.iter().map(|a| a.start.position[0] < 0.0).collect();
        assert_ne!(sides[0], sides[1], "seed {seed}: both start on one side");
    }
}

#[test]
fn profile_ranges_are_drawn_and_written() {
    let dir = tempfile::tempdir().unwrap();
    let agents = dir.path().join("agents");
    std::fs::create_dir(&agents).unwrap();
    std::fs::write(
        agents.join("varied.yaml"),
        "radius: 0.3\nplanner: {type: blind}\nrandomize: {radius: [0.25, 0.4], v_max: [0.8, 1.0]}\n",
    )
    .unwrap();
    let scene_text = Scene::load("hallway_wide").unwrap().file.to_yaml().unwrap();
    let path = dir.path().join("hall.yaml");
    std::fs::write(&path, scene_text).unwrap();
    let scene = Scene::load(path.to_str().unwrap()).unwrap();
    let f = sample(&scene, &spec(&["varied"], Some(4), &[]), 1).unwrap();
    let mut radii = Vec::new();
    for a in &f.agents {
        let r = a.radius.unwrap();
        let v = a.limits.unwrap().v_max.unwrap();
        assert!(
            (0.25..=0.4).contains(&r) && (0.8..=1.0).contains(&v),
            "{r} {v}"
        );
        radii.push(r);
    }
    radii.dedup();
    assert_eq!(radii.len(), 4, "every agent gets its own radius");

    // The profile came from a file beside the scene: the sampled scene names it by its
    // absolute path, so written anywhere else it still finds the same profile.
    let named = f.agents[0].profile.clone().unwrap();
    assert!(
        Path::new(&named).is_absolute() && named.ends_with("varied.yaml"),
        "{named}"
    );
    let elsewhere = tempfile::tempdir().unwrap();
    let copy = elsewhere.path().join("s.yaml");
    std::fs::write(&copy, f.to_yaml().unwrap()).unwrap();
    let back = Scene::load(copy.to_str().unwrap()).unwrap();
    assert_eq!(back.agents[0].spec.radius, f.agents[0].radius.unwrap());

    // Bad ranges are errors naming the profile field.
    std::fs::write(
        agents.join("bad.yaml"),
        "planner: {type: blind}\nrandomize: {radius: [0.4, 0.2]}\n",
    )
    .unwrap();
    let e = sample(&scene, &spec(&["bad"], None, &[]), 0).unwrap_err();
    assert!(e.to_string().contains("randomize.radius"), "{e}");
}

#[test]
fn ablations_switch_the_strategy_off_in_ipg_agents_only() {
    let scene = Scene::load("hallway_standard").unwrap();
    let f = sample(
        &scene,
        &spec(&["ipg", "blind"], Some(2), &["multiple_solutions"]),
        0,
    )
    .unwrap();
    let yaml = f.to_yaml().unwrap();
    let back = Scene::from_yaml(&yaml, "ablated", None).unwrap();
    let json = serde_json::to_value(&back.file.agents[0].planner).unwrap();
    assert_eq!(json["type"], "ipg");
    assert_eq!(json["multiple_solutions"]["enabled"], false);
    assert_eq!(json["conservative"]["enabled"], true);
    assert!(
        back.file.agents[1].planner.is_none(),
        "blind has no such strategy"
    );
}

#[test]
fn bad_sampling_requests_are_clear_errors() {
    let scene = Scene::load("hallway_standard").unwrap();
    let e = sample(&scene, &spec(&["ipg"], None, &["bravery"]), 0).unwrap_err();
    assert!(e.to_string().contains("unknown strategy `bravery`"), "{e}");
    assert!(e.to_string().contains("multiple_solutions"), "{e}");
    let e = sample(&scene, &spec(&["nobody"], None, &[]), 0).unwrap_err();
    assert!(e.to_string().contains("no agent profile `nobody`"), "{e}");
    let e = sample(&scene, &spec(&[], Some(0), &[]), 0).unwrap_err();
    assert!(e.to_string().contains("at least 1"), "{e}");
    let e = sample(&scene, &spec(&["ipg"], Some(200), &[]), 0)
        .map(|_| ())
        .unwrap_err();
    assert!(e.to_string().contains("no room"), "{e}");
    // One zone is a scene error of its own; none is a scene that cannot be sampled.
    let one_zone = "name: open\nboundary: {min: [-5, -5], max: [5, 5]}\nzones: {a: {min: [-5, -5], max: [0, 5]}}\n\
         agents: [{profile: blind, start: {position: [-1, 0]}, goal: {position: [1, 0]}}]\n";
    let e = Scene::from_yaml(one_zone, "open.yaml", None).unwrap_err();
    assert!(e.to_string().contains("one zone is of no use"), "{e}");
    let no_zones = Scene::from_yaml(
        &one_zone.replace("zones: {a: {min: [-5, -5], max: [0, 5]}}\n", ""),
        "open.yaml",
        None,
    )
    .unwrap();
    let e = sample(&no_zones, &spec(&[], None, &[]), 0)
        .map(|_| ())
        .unwrap_err();
    assert!(e.to_string().contains("at least two zones"), "{e}");
}

fn options(out: &Path, seeds: std::ops::Range<u64>) -> EvalOptions {
    EvalOptions {
        scene: "hallway_wide".into(),
        mixes: vec![vec!["blind".into()], vec!["ipg".into(), "blind".into()]],
        agents: Some(2),
        seeds,
        out: out.to_path_buf(),
        steps: Some(250),
        ..Default::default()
    }
}

fn records(out: &Path) -> Vec<EpisodeRecord> {
    std::fs::read_to_string(out.join("episodes.jsonl"))
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect()
}

#[test]
fn eval_streams_resumes_and_summarises() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("ev");
    let r = evaluate(&options(&out, 0..3)).unwrap();
    assert_eq!((r.ran, r.resumed), (6, 0));
    assert_eq!(records(&out).len(), 6);
    for name in ["summary.md", "summary.csv", "summary.svg"] {
        assert!(out.join(name).is_file(), "{name}");
    }
    let csv = std::fs::read_to_string(out.join("summary.csv")).unwrap();
    assert_eq!(csv.lines().count(), 3, "header + one row per mix:\n{csv}");
    assert!(csv.lines().nth(1).unwrap().starts_with("\"blind\",3,"));
    // Each row's last two cells are the 95% interval of its own success count.
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    assert_eq!(
        header[header.len() - 2..],
        ["success_ci95_low", "success_ci95_high"]
    );
    for (row, summary) in csv.lines().skip(1).zip(&r.summary) {
        let cells: Vec<&str> = row.split(',').collect();
        let (lo, hi) = ipgsim::eval::summary::wilson_interval(summary.success, summary.episodes);
        let cell = |k: usize| cells[cells.len() - k].parse::<f64>().unwrap();
        assert!(
            (cell(2) - lo).abs() < 1e-4 && (cell(1) - hi).abs() < 1e-4,
            "{row}"
        );
        let rate = summary.success as f64 / summary.episodes as f64;
        assert!(cell(2) <= rate && rate <= cell(1), "{row}");
    }
    let svg = std::fs::read_to_string(out.join("summary.svg")).unwrap();
    assert_eq!(
        svg.matches("<path").count(),
        2,
        "one interval whisker per mix"
    );
    let before = csv.clone();

    // The same command again runs nothing and writes the same summary.
    let r = evaluate(&options(&out, 0..3)).unwrap();
    assert_eq!((r.ran, r.resumed), (0, 6));
    assert_eq!(
        std::fs::read_to_string(out.join("summary.csv")).unwrap(),
        before
    );

    // A run killed mid-line: the cut line is dropped and its episode run again.
    let path = out.join("episodes.jsonl");
    let text = std::fs::read_to_string(&path).unwrap();
    let cut = text.trim_end().rfind('\n').unwrap() + 1;
    std::fs::write(&path, format!("{}{{\"variant\": \"bli", &text[..cut])).unwrap();
    let r = evaluate(&options(&out, 0..3)).unwrap();
    assert_eq!((r.ran, r.resumed), (1, 5));
    assert_eq!(records(&out).len(), 6);
    assert_eq!(
        std::fs::read_to_string(out.join("summary.csv")).unwrap(),
        before
    );

    // More seeds extend the file; the summary covers exactly the seeds asked for.
    let r = evaluate(&options(&out, 0..4)).unwrap();
    assert_eq!((r.ran, r.resumed), (2, 6));
    assert_eq!(r.summary[0].episodes, 4);

    // Another evaluation in the same folder is refused, nothing is lost.
    let mut other = options(&out, 0..3);
    other.agents = Some(3);
    let e = evaluate(&other).unwrap_err();
    assert!(e.to_string().contains("another evaluation"), "{e}");
    assert_eq!(records(&out).len(), 8);
}

#[test]
fn a_duplicated_record_counts_once() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("ev");
    let before = evaluate(&options(&out, 0..3)).unwrap();
    let path = out.join("episodes.jsonl");
    let text = std::fs::read_to_string(&path).unwrap();
    let first = text.lines().next().unwrap();
    std::fs::write(&path, format!("{text}{first}\n")).unwrap();
    let r = evaluate(&options(&out, 0..3)).unwrap();
    assert_eq!((r.ran, r.records.len()), (0, 6));
    assert_eq!(r.summary, before.summary);
}

#[test]
fn a_second_evaluation_into_a_busy_folder_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("ev");
    std::fs::create_dir_all(&out).unwrap();
    // What a running `ipgsim eval` holds.
    let held = std::fs::File::create(out.join(".eval.lock")).unwrap();
    held.lock().unwrap();
    let e = evaluate(&options(&out, 0..2)).unwrap_err();
    assert!(
        e.to_string().contains("another `ipgsim eval` is writing"),
        "{e}"
    );
    assert!(!out.join("episodes.jsonl").exists(), "nothing written");
    drop(held);
    assert_eq!(evaluate(&options(&out, 0..2)).unwrap().ran, 4);
}

#[test]
fn eval_results_do_not_depend_on_the_thread_count() {
    let dir = tempfile::tempdir().unwrap();
    let run = |threads: usize| {
        let out = dir.path().join(format!("t{threads}"));
        let opts = EvalOptions {
            scene: "hallway_standard".into(),
            mixes: vec![vec!["ipg".into()]],
            ablate: vec!["conservative".into()],
            steps: Some(120),
            ..options(&out, 0..2)
        };
        common::in_pool(threads, || evaluate(&opts).unwrap());
        let mut rs = records(&out);
        rs.sort_by_key(|r| (r.variant.clone(), r.seed));
        (
            rs,
            std::fs::read_to_string(out.join("summary.csv")).unwrap(),
        )
    };
    let (a, sa) = run(1);
    let (b, sb) = run(2);
    assert_eq!(a, b);
    assert_eq!(sa, sb);
    assert_eq!(a.len(), 4);
}

#[test]
fn metrics_of_known_episodes() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("ev");
    // Blind agents alone in the wide hallway go straight: nothing to wait for.
    let opts = EvalOptions {
        mixes: vec![vec!["blind".into()]],
        agents: Some(1),
        ..options(&out, 0..3)
    };
    evaluate(&opts).unwrap();
    for r in records(&out) {
        assert_eq!(r.outcome, EpisodeOutcome::Success);
        let a = &r.agents[0];
        assert_eq!(a.outcome, Outcome::Reached);
        assert_eq!(a.extra_time, Some(0.0), "alone is alone");
        let eff = a.path_efficiency.unwrap();
        assert!(eff > 0.9 && eff < 1.05, "efficiency {eff}");
        assert!(a.path_length >= a.route_length - 0.25);
        assert_eq!(a.deadlock_windows, 0);
        assert!(a.stalled_time <= 0.2, "{}", a.stalled_time);
        assert!(a.min_agent_clearance.is_none(), "nobody else");
        assert!(a.jerk_rms.unwrap().is_finite());
    }

    // Two blind agents head-on in the narrow hallway collide.
    let out2 = dir.path().join("ev2");
    let opts = EvalOptions {
        scene: "hallway_standard".into(),
        mixes: vec![vec!["blind".into()]],
        agents: Some(2),
        ..options(&out2, 0..3)
    };
    let r = evaluate(&opts).unwrap();
    assert_eq!(r.summary[0].collision, 3, "{}", r.markdown);
    for rec in records(&out2) {
        assert!(rec.agents.iter().all(|a| a.outcome == Outcome::Collided));
        assert!(rec.agents[0].min_agent_clearance.unwrap() <= 0.0);
        // Both walk into each other.
        for a in &rec.agents {
            assert!(a.impact_speed.unwrap() > 0.05, "{:?}", a.impact_speed);
        }
    }
    assert!(r.markdown.contains("| struck another |"), "{}", r.markdown);
    assert!(
        r.markdown.contains("| blind | blind | 6 | 0 | 6 | 0 | 6 |"),
        "{}",
        r.markdown
    );
}

#[test]
fn ablations_combine_with_plus() {
    let dir = tempfile::tempdir().unwrap();
    let opts = EvalOptions {
        mixes: vec![vec!["ipg".into()]],
        ablate: vec![
            "conservative".into(),
            "multiple_solutions+safety_filter".into(),
        ],
        ..options(dir.path(), 0..1)
    };
    let labels: Vec<String> = ipgsim::eval::variants(&opts)
        .iter()
        .map(|v| v.label())
        .collect();
    assert_eq!(
        labels,
        [
            "ipg",
            "ipg -conservative",
            "ipg -multiple_solutions -safety_filter"
        ]
    );
    let scene = Scene::load("hallway_standard").unwrap();
    let v = &ipgsim::eval::variants(&opts)[2];
    let f = sample(&scene, v, 0).unwrap();
    let json = serde_json::to_value(&f.agents[0].planner).unwrap();
    assert_eq!(json["multiple_solutions"]["enabled"], false);
    assert_eq!(json["safety_filter"], false);
    assert_eq!(json["conservative"]["enabled"], true);
}
