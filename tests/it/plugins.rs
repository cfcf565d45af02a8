//! Plugins: the Rust and C plugins are built and loaded for real; every load error,
//! config error and planner failure gives its own message; a social-force agent crosses
//! the hallway among blind agents.

use crate::common;
use std::path::PathBuf;
use std::process::Command;
use std::sync::{Arc, Mutex, OnceLock};

use ipgsim::plugin::{PluginError, PluginLibrary};
use ipgsim::registry::Registry;
use ipgsim::sim::{EndReason, EventKind, Outcome};
use ipgsim::{AgentId, Scene, SceneError};

/// `target/<profile>`: the folder of this test binary's `deps/`.
fn profile_dir() -> PathBuf {
    let exe = std::env::current_exe().unwrap();
    exe.parent().unwrap().parent().unwrap().to_path_buf()
}

/// Builds the Rust plugin crates (once per process) with this build's profile and target
/// folder; `cargo test --workspace` has usually built them already, then this is a no-op.
fn rust_plugin(name: &str) -> PathBuf {
    static BUILT: OnceLock<()> = OnceLock::new();
    BUILT.get_or_init(|| {
        let dir = profile_dir();
        let target = dir.parent().unwrap();
        let profile = dir.file_name().unwrap().to_string_lossy().into_owned();
        let mut cmd = Command::new(std::env::var("CARGO").unwrap_or_else(|_| "cargo".into()));
        cmd.args(["build", "-j1", "-p", "social_force", "-p", "faulty_plugin"])
            .arg("--target-dir")
            .arg(target)
            .current_dir(common::root());
        match profile.as_str() {
            "debug" => {}
            "release" => {
                cmd.arg("--release");
            }
            other => {
                cmd.args(["--profile", other]);
            }
        }
        let out = cmd.output().expect("run cargo");
        assert!(
            out.status.success(),
            "building the plugins failed:\n{}",
            String::from_utf8_lossy(&out.stderr)
        );
    });
    let p = profile_dir().join(format!(
        "{}{name}{}",
        std::env::consts::DLL_PREFIX,
        std::env::consts::DLL_SUFFIX
    ));
    assert!(p.is_file(), "{} was not built", p.display());
    p
}

/// Compiles a C plugin (once per output name and process) with the system C compiler.
fn c_plugin(source: &str, out_name: &str, defines: &[&str]) -> PathBuf {
    static LOCK: std::sync::Mutex<()> = std::sync::Mutex::new(());
    let _guard = LOCK.lock().unwrap_or_else(|e| e.into_inner());
    let dir = profile_dir().join("c-plugins");
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join(format!(
        "{}{out_name}{}",
        std::env::consts::DLL_PREFIX,
        std::env::consts::DLL_SUFFIX
    ));
    static DONE: std::sync::Mutex<Vec<PathBuf>> = std::sync::Mutex::new(Vec::new());
    let mut done = DONE.lock().unwrap();
    if done.contains(&out) {
        return out;
    }
    let tmp = out.with_extension("tmp");
    let cc = std::env::var("CC").unwrap_or_else(|_| "cc".into());
    let status = Command::new(&cc)
        .args(["-shared", "-fPIC", "-O2", "-Wall", "-Werror"])
        .arg("-I")
        .arg(common::root().join("plugins/sdk/include"))
        .args(defines)
        .arg(common::root().join(source))
        .arg("-o")
        .arg(&tmp)
        .arg("-lm")
        .status()
        .unwrap_or_else(|e| {
            panic!("no C compiler `{cc}` ({e}); install one (cc/gcc) to run the C plugin tests")
        });
    assert!(status.success(), "{cc} failed on {source}");
    std::fs::rename(&tmp, &out).unwrap();
    done.push(out.clone());
    out
}

/// The registry these tests load their plugins into (one for the whole test binary, as a
/// program would keep one).
static REGISTRY: Mutex<Option<Registry>> = Mutex::new(None);

fn load(path: impl AsRef<std::path::Path>) -> Result<Arc<PluginLibrary>, PluginError> {
    let mut r = REGISTRY.lock().unwrap_or_else(|e| e.into_inner());
    r.get_or_insert_with(Registry::linked).load_plugin(path)
}

fn registry() -> Registry {
    let r = REGISTRY.lock().unwrap_or_else(|e| e.into_inner());
    r.clone().unwrap_or_default()
}

/// A scene from YAML, as a file in scenarios/, read with the plugins loaded so far.
fn scene(yaml: &str) -> Result<Scene, SceneError> {
    Scene::from_yaml_with(
        yaml,
        "test.yaml",
        Some(&common::root().join("scenarios")),
        &registry(),
    )
}

fn social_force() -> PathBuf {
    let p = rust_plugin("social_force");
    load(&p).unwrap();
    p
}

fn faulty() {
    load(rust_plugin("faulty_plugin")).unwrap();
}

fn c_example() -> PathBuf {
    let p = c_plugin("plugins/c_example/c_example.c", "c_example", &[]);
    load(&p).unwrap();
    p
}

fn scene_err(yaml: &str) -> SceneError {
    match scene(yaml) {
        Ok(_) => panic!("accepted:\n{yaml}"),
        Err(e) => e,
    }
}

fn one_agent(planner: &str) -> String {
    common::open_scene(
        "",
        &format!(
            "  - name: a\n    planner: {planner}\n    start: {{position: [-5, 0]}}\n    goal: {{position: [5, 0]}}\n"
        ),
    )
}

// ---- Loading --------------------------------------------------------------------------

#[test]
fn a_missing_file_is_named() {
    let e = load("/no/such/libplugin.so").unwrap_err();
    assert!(matches!(e, PluginError::NotFound { .. }), "{e:?}");
    assert_eq!(e.to_string(), "plugin /no/such/libplugin.so: no such file");
}

#[test]
fn a_library_without_the_symbols_is_not_a_plugin() {
    let p = c_plugin("tests/fixtures/c/not_a_plugin.c", "not_a_plugin", &[]);
    let e = load(&p).unwrap_err();
    assert!(
        matches!(
            e,
            PluginError::NotAPlugin {
                symbol: "ipgsim_plugin_abi_version",
                ..
            }
        ),
        "{e:?}"
    );
    let shown = e.to_string();
    assert!(
        shown.contains("is not an ipgsim plugin") && shown.contains("not_a_plugin"),
        "{shown}"
    );
}

#[test]
fn a_wrong_abi_version_is_refused_before_anything_else() {
    let p = c_plugin("tests/fixtures/c/wrong_abi.c", "wrong_abi", &[]);
    let e = load(&p).unwrap_err();
    assert!(
        matches!(
            e,
            PluginError::AbiMismatch {
                found: 999,
                expected: 1,
                ..
            }
        ),
        "{e:?}"
    );
    assert!(e.to_string().contains("rebuild the plugin"), "{e}");
}

#[test]
fn a_wrong_struct_size_is_refused() {
    let p = c_plugin("tests/fixtures/c/bad_layout.c", "bad_layout", &[]);
    let e = load(&p).unwrap_err();
    match &e {
        PluginError::Layout {
            what,
            found,
            expected,
            ..
        } => {
            assert_eq!(*what, "observation");
            assert_eq!(*found, *expected + 8);
        }
        _ => panic!("{e:?}"),
    }
}

#[test]
fn a_type_defined_twice_names_both_sources() {
    let first = c_example();
    let copy = c_plugin("plugins/c_example/c_example.c", "c_example_copy", &[]);
    let e = load(&copy).unwrap_err();
    let PluginError::Duplicate {
        name,
        first: a,
        second: b,
    } = &e
    else {
        panic!("{e:?}")
    };
    assert_eq!(name, "c_seek");
    let first = std::fs::canonicalize(first).unwrap();
    assert!(a.contains(&first.display().to_string()), "{e}");
    assert!(b.contains("c_example_copy"), "{e}");

    // A plugin may not take a built-in's name either.
    let shadow = c_plugin(
        "plugins/c_example/c_example.c",
        "c_example_blind",
        &["-DC_SEEK_TYPE=\"blind\""],
    );
    let e = load(&shadow).unwrap_err();
    assert!(
        matches!(&e, PluginError::Duplicate { name, first, .. } if name == "blind" && first.contains("ipgsim itself")),
        "{e:?}"
    );
    // The loser registered nothing: `blind` is still the built-in.
    assert!(registry().plugin_type("blind").is_none());
}

#[test]
fn loading_the_same_file_twice_is_a_no_op() {
    let p = social_force();
    let a = load(&p).unwrap();
    let b = load(&p).unwrap();
    assert!(std::sync::Arc::ptr_eq(&a, &b));
    assert_eq!(a.types, vec!["social_force".to_string()]);
    assert_eq!(a.name, "social_force");
    let t = registry().plugin_type("social_force").unwrap().clone();
    assert!(t.description.contains("social force"), "{}", t.description);
    assert_eq!(t.config_schema["type"], "object");
    assert!(t.config_schema["properties"]["relaxation_time"].is_object());
    assert!(registry().names().contains(&"social_force".to_string()));
}

#[test]
fn registries_are_values_a_plugin_loads_into_one_only() {
    let p = rust_plugin("social_force");
    let mut a = Registry::linked();
    a.load_plugin(&p).unwrap();
    assert!(a.plugin_type("social_force").is_some());
    let b = Registry::linked();
    assert!(b.plugin_type("social_force").is_none());
    assert!(!b.names().contains(&"social_force".to_string()));
    let yaml = one_agent("{type: social_force}");
    let root = common::root().join("scenarios");
    let s = Scene::from_yaml_with(&yaml, "a.yaml", Some(&root), &a).unwrap();
    assert_eq!(s.agents[0].planner_type(), "social_force");
    let e = Scene::from_yaml_with(&yaml, "b.yaml", Some(&root), &b).unwrap_err();
    assert!(
        e.message.contains("unknown planner type `social_force`"),
        "{e}"
    );
}

#[test]
fn a_scenes_own_plugins_stay_in_its_registry() {
    let lib = rust_plugin("social_force");
    let yaml = one_agent("{type: social_force}").replace(
        "agents:\n",
        &format!("plugins: [{}]\nagents:\n", lib.display()),
    );
    let caller = Registry::linked();
    let s = Scene::from_yaml_with(&yaml, "s.yaml", None, &caller).unwrap();
    assert!(s.registry.plugin_type("social_force").is_some());
    assert!(caller.plugin_type("social_force").is_none());
    // Variants of the scene (as `eval` samples them) are read with the scene's registry.
    let v = s.variant(&s.file, "s.yaml#variant").unwrap();
    assert_eq!(v.agents[0].planner_type(), "social_force");
}

// ---- Scenes ---------------------------------------------------------------------------

#[test]
fn a_plugin_config_error_is_shown_at_the_agent_planner() {
    social_force();
    let e = scene_err(&one_agent("{type: social_force, anisotropy: 2}"));
    assert_eq!(e.path, "agents[0].planner", "{e}");
    assert_eq!(e.line, Some(8), "{e}");
    assert_eq!(e.message, "anisotropy must be in [0, 1] (got 2)");
    assert!(
        e.to_string()
            .starts_with("test.yaml:8:14: agents[0].planner: anisotropy"),
        "{e}"
    );
    let e = scene_err(&one_agent("{type: social_force, speed: 1}"));
    assert_eq!(e.path, "agents[0].planner", "{e}");
    assert!(
        e.message.contains("unknown field `speed`") && e.message.contains("desired_speed"),
        "{e}"
    );
    assert!(!e.message.contains("line 1"), "no JSON positions: {e}");
}

#[test]
fn a_plugin_config_error_in_a_profile_points_at_the_profile() {
    social_force();
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir(dir.path().join("agents")).unwrap();
    std::fs::write(
        dir.path().join("agents/walker.yaml"),
        "radius: 0.3\nplanner: {type: social_force, relaxation_time: 0}\n",
    )
    .unwrap();
    let yaml = common::open_scene(
        "",
        "  - {name: a, profile: walker, start: {position: [-5, 0]}, goal: {position: [5, 0]}}\n",
    );
    let e = Scene::from_yaml_with(&yaml, "s.yaml", Some(dir.path()), &registry()).unwrap_err();
    assert!(e.file.ends_with("walker.yaml"), "{e}");
    assert_eq!(e.path, "planner", "{e}");
    assert_eq!(e.line, Some(2), "{e}");
    assert!(
        e.message
            .contains("relaxation_time must be > 0 (got 0) (used by agents[0])"),
        "{e}"
    );
}

#[test]
fn unknown_types_list_the_plugin_types_too() {
    social_force();
    let e = scene_err(&one_agent("{type: social_forse}"));
    assert_eq!(e.path, "agents[0].planner.type", "{e}");
    assert_eq!(e.line, Some(8), "{e}");
    for w in [
        "unknown planner type `social_forse`",
        "social_force",
        "blind",
    ] {
        assert!(e.message.contains(w), "`{w}` not in {e}");
    }
}

#[test]
fn fields_before_type_are_read_for_builtin_and_plugin_types() {
    social_force();
    let s = scene(&one_agent("{heading_gain: 3, type: blind}")).unwrap();
    assert_eq!(s.agents[0].planner_type(), "blind");
    let e = scene_err(&one_agent("{heading_gian: 3, type: blind}"));
    assert!(e.message.contains("unknown field `heading_gian`"), "{e}");
    let s = scene(&one_agent("{desired_speed: 1, type: social_force}")).unwrap();
    assert_eq!(s.agents[0].planner_type(), "social_force");
    let e = scene_err(&one_agent("{desired_speed: 1}"));
    assert!(e.message.contains("planner needs a `type`"), "{e}");
}

#[test]
fn a_scene_loads_its_plugins_relative_to_its_file() {
    let lib = rust_plugin("social_force");
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir(dir.path().join("lib")).unwrap();
    let link = dir.path().join("lib").join(lib.file_name().unwrap());
    std::os::unix::fs::symlink(&lib, &link).unwrap();
    let name = lib.file_name().unwrap().to_string_lossy();
    let yaml = one_agent("{type: social_force}")
        .replace("agents:\n", &format!("plugins: [lib/{name}]\nagents:\n"));
    let file = dir.path().join("scene.yaml");
    std::fs::write(&file, &yaml).unwrap();
    let scene = Scene::load_with(file.to_str().unwrap(), &registry()).unwrap();
    assert_eq!(scene.agents[0].planner_type(), "social_force");
    // Written back, the planner keeps its plugin type and fields.
    let json = serde_json::to_value(&scene.file).unwrap();
    assert_eq!(json["plugins"][0], format!("lib/{name}"));
    assert_eq!(json["agents"][0]["planner"]["type"], "social_force");

    // A plugin that is not there: the scene's error points at the list entry.
    let bad = yaml.replace(&format!("lib/{name}"), "lib/libnothing.so");
    std::fs::write(&file, &bad).unwrap();
    let e = Scene::load_with(file.to_str().unwrap(), &registry()).unwrap_err();
    assert_eq!(e.path, "plugins[0]", "{e}");
    assert_eq!(e.line, Some(6), "{e}");
    assert!(e.message.contains("libnothing.so: no such file"), "{e}");
}

// ---- Stepping -------------------------------------------------------------------------

fn hallway() -> Scene {
    social_force();
    Scene::load_with(
        common::root()
            .join("plugins/social_force/hallway_mixed.yaml")
            .to_str()
            .unwrap(),
        &registry(),
    )
    .unwrap()
}

#[test]
fn a_social_force_agent_crosses_the_hallway_among_blind_agents() {
    let scene = hallway();
    assert_eq!(scene.agents[0].planner_type(), "social_force");
    let mut sim = scene.simulation().unwrap();
    let mut trajectory_seen = false;
    let mut max_offset: f64 = 0.0;
    let end = sim.run(|sim| {
        if let Some(p) = sim.last_plan(AgentId(0)) {
            trajectory_seen |= p.trajectory.len() == 10;
        }
        let (me, oncoming) = (sim.world().states[0], sim.world().states[1]);
        if (me.x - oncoming.x).abs() < 1.5 {
            max_offset = max_offset.max(me.y);
        }
    });
    let collisions: Vec<_> = sim
        .events()
        .iter()
        .filter(|e| e.kind.is_collision())
        .collect();
    assert!(collisions.is_empty(), "{collisions:?}");
    assert_eq!(end, EndReason::AllDone, "{:?}", sim.events());
    for i in 0..3 {
        assert_eq!(sim.outcome(AgentId(i)), Outcome::Reached, "agent {i}");
    }
    let m = sim.metrics()[0];
    assert!(m.min_agent_clearance > 0.0, "{m:?}");
    assert!(m.min_obstacle_clearance > 0.0, "{m:?}");
    assert!(m.planner_errors == 0, "{m:?}");
    // It stepped aside: passing the oncoming blind agent (on y = -0.3) it walked north of
    // its own start line (y = 0.3).
    assert!(max_offset > 0.5, "largest y while passing: {max_offset}");
    // And it let the crossing agent go first: that one arrived long before it.
    let reached = |i: usize| sim.metrics()[i].reached_step.unwrap();
    assert!(
        reached(2) < reached(0) / 2,
        "{} vs {}",
        reached(2),
        reached(0)
    );
    assert!(
        trajectory_seen,
        "the plugin's planned trajectory reached the plan"
    );
}

#[test]
fn plugin_agents_give_the_same_result_at_any_thread_count() {
    let scene = hallway();
    let run = |threads: usize| {
        common::in_pool(threads, || {
            let mut sim = scene.simulation().unwrap();
            let mut states = Vec::new();
            sim.run(|s| states.extend(s.world().states.iter().copied()));
            states
        })
    };
    let one = run(1);
    assert!(!one.is_empty());
    assert_eq!(one, run(3));
}

#[test]
fn a_c_plugin_agent_reaches_its_goal() {
    c_example();
    let yaml = common::open_scene(
        "",
        "  - {name: c, planner: {type: c_seek, speed: 1.0}, start: {position: [-5, 0]}, goal: {position: [5, 1]}}\n  - {name: h, dynamics: holonomic, planner: {type: c_seek}, start: {position: [0, -5]}, goal: {position: [0, -8]}}\n",
    );
    let scene = scene(&yaml).unwrap();
    let mut sim = scene.simulation().unwrap();
    assert_eq!(sim.run(|_| {}), EndReason::AllDone, "{:?}", sim.events());
    assert_eq!(sim.outcome(AgentId(0)), Outcome::Reached);
    assert_eq!(sim.outcome(AgentId(1)), Outcome::Reached);
    let e = scene_err(&one_agent("{type: c_seek, speed: -1}"));
    assert_eq!(e.path, "agents[0].planner");
    assert_eq!(e.message, "speed must be a number > 0");
}

#[test]
fn a_c_plugin_agent_waits_for_someone_ahead() {
    c_example();
    // A static blocker stands on the line; the C planner stops short of it.
    let yaml = common::open_scene(
        "on_goal: stay",
        "  - {name: c, planner: {type: c_seek, gap: 0.5}, start: {position: [-5, 0]}, goal: {position: [5, 0]}}\n  - {name: blocker, planner: {type: external}, start: {position: [0, 0]}, goal: {position: [0, 0.1]}}\n",
    );
    let scene = scene(&yaml).unwrap();
    let mut sim = scene.simulation().unwrap();
    let end = sim.run(|_| {});
    assert_eq!(end, EndReason::MaxSteps, "{:?}", sim.events());
    assert!(sim.events().iter().all(|e| !e.kind.is_collision()));
    let s = sim.world().states[0];
    assert!(
        s.x < -0.7 && s.x > -1.5,
        "stopped before the blocker: {s:?}"
    );
}

fn faulty_run(mode: &str, extra: &str) -> ipgsim::Simulation {
    faulty();
    let yaml = common::open_scene(
        extra,
        &format!(
            "  - {{name: f, planner: {{type: faulty, mode: {mode}, fail_at: 5, sleep_s: 3600}}, start: {{position: [-5, 0]}}, goal: {{position: [5, 0]}}}}\n  - {{name: b, profile: blind, start: {{position: [-5, 3]}}, goal: {{position: [5, 3]}}}}\n"
        ),
    );
    let scene = scene(&yaml).unwrap();
    let mut sim = scene.simulation().unwrap();
    sim.run(|_| {});
    sim
}

fn planner_errors(sim: &ipgsim::Simulation) -> Vec<(u64, String)> {
    sim.events()
        .iter()
        .filter(|e| e.kind == EventKind::PlannerError)
        .map(|e| (e.step, e.message.clone().unwrap_or_default()))
        .collect()
}

#[test]
fn a_plan_error_brakes_the_agent_and_is_recorded() {
    let sim = faulty_run("error", "");
    let errs = planner_errors(&sim);
    assert_eq!(
        errs[0],
        (
            6,
            "plugin planner `faulty`: faulty: no plan at step 5".into()
        )
    );
    // The episode went on: the blind agent arrived; the faulty one braked to a stop.
    assert_eq!(sim.outcome(AgentId(1)), Outcome::Reached);
    assert_eq!(sim.end_reason(), Some(EndReason::MaxSteps));
    assert_eq!(sim.world().states[0].v, 0.0);
    assert!(sim.world().states[0].x < -3.0);
}

#[test]
fn a_plan_panic_stops_the_agent_safely_and_is_recorded() {
    let sim = faulty_run("panic", "");
    let errs = planner_errors(&sim);
    assert_eq!(
        errs[0],
        (
            6,
            "plugin planner `faulty`: plan panicked: faulty: deliberate panic at step 5".into()
        )
    );
    // After a panic the instance reports errors instead of running again.
    assert!(
        errs[1].1.contains("the planner panicked earlier"),
        "{:?}",
        errs[1]
    );
    assert_eq!(sim.outcome(AgentId(1)), Outcome::Reached);
    assert_eq!(sim.world().states[0].v, 0.0);

    // Under `on_planner_error: stop` the episode ends after that step.
    let sim = faulty_run("panic", "on_planner_error: stop");
    assert_eq!(sim.end_reason(), Some(EndReason::PlannerError));
    assert_eq!(sim.world().step, 6);
    assert_eq!(planner_errors(&sim).len(), 1);
}

#[test]
fn unusable_plugin_controls_are_planner_errors() {
    let sim = faulty_run("nan", "");
    let errs = planner_errors(&sim);
    assert_eq!(errs[0].0, 6);
    assert!(errs[0].1.contains("unusable control"), "{errs:?}");
    let sim = faulty_run("bad_kind", "");
    let errs = planner_errors(&sim);
    assert!(errs[0].1.contains("control kind 7"), "{errs:?}");
    let sim = faulty_run("none", "");
    assert!(planner_errors(&sim).is_empty());
    assert_eq!(sim.outcome(AgentId(0)), Outcome::Reached);
}

#[test]
fn a_panic_in_create_is_a_config_error() {
    faulty();
    let e = scene_err(&one_agent(
        "{type: faulty, mode: none, create_panics: true}",
    ));
    assert_eq!(e.path, "agents[0].planner");
    assert_eq!(
        e.message,
        "create panicked: faulty: deliberate panic in create"
    );
}

// ---- Command line ---------------------------------------------------------------------

fn ipgsim(args: &[&std::ffi::OsStr]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_ipgsim"))
        .args(args)
        .current_dir(common::root())
        .env_remove("IPGSIM_PLUGIN_PATH")
        .output()
        .unwrap()
}

#[test]
fn the_plugins_command_lists_types_with_their_schemas() {
    let sf = rust_plugin("social_force");
    let c = c_plugin("plugins/c_example/c_example.c", "c_example", &[]);
    let o = ipgsim(&[
        "plugins".as_ref(),
        "--plugin".as_ref(),
        sf.as_os_str(),
        "--plugin".as_ref(),
        c.as_os_str(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let out = String::from_utf8_lossy(&o.stdout);
    for w in [
        "social_force\n",
        "c_seek\n",
        "\"relaxation_time\"",
        "\"gap\"",
        "from social_force 0.1.0",
    ] {
        assert!(out.contains(w), "`{w}` not in:\n{out}");
    }
    // Without plugins it says how to load some.
    let o = ipgsim(&["plugins".as_ref()]);
    assert!(String::from_utf8_lossy(&o.stdout).contains("--plugin PATH"));
}

#[test]
fn run_and_validate_take_plugins_from_the_flag_and_the_environment() {
    let sf = rust_plugin("social_force");
    let dir = tempfile::tempdir().unwrap();
    let out_dir = dir.path().join("o");
    let o = ipgsim(&[
        "run".as_ref(),
        "plugins/social_force/hallway_mixed.yaml".as_ref(),
        "--plugin".as_ref(),
        sf.as_os_str(),
        "--out".as_ref(),
        out_dir.as_os_str(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out_dir.join("episode.json")).unwrap())
            .unwrap();
    assert_eq!(report["agents"][0]["planner"], "social_force");
    assert_eq!(report["agents"][0]["outcome"], "reached");

    let o = Command::new(env!("CARGO_BIN_EXE_ipgsim"))
        .args(["validate", "plugins/social_force/hallway_mixed.yaml"])
        .current_dir(common::root())
        .env(
            "IPGSIM_PLUGIN_PATH",
            sf.parent().unwrap().join("nothing.so"),
        )
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("nothing.so: no such file"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let o = Command::new(env!("CARGO_BIN_EXE_ipgsim"))
        .args(["validate", "plugins/social_force/hallway_mixed.yaml"])
        .current_dir(common::root())
        .env("IPGSIM_PLUGIN_PATH", &sf)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));

    // Without the plugin the type is unknown, with the usual message and exit code 2.
    let o = ipgsim(&[
        "validate".as_ref(),
        "plugins/social_force/hallway_mixed.yaml".as_ref(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("hallway_mixed.yaml:26:21:")
            && err.contains("unknown planner type `social_force`"),
        "{err}"
    );
}

#[test]
fn a_plan_past_plan_timeout_brakes_the_agent_and_the_episode_goes_on() {
    // From step 5 on the plugin sleeps for an hour in every plan; with a 50 ms budget the
    // agent brakes at each step instead (the first plan runs out of time, the later steps
    // find it still running), and the others go on.
    let started = std::time::Instant::now();
    let sim = faulty_run("sleep", "plan_timeout: 0.05");
    assert!(started.elapsed().as_secs() < 600, "the episode ended");
    let errs = planner_errors(&sim);
    assert!(
        errs[0].0 == 6 && errs[0].1.contains("no plan within plan_timeout (0.05 s)"),
        "{errs:?}"
    );
    assert!(
        errs[1]
            .1
            .contains("still planning step 5, past plan_timeout"),
        "{errs:?}"
    );
    assert_eq!(errs.len(), 300 - 5, "one error per step from step 5 on");
    assert_eq!(sim.outcome(AgentId(1)), Outcome::Reached);
    assert_eq!(sim.world().states[0].v, 0.0);
    // Within the budget nothing changes: the same run as without one, bit for bit.
    let guarded = faulty_run("none", "plan_timeout: 5");
    let plain = faulty_run("none", "");
    assert_eq!(guarded.world().states, plain.world().states);
    assert!(planner_errors(&guarded).is_empty());
}

#[test]
fn plan_timeout_is_validated() {
    for bad in ["0", "-1", "1e9"] {
        let yaml = common::open_scene(
            &format!("plan_timeout: {bad}"),
            "  - {profile: blind, start: {position: [0, 0]}, goal: {position: [1, 0]}}\n",
        );
        let e = scene(&yaml).unwrap_err().to_string();
        assert!(
            e.contains("plan_timeout: must be in [0.001, 86400] s"),
            "{bad}: {e}"
        );
    }
}
