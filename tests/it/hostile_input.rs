//! Hostile but fair input: extreme values get a correct run or a clear error naming what
//! is wrong, never a panic.

use crate::common;
use crate::common::ipgsim;

#[test]
fn an_agent_name_longer_than_any_format_width_runs_and_prints() {
    let name = "n".repeat(70_000);
    let yaml = common::open_scene(
        "",
        &format!(
            "  - {{name: {name}, profile: blind, start: {{position: [0, 0]}}, goal: {{position: [1, 0]}}}}\n"
        ),
    );
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("long.yaml");
    std::fs::write(&scene, yaml).unwrap();
    let out = dir.path().join("o");
    let o = ipgsim(&[
        "run",
        scene.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stdout).contains(&name));
}

/// A scene in a fresh folder whose `agents/blind.yaml` is `profile` (bytes), used by the
/// scene's two agents; returns the load error.
fn scene_with_blind_profile(profile: Option<&[u8]>) -> ipgsim::SceneError {
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir(dir.path().join("agents")).unwrap();
    let at = dir.path().join("agents").join("blind.yaml");
    match profile {
        Some(bytes) => std::fs::write(&at, bytes).unwrap(),
        None => std::fs::create_dir(&at).unwrap(), // exists, but is no file
    }
    let yaml = common::open_scene(
        "",
        "  - {profile: blind, start: {position: [0, 0]}, goal: {position: [5, 0]}}\n  - {profile: blind, start: {position: [0, 3]}, goal: {position: [5, 3]}}\n",
    );
    let scene = dir.path().join("s.yaml");
    std::fs::write(&scene, yaml).unwrap();
    ipgsim::Scene::load(scene.to_str().unwrap()).expect_err("must not fall back to the built-in")
}

#[test]
fn a_profile_that_is_not_utf8_is_an_error_at_its_byte_not_the_builtin() {
    let e = scene_with_blind_profile(Some(
        b"description: slow\nradius: 0.35\ndynamics: unicycle\nlimits: {v_max: 0.3}\n# caf\xe9\nplanner: {type: blind}\n",
    ));
    assert!(e.file.ends_with("blind.yaml"), "{e}");
    assert_eq!((e.line, e.column), (Some(5), Some(6)), "{e}");
    assert!(e.message.contains("UTF-8"), "{e}");
    // Two agents use it: one error, not two.
    assert!(e.more.is_empty(), "{e}");
}

#[test]
fn a_profile_path_that_cannot_be_read_is_an_error_naming_it() {
    let e = scene_with_blind_profile(None);
    assert!(e.file.ends_with("blind.yaml"), "{e}");
    assert!(e.message.contains("cannot read"), "{e}");
}

#[test]
fn a_scene_that_is_not_utf8_is_an_error_at_its_byte() {
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("s.yaml");
    std::fs::write(&scene, b"name: x\n# caf\xe9\ndt: 0.1\n").unwrap();
    let e = ipgsim::Scene::load(scene.to_str().unwrap()).unwrap_err();
    assert_eq!((e.line, e.column), (Some(2), Some(6)), "{e}");
}

#[test]
fn steps_and_coordinates_beyond_what_the_numerics_support_are_refused_by_field() {
    let agent = "  - {profile: blind, start: {position: [0, 0]}, goal: {position: [5, 0]}}\n";
    let base = common::open_scene("", agent);
    for (from, to, field) in [
        ("dt: 0.1", "dt: 1.0e308", "dt"),
        ("dt: 0.1", "dt: 1.0e-9", "dt"),
        ("max: [10, 10]", "max: [1.0e300, 10]", "boundary.max[0]"),
    ] {
        let e = common::scene(&base.replace(from, to)).unwrap_err();
        assert_eq!(e.path, field, "{to}: {e}");
        assert!(e.line.is_some(), "{to}: {e}");
    }
    let huge = common::open_scene(
        "obstacles:\n  - {shape: rectangle, center: [0, 5], size: [1.0e308, 1]}",
        agent,
    );
    let e = common::scene(&huge).unwrap_err();
    assert_eq!(e.path, "obstacles[0].size[0]", "{e}");
    // The bounds themselves are fine.
    common::scene(&base.replace("dt: 0.1", "dt: 10")).unwrap();
}

#[test]
fn blank_and_invisible_names_are_refused_where_they_are_written() {
    let agent = |name: &str| {
        format!(
            "  - {{name: {name}, profile: blind, start: {{position: [0, 0]}}, goal: {{position: [5, 0]}}}}\n"
        )
    };
    for bad in [
        r#"" ""#,
        r#""\t""#,
        r#""\ufeffx""#,
        r#""a\0b""#,
        r#"" a""#,
        r#""a\nb""#,
    ] {
        let scene =
            common::open_scene("", &agent("a")).replace("name: open", &format!("name: {bad}"));
        let e = common::scene(&scene).unwrap_err();
        assert_eq!((e.path.as_str(), e.line), ("name", Some(1)), "{bad}: {e}");
        let e = common::scene(&common::open_scene("", &agent(bad))).unwrap_err();
        assert_eq!(e.path, "agents[0].name", "{bad}: {e}");
    }
    // Inner spaces and any script are fine.
    common::scene(&common::open_scene("", &agent(r#""café à deux""#))).unwrap();
}

#[test]
fn a_recorded_crowd_state_with_touching_or_overlapping_bodies_can_start() {
    let two = |x: f64, extra: &str| {
        common::open_scene(
            extra,
            &format!(
                "  - {{profile: blind, radius: 0.35, start: {{position: [0, 0]}}, goal: {{position: [-5, 0]}}}}\n\
                 \x20 - {{profile: blind, radius: 0.35, start: {{position: [{x}, 0]}}, goal: {{position: [5, 0]}}}}\n"
            ),
        )
    };
    // Touching, short by rounding only: as the simulation counts it, not an overlap.
    common::scene(&two(0.699_999_999_999_9, "")).unwrap();
    // A real overlap is refused, with the way out in the message...
    let e = common::scene(&two(0.69, "")).unwrap_err();
    assert_eq!(e.path, "agents[1].start.position", "{e}");
    assert!(e.message.contains("on_collision: continue"), "{e}");
    // ... and starts where contacts are let pass.
    let s = common::scene(&two(0.69, "on_collision: continue")).unwrap();
    let mut sim = s.simulation().unwrap();
    sim.run(|_| {});
    // The contact is counted (the outcome says so), and the run goes on to the goals.
    assert_eq!(
        sim.outcome(ipgsim::AgentId(1)),
        ipgsim::sim::Outcome::Collided
    );
    assert!(sim.metrics().iter().all(|m| m.reached_step.is_some()));
}

#[test]
fn a_run_whose_outputs_cannot_all_be_written_keeps_the_previous_set_whole() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("o");
    let o = out.to_str().unwrap();
    let scene = "scenarios/hallway_standard.yaml";
    assert!(ipgsim(&["run", scene, "--out", o]).status.success());
    let read = |name: &str| std::fs::read(out.join(name)).unwrap();
    let (csv, json) = (read("trajectory.csv"), read("episode.json"));
    // A folder where the picture goes: the run must fail before replacing anything.
    std::fs::remove_file(out.join("trajectory.svg")).unwrap();
    std::fs::create_dir(out.join("trajectory.svg")).unwrap();
    let r = ipgsim(&["run", scene, "--steps", "5", "--out", o]);
    assert!(!r.status.success());
    assert!(String::from_utf8_lossy(&r.stderr).contains("trajectory.svg"));
    assert_eq!(read("trajectory.csv"), csv, "the old csv is kept");
    assert_eq!(read("episode.json"), json, "the old json is kept");
    let left: Vec<_> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".tmp"))
        .collect();
    assert!(left.is_empty(), "temporaries left behind: {left:?}");
}

#[test]
fn a_truncated_library_given_as_a_plugin_is_refused_not_mapped() {
    let bin = std::fs::read(env!("CARGO_BIN_EXE_ipgsim")).unwrap();
    if bin.get(..4) != Some(b"\x7fELF") {
        return; // the check is for ELF systems
    }
    let dir = tempfile::tempdir().unwrap();
    let cut = dir.path().join("libcut.so");
    std::fs::write(&cut, &bin[..3000]).unwrap();
    let o = ipgsim(&[
        "validate",
        "scenarios/hallway_standard.yaml",
        "--plugin",
        cut.to_str().unwrap(),
    ]);
    assert_eq!(
        o.status.code(),
        Some(2),
        "an exit code, not a signal: {o:?}"
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("truncated ELF") && err.contains("libcut.so"),
        "{err}"
    );
}

/// A crowd of `n` blind agents on a 1 m grid, each bound for the mirror point.
fn crowd_yaml(n: usize) -> String {
    let side = (n as f64).sqrt().ceil() as usize;
    let half = side as f64 / 2.0 + 5.0;
    let mut yaml = format!(
        "name: crowd\nmax_steps: 3\non_collision: continue\nboundary: {{min: [-{half}, -{half}], max: [{half}, {half}]}}\nagents:\n"
    );
    for k in 0..n {
        let (x, y) = (
            (k % side) as f64 - side as f64 / 2.0,
            (k / side) as f64 - side as f64 / 2.0,
        );
        yaml.push_str(&format!(
            "  - {{profile: blind, start: {{position: [{x}, {y}]}}, goal: {{position: [{}, {}]}}}}\n",
            -x, -y
        ));
    }
    yaml
}

#[test]
fn a_crowd_beyond_the_yaml_readers_default_limits_loads_and_steps() {
    // 20,000 agents are 260,000 YAML nodes, past the reader's default budget of 250,000.
    let scene = common::scene(&crowd_yaml(20_000)).expect("a crowd of 20,000 loads");
    assert_eq!(scene.agents.len(), 20_000);
    let mut sim = scene.simulation().unwrap();
    sim.step();
    assert_eq!(sim.world().step, 1);
}

#[test]
fn an_alias_bomb_is_still_refused_in_plain_words() {
    // Ten times ten times ... aliases: a 300-byte file that expands to 10^9 nodes.
    let mut yaml = String::from("name: bomb\na: &a [x, x, x, x, x, x, x, x, x, x]\n");
    for (prev, this) in ["a", "b", "c", "d", "e", "f", "g", "h"]
        .iter()
        .zip(["b", "c", "d", "e", "f", "g", "h", "i"])
    {
        yaml.push_str(&format!(
            "{this}: &{this} [{}]\n",
            vec![format!("*{prev}"); 10].join(", ")
        ));
    }
    let e = common::scene(&yaml).unwrap_err().to_string();
    assert!(
        e.contains("larger than the YAML reader's safety limits allow"),
        "{e}"
    );
    assert!(e.contains("aliases"), "{e}");
}

#[test]
fn a_sampled_crowd_of_twenty_thousand_skips_the_yaml_round_trip_and_validates() {
    let dir = tempfile::tempdir().unwrap();
    let field = dir.path().join("field.yaml");
    std::fs::write(
        &field,
        "name: field\nmax_steps: 3\non_goal: remove\nboundary: {min: [-400, -400], max: [400, 400]}\n\
         zones:\n  west: {min: [-390, -390], max: [-10, 390]}\n  east: {min: [10, -390], max: [390, 390]}\n\
         agents:\n  - {profile: blind, start: {position: [-100, 0]}, goal: {position: [100, 0]}}\n",
    )
    .unwrap();
    let out = dir.path().join("s.yaml");
    let o = ipgsim(&[
        "sample",
        field.to_str().unwrap(),
        "--agents",
        "20000",
        "--mix",
        "blind",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = ipgsim(&["validate", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stdout).contains("20000 agents"));
}
