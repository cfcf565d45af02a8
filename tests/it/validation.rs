//! Each kind of bad scene is rejected with the file, line, column, field path and
//! what is allowed; never a panic.

use crate::common;
use ipgsim::SceneError;

const BASE: &str = "name: t
boundary: {min: [-5, -2], max: [5, 2]}
obstacles:
  - {shape: circle, center: [0, 1.5], radius: 0.4}
agents:
  - name: a
    profile: blind
    start: {position: [-4, 0]}
    goal: {position: [4, 0]}
";

fn err(yaml: &str) -> SceneError {
    match common::scene(yaml) {
        Ok(_) => panic!("accepted:\n{yaml}"),
        Err(e) => e,
    }
}

fn check(e: &SceneError, path: &str, line: u64, words: &[&str]) {
    assert_eq!(e.file, "test.yaml", "{e}");
    assert_eq!(e.path, path, "{e}");
    assert_eq!(e.line, Some(line), "{e}");
    assert!(e.column.is_some(), "{e}");
    for w in words {
        assert!(e.message.contains(w), "`{w}` not in: {e}");
    }
    let shown = e.to_string();
    assert!(shown.starts_with(&format!("test.yaml:{line}:")), "{shown}");
}

#[test]
fn the_base_scene_is_valid() {
    common::scene(BASE).unwrap();
}

#[test]
fn unknown_field() {
    let e = err(&BASE.replace("  - name: a\n", "  - name: a\n    colour: red\n"));
    check(
        &e,
        "agents[0].colour",
        7,
        &["unknown field `colour`", "expected one of", "radius"],
    );
    let e = err(&format!("{BASE}gravity: 9.81\n"));
    check(&e, "gravity", 10, &["unknown field `gravity`"]);
}

#[test]
fn unknown_field_inside_a_planner() {
    let e = err(&BASE.replace("profile: blind", "planner: {type: blind, heading_gian: 1}"));
    check(
        &e,
        "agents[0].planner.heading_gian",
        7,
        &["unknown field", "heading_gain"],
    );
}

#[test]
fn unknown_planner_type_lists_the_known_ones() {
    let e = err(&BASE.replace("profile: blind", "planner: {type: bind}"));
    check(
        &e,
        "agents[0].planner.type",
        7,
        &["unknown planner type `bind`", "blind", "external"],
    );
}

#[test]
fn non_finite_numbers() {
    for (spelling, line, path, replace_in) in [
        (".nan", 4, "obstacles[0].radius", "radius: 0.4"),
        (".inf", 8, "agents[0].start.position[0]", "[-4, 0]"),
        ("-.inf", 8, "agents[0].start.position[0]", "[-4, 0]"),
    ] {
        let bad = match replace_in {
            "radius: 0.4" => format!("radius: {spelling}"),
            _ => format!("[{spelling}, 0]"),
        };
        let e = err(&BASE.replace(replace_in, &bad));
        check(&e, path, line, &["non-finite", spelling]);
    }
}

#[test]
fn non_positive_radius_and_dt() {
    let e = err(&BASE.replace("profile: blind", "profile: blind\n    radius: -0.3"));
    check(&e, "agents[0].radius", 8, &["must be > 0", "-0.3"]);
    let e = err(&format!("{BASE}dt: 0\n"));
    check(&e, "dt", 10, &["must be in [1e-6, 10] s", "got 0"]);
    let e = err(&BASE.replace("radius: 0.4", "radius: 0"));
    check(&e, "obstacles[0].radius", 4, &["must be > 0"]);
}

#[test]
fn min_above_max_limits() {
    let e = err(&BASE.replace("profile: blind", "profile: blind\n    limits: {v_min: 2.0}"));
    check(
        &e,
        "agents[0].limits.v_min",
        8,
        &["v_min (2) must not exceed v_max (1.2)"],
    );
    let e = err(&BASE.replace("profile: blind", "profile: blind\n    limits: {a_max: -1}"));
    check(&e, "agents[0].limits.a_max", 8, &["must be > 0"]);
}

#[test]
fn inverted_boundary() {
    let e = err(&BASE.replace(
        "{min: [-5, -2], max: [5, 2]}",
        "{min: [5, -2], max: [-5, 2]}",
    ));
    check(&e, "boundary", 2, &["min", "below max"]);
}

#[test]
fn starts_overlapping_each_other() {
    let e = err(&format!(
        "{BASE}  - name: b\n    profile: blind\n    start: {{position: [-3.6, 0.1]}}\n    goal: {{position: [4, 1]}}\n"
    ));
    check(
        &e,
        "agents[1].start.position",
        12,
        &["overlaps agent 0 `a`"],
    );
}

#[test]
fn start_overlapping_an_obstacle() {
    let e = err(&BASE.replace("[-4, 0]", "[0, 1.2]"));
    check(
        &e,
        "agents[0].start.position",
        8,
        &["overlaps obstacles[0]"],
    );
}

#[test]
fn start_or_goal_outside_the_boundary() {
    let e = err(&BASE.replace("goal: {position: [4, 0]}", "goal: {position: [6, 0]}"));
    check(&e, "agents[0].goal.position", 9, &["outside the boundary"]);
    let e = err(&BASE.replace("[-4, 0]", "[-4.8, 0]"));
    check(
        &e,
        "agents[0].start.position",
        8,
        &["outside the boundary", "radius 0.35"],
    );
}

#[test]
fn bad_planner_parameter_names_the_field() {
    let e = err(&BASE.replace("profile: blind", "planner: {type: blind, heading_gain: -1}"));
    check(&e, "agents[0].planner.heading_gain", 7, &["must be > 0"]);
}

#[test]
fn missing_profile_lists_where_it_looked() {
    let e = err(&BASE.replace("profile: blind", "profile: nosuch"));
    check(
        &e,
        "agents[0].profile",
        7,
        &["no agent profile `nosuch`", "blind"],
    );
}

#[test]
fn agent_without_planner() {
    let e = err(&BASE.replace("    profile: blind\n", ""));
    check(
        &e,
        "agents[0]",
        6,
        &["needs a `profile` or a `planner`", "blind"],
    );
}

#[test]
fn wrong_types_and_missing_fields() {
    let e = err(&BASE.replace("[-4, 0]", "[-4, zero]"));
    assert_eq!(e.path, "agents[0].start.position[1]", "{e}");
    assert_eq!(e.line, Some(8));
    let e = err(&BASE.replace("    goal: {position: [4, 0]}\n", ""));
    assert!(e.message.contains("missing field `goal`"), "{e}");
    assert_eq!(e.path, "agents[0]", "{e}");
}

#[test]
fn broken_yaml_syntax() {
    let e = err("name: [unclosed\n");
    assert_eq!(e.line, Some(1), "{e}");
    let e = err("");
    assert!(!e.message.is_empty(), "{e}");
}

#[test]
fn duplicate_keys_and_names() {
    let e = err(&BASE.replace(
        "    goal: {position: [4, 0]}\n",
        "    goal: {position: [4, 0]}\n    goal: {position: [3, 0]}\n",
    ));
    check(&e, "agents[0]", 10, &["duplicate"]);
    let e = err(&format!(
        "{BASE}  - name: a\n    profile: blind\n    start: {{position: [-2, 0]}}\n    goal: {{position: [4, 1]}}\n"
    ));
    check(&e, "agents[1].name", 10, &["already used"]);
}

#[test]
fn bad_profile_files_name_the_profile() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir(dir.path().join("agents")).unwrap();
    std::fs::write(
        dir.path().join("agents/slow.yaml"),
        "radius: 0.3\nlimits: {v_max: -1}\nplanner: {type: blind}\n",
    )
    .unwrap();
    let scene = BASE.replace("profile: blind", "profile: slow");
    let e = ipgsim::Scene::from_yaml(&scene, "s.yaml", Some(dir.path())).unwrap_err();
    assert!(e.file.ends_with("slow.yaml"), "{e}");
    assert_eq!(e.path, "limits.v_max");
    assert_eq!(e.line, Some(2));
    // A profile's planner parameter error names the profile too.
    std::fs::write(
        dir.path().join("agents/slow.yaml"),
        "planner: {type: blind, speed: 0}\n",
    )
    .unwrap();
    let e = ipgsim::Scene::from_yaml(&scene, "s.yaml", Some(dir.path())).unwrap_err();
    assert!(e.file.ends_with("slow.yaml"), "{e}");
    assert_eq!(e.path, "planner.speed");
    assert!(e.message.contains("used by agents[0]"), "{e}");
}

#[test]
fn garbage_never_panics() {
    // Mangled variants of a valid scene: every one must give Ok or an error, not a panic.
    let lines: Vec<&str> = BASE.lines().collect();
    for i in 0..lines.len() {
        for cut in [0, 3, 7] {
            let mut l = lines.clone();
            let trimmed = &lines[i][..lines[i].len().min(cut)];
            l[i] = trimmed;
            let _ = common::scene(&l.join("\n"));
        }
    }
    for junk in [
        "- - -",
        "{",
        "agents: 5",
        "name: x\nagents: [{}]",
        "\u{0}",
        "a: !!binary zz",
    ] {
        let _ = common::scene(junk);
    }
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

/// The error of a scene whose one agent uses profile `name` with the text `profile`,
/// from `agents/NAME.yaml` beside it.
fn profile_error(name: &str, profile: &str) -> SceneError {
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir(dir.path().join("agents")).unwrap();
    std::fs::write(dir.path().join(format!("agents/{name}.yaml")), profile).unwrap();
    let yaml = format!(
        "name: s\nboundary: {{min: [-5, -5], max: [5, 5]}}\nagents:\n  - {{profile: {name}, start: {{position: [0, 0]}}, goal: {{position: [3, 0]}}}}\n"
    );
    ipgsim::Scene::from_yaml(&yaml, "s.yaml", Some(dir.path())).unwrap_err()
}

#[test]
fn perception_errors_from_a_profile_point_into_the_profile() {
    let e = profile_error(
        "far",
        "radius: 0.3\nperception:\n  range: -1\nplanner: {type: blind}\n",
    );
    assert!(e.file.ends_with("far.yaml"), "{e}");
    assert_eq!(
        (e.path.as_str(), e.line),
        ("perception.range", Some(3)),
        "{e}"
    );
}

#[test]
fn planner_errors_from_a_profile_have_a_line() {
    let e = profile_error("slow", "radius: 0.3\nplanner:\n  type: blind\n  speed: 0\n");
    assert_eq!(e.path, "planner.speed");
    assert_eq!(e.line, Some(4), "{e}");
}

#[test]
fn an_infinite_boundary_is_rejected() {
    let yaml = "name: inf\nboundary: {min: [-1e308, -1], max: [1e308, 1]}\nagents:\n  - {profile: blind, start: {position: [0, 0]}, goal: {position: [0.5, 0]}}\n";
    let e = common::scene(yaml).unwrap_err();
    assert_eq!(e.path, "boundary.min[0]", "{e}");
    assert!(e.message.contains("within +-1e7 m"), "{e}");
}

/// Two agents on the base map, with `extra` appended to the second agent's entry.
fn two_agents(goal_b: &str) -> String {
    format!(
        "{BASE}  - name: b\n    profile: blind\n    start: {{position: [4, -1]}}\n    goal: {{position: {goal_b}}}\n"
    )
}

#[test]
fn a_heading_in_degrees_is_caught() {
    let e = err(&BASE.replace(
        "start: {position: [-4, 0]}",
        "start: {position: [-4, 0], heading: 180}",
    ));
    check(
        &e,
        "agents[0].start.heading",
        8,
        &["radians", "180 degrees is 3.14159"],
    );
    let e = err(&BASE.replace(
        "goal: {position: [4, 0]}",
        "goal: {position: [4, 0], heading: -90}",
    ));
    check(&e, "agents[0].goal.heading", 9, &["radians"]);
    // A full turn or less is a heading.
    common::scene(&BASE.replace(
        "start: {position: [-4, 0]}",
        "start: {position: [-4, 0], heading: 6.0}",
    ))
    .unwrap();
}

#[test]
fn goals_too_close_for_both_bodies_are_caught_unless_agents_leave() {
    let e = err(&two_agents("[4, 0.1]"));
    check(
        &e,
        "agents[1].goal.position",
        13,
        &["0.100 m", "collide on arrival", "on_goal: remove"],
    );
    common::scene(&format!("on_goal: remove\n{}", two_agents("[4, 0.1]"))).unwrap();
    common::scene(&two_agents("[4, 1.0]")).unwrap();
}

#[test]
fn a_single_zone_is_caught() {
    let one = "zones:\n  west: {min: [-5, -2], max: [-2, 2]}\n";
    let e = err(&format!("{BASE}{one}"));
    check(&e, "zones", 11, &["one zone", "two different zones"]);
    common::scene(&format!(
        "{BASE}{one}  east: {{min: [2, -2], max: [5, 2]}}\n"
    ))
    .unwrap();
}

#[test]
fn orca_neighbor_dist_beyond_the_perception_range_is_caught() {
    let orca = BASE.replace(
        "profile: blind",
        "profile: blind\n    planner: {type: orca, neighbor_dist: 12}",
    );
    let e = err(&orca);
    assert_eq!(e.path, "agents[0].planner.neighbor_dist", "{e}");
    assert!(e.message.contains("perception range (10 m)"), "{e}");
    common::scene(&orca.replace("planner: {", "perception: {range: 12}\n    planner: {")).unwrap();
}

#[test]
fn independent_mistakes_are_reported_together() {
    let yaml = two_agents("[4, 1]")
        .replace("radius: 0.4}", "radius: -0.4}")
        .replace(
            "start: {position: [4, -1]}",
            "start: {position: [4, -1], heading: 270}",
        );
    let e = err(&yaml);
    // The obstacle stops the agents from being checked against it, so it comes alone.
    check(&e, "obstacles[0].radius", 4, &["must be > 0"]);
    assert!(e.more.is_empty(), "{e}");
    let yaml = yaml.replace("radius: -0.4}", "radius: 0.4}").replace(
        "profile: blind\n    start: {position: [-4, 0]}",
        "profile: blind\n    radius: 0\n    start: {position: [-4, 0]}",
    );
    let e = err(&yaml);
    let paths: Vec<&str> = e.all().map(|e| e.path.as_str()).collect();
    assert_eq!(
        paths,
        ["agents[0].radius", "agents[1].start.heading"],
        "{e}"
    );
    // Every one with its own location, one per line.
    let shown = e.to_string();
    assert_eq!(shown.lines().count(), 2, "{shown}");
    assert!(
        shown.lines().all(|l| l.starts_with("test.yaml:")),
        "{shown}"
    );
}

#[test]
fn tabs_and_a_list_where_a_map_belongs_say_how_to_fix_them() {
    let e = err(&BASE.replace("  - name: a\n", "\t- name: a\n"));
    assert!(e.message.contains("indents with spaces only"), "{e}");
    let e = err(&BASE.replace("start: {position: [-4, 0]}", "start: [-4, 0]"));
    assert_eq!(e.path, "agents[0].start", "{e}");
    assert!(e.message.contains("start: {position: [x, y]}"), "{e}");
}

#[test]
fn a_scene_error_debugs_as_its_message() {
    // `fn main() -> Result<(), SceneError>` prints the Debug form.
    let e = err(&BASE.replace("radius: 0.4}", "radius: -0.4}"));
    assert_eq!(format!("{e:?}"), e.to_string());
}
