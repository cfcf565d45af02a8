//! Recordings against simulations: an ipgsim run's own trajectory.csv read back as a
//! recording is matched exactly by the same run (ADE 0) and not by a run with other
//! parameters; files with bad lines are refused at their line and column.

use ipgsim::Scene;
use ipgsim::output::TrajectoryRecorder;
use ipgsim::recording::compare::displacement_errors;
use ipgsim::recording::{Format, Recording, RecordingError};

/// `scene` run to its end: every agent's position at every step.
fn positions(scene: &Scene, csv: Option<&std::path::Path>) -> Vec<Vec<[f64; 2]>> {
    let mut sim = scene.simulation().unwrap();
    let mut out: Vec<Vec<[f64; 2]>> = vec![Vec::new(); scene.agents.len()];
    let mut rec = csv.map(|p| TrajectoryRecorder::new(p, &sim).unwrap());
    let mut note = |sim: &ipgsim::Simulation| {
        for (i, s) in sim.world().states.iter().enumerate() {
            out[i].push([s.x, s.y]);
        }
    };
    note(&sim);
    sim.run(|sim| {
        note(sim);
        if let Some(r) = &mut rec {
            r.record(sim).unwrap();
        }
    });
    if let Some(r) = rec {
        r.finish().unwrap();
    }
    out
}

#[test]
fn a_run_read_back_as_a_recording_is_matched_by_itself_only() {
    let scene = Scene::load("ipg_hallway").unwrap();
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("trajectory.csv");
    let original = positions(&scene, Some(&csv));
    let rec = Recording::load(&csv, Recording::format_of(&csv)).unwrap();
    assert_eq!(Recording::format_of(&csv), Format::Csv);
    assert_eq!(rec.tracks.len(), scene.agents.len());
    let grid = rec.resample(scene.settings.dt).unwrap();
    assert_eq!(grid.steps(), original[0].len());
    let same = displacement_errors(&grid, &original);
    assert!(same.ade < 1e-9 && same.fde < 1e-9, "{same:?}");
    // The recorded headings and speeds are the run's.
    let s = &grid.tracks[0].states[40];
    assert!(s.v > 0.1, "{s:?}");

    // Another safety distance for the first agent: another interaction.
    let root = crate::common::root();
    let yaml = std::fs::read_to_string(root.join("scenarios/ipg_hallway.yaml")).unwrap();
    let changed = yaml.replacen(
        "    profile: ipg\n",
        "    profile: ipg\n    planner: {type: ipg, safety_distance: 0.9}\n",
        1,
    );
    assert_ne!(changed, yaml, "the first agent takes an inline planner");
    let other =
        Scene::from_yaml(&changed, "ipg_hallway.yaml", Some(&root.join("scenarios"))).unwrap();
    let moved = displacement_errors(&grid, &positions(&other, None));
    assert!(moved.ade > 0.01, "{moved:?}");
}

#[test]
fn bad_recordings_are_refused_at_their_line_and_column() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("walk.txt");
    std::fs::write(&path, "10 1 0.0 0.0\n20 1 0.5 nan?\n").unwrap();
    let e = Recording::load(&path, Recording::format_of(&path)).unwrap_err();
    assert!(
        matches!(
            e,
            RecordingError::Syntax {
                line: 2,
                column: 10,
                ..
            }
        ),
        "{e}"
    );
    assert!(
        e.to_string()
            .starts_with(&format!("{}:2:10: `y` must be a number", path.display())),
        "{e}"
    );
    let missing = dir.path().join("none.csv");
    let e = Recording::load(&missing, Format::Csv).unwrap_err();
    assert!(e.to_string().contains("cannot read"), "{e}");
}

/// Two blind agents crossing an open hall at `speed`, one turning round a box.
fn blind_walk(speed: f64) -> Scene {
    let planner = format!("planner: {{type: blind, speed: {speed}}}");
    let yaml = crate::common::open_scene(
        "obstacles:\n  - {shape: rectangle, center: [0, 0], size: [2, 2]}",
        &format!(
            "  - {{name: west, profile: blind, {planner}, start: {{position: [-6, 0]}}, goal: {{position: [6, 0.5]}}}}\n\
             \x20 - {{name: east, profile: blind, {planner}, start: {{position: [5, 3]}}, goal: {{position: [-6, 3]}}}}\n"
        ),
    );
    crate::common::scene(&yaml).unwrap()
}

#[test]
fn a_scene_set_going_as_its_recording_starts_reconstructs_it() {
    // The recording of a run; the scene replayed from its recorded first states to its
    // recorded last positions (not the scene's goals: up to their tolerance off).
    let scene = blind_walk(1.0);
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("trajectory.csv");
    positions(&scene, Some(&csv));
    let grid = Recording::load(&csv, Format::Csv)
        .unwrap()
        .resample(scene.settings.dt)
        .unwrap();
    let own = ipgsim::eval::recorded::score(&scene, &grid, "trajectory.csv").unwrap();
    // They stop within their goal tolerance (0.2 m) of the recorded last positions.
    assert!(own.ade < 0.1 && own.fde < 0.21, "{own:?}");
    // Slower agents are far from it.
    let slow = ipgsim::eval::recorded::score(&blind_walk(0.7), &grid, "trajectory.csv").unwrap();
    assert!(slow.ade > 0.3, "{slow:?}");
    // A recording of other agents is refused, naming them.
    let text = "time,agent,x,y\n0,ghost,0,0\n1,ghost,1,0\n0,west,0,1\n1,west,1,1\n";
    let grid = Recording::parse_csv(text, "g.csv")
        .unwrap()
        .resample(0.1)
        .unwrap();
    let e = ipgsim::eval::recorded::score(&scene, &grid, "g.csv").unwrap_err();
    assert!(
        e.to_string().contains("`ghost` is no agent of the scene"),
        "{e}"
    );
    assert!(e.to_string().contains("west, east"), "{e}");
}

#[test]
fn a_recording_spanning_ages_is_refused_not_allocated() {
    let text = "time,agent,x,y\n0,a,0,0\n1e300,a,1,0\n";
    let e = Recording::parse_csv(text, "long.csv")
        .unwrap()
        .resample(0.1)
        .unwrap_err();
    assert!(e.to_string().contains("more than 10000000 steps"), "{e}");
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig::with_cases(300))]
    /// Arbitrary lines of plausible pieces: reading and resampling give a value or an
    /// error, never a panic, and whatever resamples has finite states.
    #[test]
    fn arbitrary_recordings_never_panic(
        lines in proptest::collection::vec(
            proptest::collection::vec(
                proptest::prop_oneof![
                    proptest::strategy::Just("0".to_string()),
                    proptest::strategy::Just("1.5".to_string()),
                    proptest::strategy::Just("-3".to_string()),
                    proptest::strategy::Just("1e9".to_string()),
                    proptest::strategy::Just("a".to_string()),
                    proptest::strategy::Just("\"q,\"".to_string()),
                    proptest::strategy::Just("nan".to_string()),
                    proptest::strategy::Just("".to_string()),
                    "[ -~]{0,4}",
                ],
                0..7,
            ),
            0..12,
        ),
        csv in proptest::bool::ANY,
        dt in proptest::prop_oneof![proptest::strategy::Just(0.1), proptest::strategy::Just(0.4), 1e-3..2.0f64],
    ) {
        let sep = if csv { "," } else { " " };
        let mut text = if csv { "time,agent,x,y\n".to_string() } else { String::new() };
        for l in &lines {
            text.push_str(&l.join(sep));
            text.push('\n');
        }
        let rec = if csv {
            Recording::parse_csv(&text, "p.csv")
        } else {
            Recording::parse_pedestrian(&text, "p.txt", 0.04)
        };
        if let Ok(grid) = rec.and_then(|r| r.resample(dt)) {
            for s in grid.tracks.iter().flat_map(|t| &t.states) {
                proptest::prop_assert!(
                    s.x.is_finite() && s.y.is_finite() && s.theta.is_finite() && s.v.is_finite()
                );
            }
        }
    }
}

#[test]
fn an_evaluation_replays_the_recording_a_scene_carries_and_scores_each_mix() {
    let dir = tempfile::tempdir().unwrap();
    let scene = blind_walk(1.0);
    positions(&scene, Some(&dir.path().join("walk.csv")));
    let mut file = scene.file.clone();
    file.recording = Some("walk.csv".into());
    let path = dir.path().join("walk.yaml");
    std::fs::write(&path, file.to_yaml().unwrap()).unwrap();
    let eval = |mixes: Vec<Vec<String>>, agents: Option<usize>, out: &str| {
        ipgsim::eval::evaluate(&ipgsim::eval::EvalOptions {
            scene: path.display().to_string(),
            mixes,
            agents,
            seeds: 0..2,
            solo: false,
            out: dir.path().join(out),
            ..Default::default()
        })
    };
    let own = eval(Vec::new(), None, "own").unwrap();
    let fast = eval(vec![vec!["blind_fast".into()]], None, "fast").unwrap();
    for (r, lo, hi) in [(&own, 0.0, 0.1), (&fast, 0.3, f64::INFINITY)] {
        assert_eq!(r.records.len(), 2);
        for a in r.records.iter().flat_map(|e| &e.agents) {
            let ade = a.ade.expect("every agent is scored against its track");
            assert!(ade >= lo && ade < hi && a.fde.is_some(), "{a:?}");
        }
        assert!(r.markdown.contains("ade (m)") && r.markdown.contains("fde (m)"));
    }
    let csv = std::fs::read_to_string(dir.path().join("own/summary.csv")).unwrap();
    assert!(csv.lines().next().unwrap().contains("ade_mean"), "{csv}");
    // Resumed, not run again.
    let again = eval(Vec::new(), None, "own").unwrap();
    assert_eq!((again.ran, again.resumed), (0, 2));
    // The agents are the recorded ones.
    let e = eval(Vec::new(), Some(3), "three").unwrap_err();
    assert!(
        e.to_string().contains("--agents 3") && e.to_string().contains("2 recorded agents"),
        "{e}"
    );
}
