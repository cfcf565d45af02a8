//! Fitting agents to recordings: recordings made by ipgsim itself with known parameters
//! (and position noise) are fitted back from other values, for IPG and ORCA agents; a
//! fit is the same at any thread count; parameters, ranges and agents that cannot be
//! fitted are refused with what is allowed.

use std::fmt::Write;
use std::path::Path;

use ipgsim::Scene;
use ipgsim::eval::fit::{BoundsFrom, FitError, FitOptions, fit};
use ipgsim::recording::{Recording, Resampled};
use rand::SeedableRng;
use rand_distr::{Distribution, Normal};

/// A profile made from the built-in `name` with its `v_max` and its planner's
/// `safety_distance` (when it has one) set, drawn ranges removed, and a goal tolerance
/// of 2 cm: agents end where their goals are, so that a recording's last positions are
/// the goals (within 2 cm) and a replay meets the same interaction.
fn profile(name: &str, v_max: f64, safety_distance: f64) -> String {
    let text = ipgsim::builtin::profile(name).unwrap();
    let mut out = String::new();
    let mut skip_randomize = false;
    for line in text.lines() {
        let trimmed = line.trim_start();
        if skip_randomize && line.starts_with("    ") {
            continue;
        }
        skip_randomize = false;
        if trimmed.starts_with("randomize:") {
            skip_randomize = true;
            continue;
        }
        let line = if trimmed.starts_with("v_max:") {
            format!("  v_max: {v_max}")
        } else if trimmed.starts_with("safety_distance:") {
            format!("  safety_distance: {safety_distance}")
        } else if trimmed.starts_with("goal_tolerance:") {
            "goal_tolerance: 0.02".to_string()
        } else {
            line.to_string()
        };
        let _ = writeln!(out, "{line}");
    }
    out
}

/// Two ORCA agents crossing an open room at right angles.
const OPEN_CROSSING: &str = "name: open_crossing
dt: 0.1
max_steps: 300
boundary: {min: [-7.0, -7.0], max: [7.0, 7.0]}
agents:
  - name: eastward
    profile: orca
    start: {position: [-5.0, 0.3]}
    goal: {position: [5.0, 0.3]}
  - name: northward
    profile: orca
    start: {position: [0.0, -5.0]}
    goal: {position: [0.0, 5.0]}
";

/// The built-in scene `scene` (or, with a newline, the scene text itself) with its
/// agents' profiles replaced, in order, by the profiles `(file stem, text)` written
/// into `dir/agents/`.
fn scene_with(dir: &Path, scene: &str, profiles: &[(&str, String)]) -> Scene {
    std::fs::create_dir_all(dir.join("agents")).unwrap();
    for (stem, text) in profiles {
        std::fs::write(dir.join("agents").join(format!("{stem}.yaml")), text).unwrap();
    }
    let mut yaml = if scene.contains('\n') {
        scene.to_string()
    } else {
        ipgsim::builtin::scenario(scene).unwrap().to_string()
    };
    for (stem, _) in profiles {
        let at = yaml
            .match_indices("profile: ")
            .map(|(i, _)| i)
            .find(|&i| !yaml[i + 9..].starts_with("__"))
            .unwrap();
        let end = at + yaml[at..].find('\n').unwrap();
        yaml.replace_range(at..end, &format!("profile: __{stem}"));
    }
    let yaml = yaml.replace("profile: __", "profile: ");
    let path = dir.join("scene.yaml");
    std::fs::write(&path, yaml).unwrap();
    Scene::load(path.to_str().unwrap()).unwrap()
}

/// A recording of `scene` run to its end: `time,agent,x,y` with Gaussian noise of
/// `noise` m on every position (no headings or speeds: they are estimated, as for data).
fn record(scene: &Scene, noise: f64, seed: u64) -> Resampled {
    let mut sim = scene.simulation().unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let normal = Normal::new(0.0, noise.max(1e-300)).unwrap();
    let mut csv = String::from("time,agent,x,y\n");
    let mut note = |sim: &ipgsim::Simulation, csv: &mut String| {
        for (a, s) in scene.agents.iter().zip(&sim.world().states) {
            let (dx, dy) = if noise > 0.0 {
                (normal.sample(&mut rng), normal.sample(&mut rng))
            } else {
                (0.0, 0.0)
            };
            let _ = writeln!(
                csv,
                "{},{},{},{}",
                sim.time(),
                a.spec.name,
                s.x + dx,
                s.y + dy
            );
        }
    };
    note(&sim, &mut csv);
    sim.run(|s| note(s, &mut csv));
    Recording::parse_csv(&csv, "generated.csv")
        .unwrap()
        .resample(scene.settings.dt)
        .unwrap()
}

fn fitted(report: &ipgsim::eval::fit::FitReport, agent: &str, name: &str) -> f64 {
    report
        .parameters
        .iter()
        .find(|p| p.parameter.agent == agent && p.parameter.name == name)
        .unwrap()
        .fitted
}

#[test]
fn a_noisy_recording_is_replayed_by_its_own_parameters_within_its_noise() {
    // The recorded first states (headings and speeds estimated from noisy positions)
    // and last positions set the agents going so that they meet as recorded.
    let dir = tempfile::tempdir().unwrap();
    let truth = scene_with(
        dir.path(),
        "ipg_hallway",
        &[
            ("slow", profile("ipg", 1.0, 1.75)),
            ("fast", profile("ipg", 1.35, 1.3)),
        ],
    );
    for (noise, within) in [(0.0, 0.015), (0.01, 0.035)] {
        let rec = record(&truth, noise, 7);
        let e = ipgsim::eval::recorded::score(&truth, &rec, "generated.csv").unwrap();
        assert!(e.ade < within, "noise {noise} m: ADE {} m", e.ade);
    }
}

#[test]
fn ipg_walking_speeds_are_recovered_from_a_noisy_hallway_recording() {
    let dir = tempfile::tempdir().unwrap();
    let truth = scene_with(
        dir.path(),
        "ipg_hallway",
        &[
            ("slow", profile("ipg", 1.0, 1.75)),
            ("fast", profile("ipg", 1.35, 1.3)),
        ],
    );
    let rec = record(&truth, 0.01, 7);
    let start = dir.path().join("start");
    let scene = scene_with(
        &start,
        "ipg_hallway",
        &[
            ("walker", profile("ipg", 1.2, 1.75)),
            ("walker2", profile("ipg", 1.2, 1.3)),
        ],
    );
    let options = FitOptions {
        params: vec!["v_max".into()],
        bounds: [("v_max".to_string(), [0.8, 1.6])].into(),
        starts: 2,
        iterations: 14,
        ..FitOptions::default()
    };
    let f = fit(&scene, &rec, "generated.csv", &options).unwrap();
    let r = &f.report;
    assert!(r.cost_before > 0.1, "the starting values do not fit: {r:?}");
    assert!(r.after.ade < 0.05, "ADE after fitting {}", r.after.ade);
    for (agent, v) in [("left", 1.0), ("right", 1.35)] {
        let got = fitted(r, agent, "v_max");
        assert!(
            (got - v).abs() < 0.05,
            "{agent}: v_max {got}, recorded with {v}"
        );
    }
    assert!(r.decoupled.len() == 2 && r.evaluations > 10, "{r:?}");
    assert!(
        r.parameters
            .iter()
            .all(|p| p.parameter.bounds_from == BoundsFrom::Given)
    );
    // The fitted scene is the one scored: it replays the recording as well.
    let again = ipgsim::eval::recorded::score(&f.scene, &rec, "generated.csv").unwrap();
    assert!((again.ade - r.after.ade).abs() < 1e-9, "{again:?}");
}

/// Recordings of `scene` made with the IPG agents' top speeds `truth` (1 cm noise), fitted
/// back from 1.2 m/s: the speeds within `within` m/s, ADE under 5 cm.
fn recover_speeds(scene: &str, truth: &[f64], within: f64) {
    let dir = tempfile::tempdir().unwrap();
    let names: Vec<String> = (0..truth.len()).map(|i| format!("walker{i}")).collect();
    let made: Vec<(&str, String)> = names
        .iter()
        .zip(truth)
        .map(|(n, &v)| (n.as_str(), profile("ipg", v, 1.5)))
        .collect();
    let rec = record(&scene_with(dir.path(), scene, &made), 0.01, 3);
    let start: Vec<(&str, String)> = names
        .iter()
        .map(|n| (n.as_str(), profile("ipg", 1.2, 1.5)))
        .collect();
    let fitting = scene_with(&dir.path().join("start"), scene, &start);
    let options = FitOptions {
        params: vec!["v_max".into()],
        bounds: [("v_max".to_string(), [0.7, 1.5])].into(),
        starts: 2,
        iterations: 14,
        ..FitOptions::default()
    };
    let f = fit(&fitting, &rec, "generated.csv", &options).unwrap();
    let r = &f.report;
    assert!(
        r.after.ade < 0.05,
        "{scene}: ADE after fitting {}: {:?}",
        r.after.ade,
        r.after
    );
    for (track, v) in rec.tracks.iter().zip(truth) {
        let got = fitted(r, &track.agent, "v_max");
        assert!(
            (got - v).abs() < within,
            "{scene}, {}: v_max {got}, recorded with {v}",
            track.agent
        );
    }
}

#[test]
fn ipg_speeds_are_recovered_for_three_agents_at_a_t_junction() {
    recover_speeds("ipg_t_intersection_wide", &[1.05, 1.3, 0.9], 0.06);
}

#[test]
fn ipg_speeds_are_recovered_for_two_agents_at_a_t_junction() {
    recover_speeds("ipg_t_intersection", &[1.0, 1.3], 0.06);
}

/// A small ORCA fit (cheap episodes): both agents' `v_max`, and ORCA's `time_horizon`
/// of the first.
fn orca_fit(dir: &Path) -> ipgsim::eval::fit::Fit {
    let truth = scene_with(
        dir,
        OPEN_CROSSING,
        &[
            ("o1", profile("orca", 0.9, 0.0)),
            ("o2", profile("orca", 1.3, 0.0)),
        ],
    );
    let rec = record(&truth, 0.0, 0);
    assert!(rec.steps() < 300, "both arrive in the recording");
    let scene = scene_with(
        &dir.join("start"),
        OPEN_CROSSING,
        &[
            ("p1", profile("orca", 1.2, 0.0)),
            ("p2", profile("orca", 1.3, 0.0)),
        ],
    );
    let options = FitOptions {
        params: vec!["v_max".into(), "time_horizon".into()],
        bounds: [("v_max".to_string(), [0.6, 1.6])].into(),
        agents: vec!["eastward".into()],
        starts: 3,
        iterations: 20,
        seed: 5,
        ..FitOptions::default()
    };
    fit(&scene, &rec, "orca.csv", &options).unwrap()
}

#[test]
fn orca_parameters_are_fitted_too_and_a_fit_is_the_same_at_any_thread_count() {
    let dir = tempfile::tempdir().unwrap();
    let one = crate::common::in_pool(1, || orca_fit(dir.path()));
    let r = &one.report;
    assert!(
        r.after.ade < 0.03,
        "ADE after fitting {}: {r:?}",
        r.after.ade
    );
    assert!(r.after.ade < r.before.ade);
    let v = fitted(r, "eastward", "v_max");
    assert!((v - 0.9).abs() < 0.05, "v_max {v}, recorded with 0.9");
    assert!(r.parameters.iter().all(|p| p.parameter.agent == "eastward"));
    let horizon = r
        .parameters
        .iter()
        .find(|p| p.parameter.name == "time_horizon")
        .unwrap();
    // The profile's time_horizon (2 s) has no range: half to twice it.
    assert_eq!(horizon.parameter.bounds, [1.0, 4.0]);
    assert_eq!(horizon.parameter.bounds_from, BoundsFrom::Default);
    let two = crate::common::in_pool(2, || orca_fit(dir.path()));
    assert_eq!(
        serde_json::to_string(&one.report).unwrap(),
        serde_json::to_string(&two.report).unwrap()
    );
}

#[test]
fn what_cannot_be_fitted_is_refused_with_what_is_allowed() {
    let scene = Scene::load("ipg_hallway").unwrap();
    let dir = tempfile::tempdir().unwrap();
    let short = scene_with(
        dir.path(),
        "ipg_hallway",
        &[
            ("x1", profile("ipg", 1.2, 1.5)),
            ("x2", profile("ipg", 1.2, 1.5)),
        ],
    );
    let mut shorter = short.clone();
    shorter.settings.max_steps = 5;
    let rec = record(&shorter, 0.0, 0);
    let run = |options: FitOptions| fit(&scene, &rec, "r.csv", &options).unwrap_err();

    let e = run(FitOptions {
        params: vec!["safety_distanse".into()],
        ..FitOptions::default()
    });
    let text = e.to_string();
    assert!(matches!(e, FitError::Parameter { .. }), "{e}");
    assert!(
        text.contains("`safety_distanse`")
            && text.contains("safety_distance")
            && text.contains("v_max"),
        "{text}"
    );

    let e = run(FitOptions::default());
    assert!(e.to_string().contains("at least one parameter"), "{e}");

    let e = run(FitOptions {
        params: vec!["v_max".into()],
        bounds: [("radius".to_string(), [0.2, 0.4])].into(),
        ..FitOptions::default()
    });
    assert!(
        e.to_string()
            .contains("`radius` has a range but is not fitted"),
        "{e}"
    );

    let e = run(FitOptions {
        params: vec!["v_max".into()],
        bounds: [("v_max".to_string(), [2.0, 1.0])].into(),
        ..FitOptions::default()
    });
    assert!(e.to_string().contains("low <= high"), "{e}");

    let e = run(FitOptions {
        params: vec!["v_max".into()],
        agents: vec!["nobody".into()],
        ..FitOptions::default()
    });
    let text = e.to_string();
    assert!(
        text.contains("`nobody` is no recorded agent") && text.contains("left"),
        "{text}"
    );

    // A recording on another time grid is refused, naming both steps.
    let coarse = Recording::parse_csv(
        "time,agent,x,y\n0,left,0,0\n1,left,1,0\n0,right,5,0\n1,right,4,0\n",
        "c.csv",
    )
    .unwrap()
    .resample(0.5)
    .unwrap();
    let e = fit(
        &scene,
        &coarse,
        "c.csv",
        &FitOptions {
            params: vec!["v_max".into()],
            ..FitOptions::default()
        },
    )
    .unwrap_err();
    assert!(
        e.to_string().contains("0.5 s") && e.to_string().contains("0.1 s"),
        "{e}"
    );
}

#[test]
fn a_fit_over_several_planner_seeds_scores_the_mean_of_their_errors() {
    let dir = tempfile::tempdir().unwrap();
    let truth = scene_with(
        dir.path(),
        OPEN_CROSSING,
        &[
            ("o1", profile("orca", 0.9, 0.0)),
            ("o2", profile("orca", 1.3, 0.0)),
        ],
    );
    let rec = record(&truth, 0.01, 1);
    let scene = scene_with(
        &dir.path().join("start"),
        OPEN_CROSSING,
        &[
            ("p1", profile("orca", 1.2, 0.0)),
            ("p2", profile("orca", 1.3, 0.0)),
        ],
    );
    let options = FitOptions {
        params: vec!["v_max".into()],
        agents: vec!["eastward".into()],
        seeds: vec![4, 9],
        starts: 1,
        iterations: 6,
        ..FitOptions::default()
    };
    let f = fit(&scene, &rec, "orca.csv", &options).unwrap();
    assert_eq!(f.report.seeds, [4, 9]);
    assert_eq!(f.scene.seed, 4, "the outputs are the first seed's");
    let mut sum = 0.0;
    for seed in [4, 9] {
        let mut s = f.scene.clone();
        s.set_seed(seed);
        sum += ipgsim::eval::recorded::score(&s, &rec, "orca.csv")
            .unwrap()
            .ade;
    }
    assert!(
        (sum / 2.0 - f.report.after.ade).abs() < 1e-9,
        "{sum} {:?}",
        f.report.after
    );
    let e = fit(
        &scene,
        &rec,
        "orca.csv",
        &FitOptions {
            seeds: vec![1, 1],
            ..options
        },
    )
    .unwrap_err();
    assert!(e.to_string().contains("seed 1 is named twice"), "{e}");
}
