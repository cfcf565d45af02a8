//! Every shipped scene validates and runs; the built-in lists match the folders.

use crate::common;
use ipgsim::{Scene, builtin};

fn yaml_stems(dir: &str) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(common::root().join(dir))
        .unwrap()
        .filter_map(|e| {
            let p = e.unwrap().path();
            (p.extension()? == "yaml")
                .then(|| p.file_stem().unwrap().to_string_lossy().into_owned())
        })
        .collect();
    v.sort();
    v
}

#[test]
fn builtin_lists_match_the_folders() {
    let mut s: Vec<String> = builtin::scenario_names()
        .iter()
        .map(|s| s.to_string())
        .collect();
    s.sort();
    assert_eq!(
        s,
        yaml_stems("scenarios"),
        "src/builtin.rs SCENARIOS vs scenarios/"
    );
    let mut p: Vec<String> = builtin::profile_names()
        .iter()
        .map(|s| s.to_string())
        .collect();
    p.sort();
    assert_eq!(
        p,
        yaml_stems("agents"),
        "src/builtin.rs PROFILES vs agents/"
    );
    for (name, text) in builtin::SCENARIOS {
        let on_disk =
            std::fs::read_to_string(common::root().join(format!("scenarios/{name}.yaml"))).unwrap();
        assert_eq!(*text, on_disk);
    }
}

#[test]
fn every_scene_file_validates_and_runs() {
    for stem in yaml_stems("scenarios") {
        let path = common::root().join(format!("scenarios/{stem}.yaml"));
        let scene = Scene::load(path.to_str().unwrap()).unwrap_or_else(|e| panic!("{e}"));
        assert!(
            scene.agents.len() >= 2,
            "{stem}: a default conflicting configuration needs 2+ agents"
        );
        assert!(
            !scene.zones.is_empty(),
            "{stem}: zones for random configurations"
        );
        let mut sim = scene.simulation().unwrap();
        let end = sim.run(|_| {});
        assert!(sim.world().step > 0, "{stem} ran no step");
        assert!(sim.world().step <= scene.settings.max_steps);
        // Blind agents never touch walls: their routes keep clear of obstacles.
        for e in sim.events() {
            assert_ne!(
                e.kind,
                ipgsim::sim::EventKind::ObstacleCollision,
                "{stem}: blind agent hit a wall: {e:?} (end {end:?})"
            );
            assert_ne!(
                e.kind,
                ipgsim::sim::EventKind::BoundaryCollision,
                "{stem}: {e:?}"
            );
        }
    }
}

#[test]
fn every_profile_loads() {
    for stem in yaml_stems("agents") {
        let yaml = common::open_scene(
            "",
            &format!(
                "  - profile: {stem}\n    start: {{position: [0, 0]}}\n    goal: {{position: [3, 0]}}\n"
            ),
        );
        common::scene(&yaml).unwrap_or_else(|e| panic!("{stem}: {e}"));
    }
}

#[test]
fn a_folder_named_like_a_builtin_does_not_shadow_it() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir(dir.path().join("hallway_standard")).unwrap();
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_ipgsim"))
        .args(["validate", "hallway_standard"])
        .current_dir(dir.path())
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}
