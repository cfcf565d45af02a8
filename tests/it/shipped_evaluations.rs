//! An evaluation sent to another process (`Evaluation::bundle` -> JSON ->
//! `Evaluation::from_bundle`, what Ray workers do) runs the same episodes as `evaluate`
//! at home, needs none of the scene's files there, and refuses to run when it would not
//! be the same evaluation; the records folder appends each (variant, seed) once.

use crate::common;
use ipgsim::eval::{EvalBundle, EvalError, EvalOptions, Evaluation, RecordsFolder, evaluate};
use ipgsim::registry::Registry;

/// A scene in a folder of its own, with a profile only that folder has.
fn scene_with_own_profile(dir: &std::path::Path) -> std::path::PathBuf {
    let text = std::fs::read_to_string(common::root().join("scenarios/hallway_wide.yaml"))
        .unwrap()
        .replace("max_steps: 400", "max_steps: 120");
    let file = dir.join("scene.yaml");
    std::fs::write(&file, text).unwrap();
    std::fs::create_dir(dir.join("agents")).unwrap();
    std::fs::write(
        dir.join("agents/slow_walker.yaml"),
        "# a slow blind walker, only in this folder\nradius: 0.3\nlimits: {v_max: 0.6}\nplanner: {type: blind}\n",
    )
    .unwrap();
    file
}

fn options(scene: &std::path::Path, out: &std::path::Path) -> EvalOptions {
    EvalOptions {
        scene: scene.display().to_string(),
        mixes: vec![
            vec!["slow_walker".into(), "orca".into()],
            vec!["blind".into()],
        ],
        agents: Some(2),
        seeds: 0..5,
        out: out.to_path_buf(),
        solo: false,
        registry: Some(Registry::linked()),
        ..Default::default()
    }
}

fn sorted_lines(records: &[ipgsim::eval::EpisodeRecord]) -> Vec<String> {
    let mut v: Vec<String> = records
        .iter()
        .map(|r| serde_json::to_string(r).unwrap())
        .collect();
    v.sort();
    v
}

#[test]
fn a_bundled_evaluation_runs_the_same_episodes_without_the_scene_files() {
    let dir = tempfile::tempdir().unwrap();
    let scene = scene_with_own_profile(dir.path());
    let home = evaluate(&options(&scene, &dir.path().join("home"))).unwrap();
    assert_eq!(home.records.len(), 10);

    let eval = Evaluation::prepare(&options(&scene, &dir.path().join("away"))).unwrap();
    let json = serde_json::to_string(&eval.bundle().unwrap()).unwrap();
    // The receiving side has none of the files: the profile is gone, the scene changed.
    std::fs::remove_file(dir.path().join("agents/slow_walker.yaml")).unwrap();
    std::fs::write(&scene, "name: something else\n").unwrap();
    let bundle: EvalBundle = serde_json::from_str(&json).unwrap();
    let away = Evaluation::from_bundle(&bundle, &Registry::linked()).unwrap();
    assert_eq!(away.fingerprint, eval.fingerprint);
    assert_eq!(away.labels(), eval.labels());
    // Any pairs, in any grouping, give the records evaluate wrote.
    let pairs = away.pairs();
    let mut records = away.run_pairs(&pairs[..3]).unwrap();
    records.extend(away.run_pairs(&pairs[3..]).unwrap());
    assert_eq!(sorted_lines(&records), sorted_lines(&home.records));
}

#[test]
fn a_bundle_from_another_version_or_scene_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let scene = scene_with_own_profile(dir.path());
    let eval = Evaluation::prepare(&options(&scene, &dir.path().join("out"))).unwrap();
    let bundle = eval.bundle().unwrap();

    let mut old = bundle.clone();
    old.version = "0.0.1".into();
    let e = Evaluation::from_bundle(&old, &Registry::linked()).unwrap_err();
    assert!(matches!(e, EvalError::Bundle { .. }), "{e}");
    assert!(e.to_string().contains("made by ipgsim 0.0.1"), "{e}");

    // A scene that reads differently is another evaluation (another fingerprint).
    let mut other = bundle.clone();
    other.scene_yaml = other.scene_yaml.replace("max_steps: 120", "max_steps: 121");
    assert_ne!(other.scene_yaml, bundle.scene_yaml);
    let e = Evaluation::from_bundle(&other, &Registry::linked()).unwrap_err();
    assert!(e.to_string().contains("not the one sent"), "{e}");

    // A plugin missing on the receiving machine is named.
    let mut plugin = bundle;
    plugin.plugins = vec!["/no/such/dir/libsocial_force.so".into()];
    let e = Evaluation::from_bundle(&plugin, &Registry::linked()).unwrap_err();
    let m = e.to_string();
    assert!(
        m.contains("/no/such/dir/libsocial_force.so") && m.contains("cannot be loaded here"),
        "{m}"
    );
}

#[test]
fn records_arrive_once_and_the_folder_has_one_writer() {
    let dir = tempfile::tempdir().unwrap();
    let scene = scene_with_own_profile(dir.path());
    let out = dir.path().join("out");
    let eval = Evaluation::prepare(&options(&scene, &out)).unwrap();
    let mut folder = RecordsFolder::open(&out, &eval.fingerprint).unwrap();
    assert!(matches!(
        RecordsFolder::open(&out, &eval.fingerprint),
        Err(EvalError::Busy { .. })
    ));
    let pending = folder.pending(&eval);
    assert_eq!(pending.len(), 10);
    let first = eval.run(pending[0].0, pending[0].1).unwrap();
    assert!(folder.append(first.clone()).unwrap());
    // The same episode again (a task that ran twice): not written.
    assert!(!folder.append(first).unwrap());
    for r in eval.run_pairs(&pending[1..]).unwrap() {
        assert!(folder.append(r).unwrap());
    }
    let report = folder.finish(&eval).unwrap();
    assert_eq!((report.ran, report.resumed), (10, 0));
    let lines = std::fs::read_to_string(out.join("episodes.jsonl")).unwrap();
    assert_eq!(lines.lines().count(), 10);

    // The same as evaluate into another folder, summaries byte for byte (the summary's
    // command line names the folder: same relative name in two working folders).
    let again = evaluate(&options(&scene, &dir.path().join("cli"))).unwrap();
    assert_eq!(again.summary, report.summary);
    assert_eq!(
        std::fs::read(out.join("summary.csv")).unwrap(),
        std::fs::read(dir.path().join("cli/summary.csv")).unwrap()
    );
    // Reopened, nothing is pending and everything resumes.
    let folder = RecordsFolder::open(&out, &eval.fingerprint).unwrap();
    assert!(folder.pending(&eval).is_empty());
    assert_eq!(folder.finish(&eval).unwrap().resumed, 10);
}

#[test]
fn a_bundled_evaluation_of_a_recording_carries_the_recording() {
    let dir = tempfile::tempdir().unwrap();
    let src = common::root().join("recordings/hallway_meeting");
    let copy = dir.path().join("meeting");
    std::fs::create_dir_all(copy.join("agents")).unwrap();
    for f in ["blind.yaml", "orca.yaml", "recording.csv"] {
        std::fs::copy(src.join(f), copy.join(f)).unwrap();
    }
    for f in ["pedestrian_blind.yaml", "pedestrian_orca.yaml"] {
        std::fs::copy(src.join("agents").join(f), copy.join("agents").join(f)).unwrap();
    }
    let opts = |out: &str| EvalOptions {
        scene: copy.join("blind.yaml").display().to_string(),
        mixes: vec![vec![], vec!["pedestrian_orca".into()]],
        seeds: 0..2,
        out: dir.path().join(out),
        solo: false,
        recording: Some(copy.join("recording.csv")),
        registry: Some(Registry::linked()),
        ..Default::default()
    };
    let home = evaluate(&opts("home")).unwrap();
    assert!(
        home.records
            .iter()
            .all(|r| r.agents.iter().all(|a| a.ade.is_some()))
    );
    let bundle = Evaluation::prepare(&opts("away"))
        .unwrap()
        .bundle()
        .unwrap();
    let json = serde_json::to_string(&bundle).unwrap();
    std::fs::remove_dir_all(&copy).unwrap();
    let away = Evaluation::from_bundle(&serde_json::from_str(&json).unwrap(), &Registry::linked())
        .unwrap();
    let records = away.run_pairs(&away.pairs()).unwrap();
    assert_eq!(sorted_lines(&records), sorted_lines(&home.records));
}
