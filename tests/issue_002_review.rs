//! Regressions from the review of the foundation (issue 2): inputs that crashed, hung,
//! or were silently wrong.

mod common;
use ipgsim::AgentId;
use ipgsim::sim::{EndReason, EventKind, Outcome};

#[test]
fn a_huge_perception_range_neither_panics_nor_hangs() {
    let yaml = common::open_scene(
        "perception: {range: 1.0e21}",
        "  - {profile: blind, start: {position: [-5, 0]}, goal: {position: [5, 0]}}\n  - {profile: blind, start: {position: [5, 1]}, goal: {position: [-5, 1]}}\n",
    );
    let mut sim = common::scene(&yaml).unwrap().simulation().unwrap();
    assert_eq!(sim.observed_agents(AgentId(0)).unwrap().len(), 1);
    sim.run(|_| {});
    assert!(sim.world().step > 0);
}

#[test]
fn a_start_at_a_circle_centre_is_an_overlap() {
    let yaml = common::open_scene(
        "obstacles:\n  - {shape: circle, center: [0, 0], radius: 1}",
        "  - {profile: blind, start: {position: [0, 0]}, goal: {position: [5, 0]}}\n",
    );
    let e = common::scene(&yaml).unwrap_err();
    assert!(e.message.contains("overlaps obstacles[0]"), "{e}");
}

#[test]
fn start_and_goal_in_one_coarse_cell_behind_a_wall() {
    // 4 km wide map: route cells are 10 m; start and goal share a cell, a box between.
    let yaml = "name: big\nboundary: {min: [-2000, -2000], max: [2000, 2000]}\nobstacles:\n  - {shape: rectangle, center: [5, 5], size: [2, 2]}\nagents:\n  - {profile: blind, start: {position: [1, 5]}, goal: {position: [9, 5]}}\n";
    let mut sim = common::scene(yaml).unwrap().simulation().unwrap();
    let end = sim.run(|_| {});
    assert!(
        sim.events()
            .iter()
            .all(|e| e.kind != EventKind::PlannerError),
        "{:?}",
        sim.events()
    );
    assert_eq!(end, EndReason::AllDone, "{:?}", sim.events());
    assert_eq!(sim.outcome(AgentId(0)), Outcome::Reached);
}

#[test]
fn routes_on_large_maps_do_not_cut_through_thin_walls() {
    let yaml = "name: thin\nboundary: {min: [-500, -500], max: [500, 500]}\nobstacles:\n  - {shape: rectangle, center: [0.6, 0], size: [0.05, 20]}\nagents:\n  - {profile: blind, start: {position: [-5, 0]}, goal: {position: [5, 0]}}\n";
    let mut sim = common::scene(yaml).unwrap().simulation().unwrap();
    let end = sim.run(|_| {});
    assert_eq!(end, EndReason::AllDone, "{:?}", sim.events());
    assert_eq!(sim.outcome(AgentId(0)), Outcome::Reached);
}

#[test]
fn a_crash_on_arrival_is_recorded_even_when_arrivals_are_removed() {
    // Agent a starts inside its goal tolerance and overlapping b (only possible through
    // the API): the contact must count although a is done at once.
    for on_goal in ["stay", "remove"] {
        let yaml = common::open_scene(
            &format!("on_goal: {on_goal}\non_collision: continue"),
            "  - {name: a, profile: blind, start: {position: [0, 0]}, goal: {position: [0.1, 0]}}\n  - {name: b, profile: blind, start: {position: [3, 0]}, goal: {position: [8, 0]}}\n",
        );
        let scene = common::scene(&yaml).unwrap();
        let mut states: Vec<_> = scene.agents.iter().map(|a| a.start).collect();
        states[1].x = 0.5;
        let sim = ipgsim::Simulation::new(
            scene.settings,
            scene.map.clone(),
            scene.agents.iter().map(|a| a.spec.clone()).collect(),
            states,
            scene.build_planners().unwrap(),
        )
        .unwrap();
        assert_eq!(
            sim.outcome(AgentId(0)),
            Outcome::Collided,
            "{on_goal}: {:?}",
            sim.events()
        );
        assert!(sim.metrics()[0].reached_step.is_some());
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

#[test]
fn scene_names_are_plain_folder_names() {
    for bad in ["\"\"", "/tmp/evil", "../up", ".."] {
        let yaml = common::open_scene(
            "",
            "  - {profile: blind, start: {position: [0, 0]}, goal: {position: [3, 0]}}\n",
        )
        .replace("name: open", &format!("name: {bad}"));
        let e = common::scene(&yaml).unwrap_err();
        assert_eq!(e.path, "name", "{bad}: {e}");
    }
}

#[test]
fn a_star_polygon_is_not_convex() {
    let yaml = common::open_scene(
        "obstacles:\n  - {shape: polygon, vertices: [[0, 3], [0.9, -1.2], [-1.4, 1.6], [1.4, 1.6], [-0.9, -1.2]]}",
        "  - {profile: blind, start: {position: [-5, 0]}, goal: {position: [5, 0]}}\n",
    );
    let e = common::scene(&yaml).unwrap_err();
    assert_eq!(e.path, "obstacles[0].vertices", "{e}");
}

#[test]
fn holonomic_speeds_are_magnitudes() {
    let yaml = common::open_scene(
        "",
        "  - {profile: blind, dynamics: holonomic, start: {position: [0, 0], speed: -1}, goal: {position: [3, 0]}}\n",
    );
    let e = common::scene(&yaml).unwrap_err();
    assert!(e.message.contains("outside [0,"), "{e}");
    let yaml = yaml.replace("speed: -1", "velocity: [3, 3]");
    let e = common::scene(&yaml).unwrap_err();
    assert!(e.message.contains("initial speed"), "{e}");
}

#[test]
fn removed_agents_keep_their_csv_rows() {
    let yaml = common::open_scene(
        "on_goal: remove",
        "  - {profile: blind, start: {position: [0, 0]}, goal: {position: [1, 0]}}\n  - {profile: blind, start: {position: [0, 3]}, goal: {position: [6, 3]}}\n",
    );
    let scene = common::scene(&yaml).unwrap();
    let mut sim = scene.simulation().unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("t.csv");
    let mut rec = ipgsim::output::TrajectoryRecorder::new(Some(&path), &sim).unwrap();
    sim.run(|s| rec.record(s).unwrap());
    rec.finish().unwrap();
    let csv = std::fs::read_to_string(&path).unwrap();
    let rows = csv.lines().count() - 1;
    assert_eq!(rows as u64, 2 * (sim.world().step + 1));
    assert!(csv.contains(",removed"));
}

#[test]
fn planner_errors_from_a_profile_have_a_line() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir(dir.path().join("agents")).unwrap();
    std::fs::write(
        dir.path().join("agents/slow.yaml"),
        "radius: 0.3\nplanner:\n  type: blind\n  speed: 0\n",
    )
    .unwrap();
    let yaml = "name: s\nboundary: {min: [-5, -5], max: [5, 5]}\nagents:\n  - {profile: slow, start: {position: [0, 0]}, goal: {position: [3, 0]}}\n";
    let e = ipgsim::Scene::from_yaml(yaml, "s.yaml", Some(dir.path())).unwrap_err();
    assert_eq!(e.path, "planner.speed");
    assert_eq!(e.line, Some(4), "{e}");
}

#[test]
fn an_infinite_boundary_is_rejected() {
    let yaml = "name: inf\nboundary: {min: [-1e308, -1], max: [1e308, 1]}\nagents:\n  - {profile: blind, start: {position: [0, 0]}, goal: {position: [0.5, 0]}}\n";
    let e = common::scene(yaml).unwrap_err();
    assert_eq!(e.path, "boundary", "{e}");
}

#[test]
fn agent_perception_changes_single_fields() {
    let yaml = common::open_scene(
        "perception: {line_of_sight: false, range: 3}",
        "  - {profile: blind, perception: {range: 5}, start: {position: [0, 0]}, goal: {position: [3, 0]}}\n",
    );
    let scene = common::scene(&yaml).unwrap();
    let p = scene.agents[0].spec.perception;
    assert_eq!(p.range, 5.0);
    assert!(!p.line_of_sight, "kept from the scene");
}
