//! Agents that enter later (`start.time`): absent until then (not seen, not touched, not
//! moving), active from their entry on; the episode waits for them; their time to goal
//! counts from their entry. A recording whose agents walk into view later (as in the
//! pedestrian datasets) is replayed and fitted with them entering as recorded.

use std::fmt::Write;

use ipgsim::eval::fit::{FitOptions, fit};
use ipgsim::recording::{Recording, Resampled};
use ipgsim::sim::{AgentStatus, EndReason, EventKind};
use ipgsim::{AgentId, Scene};

/// `early` walks east through the place where `late` will enter at `late_time` and head
/// north; both blind (they ignore each other).
fn crossing(late_time: &str) -> String {
    format!(
        "name: late_crossing
dt: 0.1
max_steps: 400
on_collision: stop
boundary: {{min: [-7.0, -7.0], max: [7.0, 7.0]}}
agents:
  - {{name: early, profile: blind, start: {{position: [-5.0, 0.0]}}, goal: {{position: [5.0, 0.0]}}}}
  - {{name: late, profile: blind, start: {{position: [0.0, 0.0], heading: 1.5708{late_time}}}, goal: {{position: [0.0, 5.0]}}}}
"
    )
}

#[test]
fn an_agent_is_absent_until_it_enters_and_active_after() {
    let scene = Scene::from_yaml(&crossing(", time: 8.0"), "late.yaml", None).unwrap();
    assert_eq!(scene.agents[1].spec.enter_step, 80);
    let mut sim = scene.simulation().unwrap();
    let start = sim.world().states[1];
    let mut passed_through = false;
    while sim.world().step < 80 {
        assert_eq!(sim.world().status[1], AgentStatus::Waiting);
        assert_eq!(
            sim.world().states[1],
            start,
            "a waiting agent does not move"
        );
        let seen = sim.observed_agents(AgentId(0)).unwrap();
        assert!(
            seen.iter().all(|o| o.id != AgentId(1)),
            "nobody sees a waiting agent"
        );
        passed_through |= sim.world().states[0].x.abs() < 0.1;
        assert!(sim.step());
    }
    assert!(
        passed_through,
        "early walked through late's start before it entered"
    );
    assert_eq!(sim.world().status[1], AgentStatus::Active);
    sim.run(|_| {});
    assert_eq!(sim.end_reason(), Some(EndReason::AllDone));
    assert!(
        !sim.events()
            .iter()
            .any(|e| e.kind == EventKind::AgentCollision)
    );
    // Its time to goal counts from its entry: 5 m at blind pace, not 8 s more.
    let reached = sim.metrics()[1].reached_step.unwrap();
    let report = ipgsim::output::EpisodeReport::new(&scene, &sim);
    let t = report.agents[1].time_to_goal.unwrap();
    assert!(
        (t - (reached - 80) as f64 * 0.1).abs() < 1e-9 && t < 7.0,
        "{t}"
    );

    // A body present there (one standing at its goal) is run into.
    let standing = crossing("").replace(
        "goal: {position: [0.0, 5.0]}",
        "goal: {position: [0.0, 0.0]}",
    );
    let present = Scene::from_yaml(&standing, "present.yaml", None).unwrap();
    let mut sim = present.simulation().unwrap();
    sim.run(|_| {});
    assert_eq!(sim.end_reason(), Some(EndReason::Collision));
}

#[test]
fn the_episode_waits_for_agents_still_to_enter() {
    // early arrives after about 9 s; late enters at 20 s.
    let scene = Scene::from_yaml(&crossing(", time: 20.0"), "late.yaml", None).unwrap();
    let mut sim = scene.simulation().unwrap();
    sim.run(|_| {});
    assert_eq!(sim.end_reason(), Some(EndReason::AllDone));
    assert!(sim.metrics()[0].reached_step.unwrap() < 120);
    assert!(sim.metrics()[1].reached_step.unwrap() > 200);
}

#[test]
fn a_start_time_is_checked_and_written_back() {
    for (time, says) in [
        (", time: -1.0", "must be a time >= 0 s"),
        (", time: 1000.0", "after the episode's end"),
    ] {
        let e = Scene::from_yaml(&crossing(time), "late.yaml", None).unwrap_err();
        assert_eq!(e.path, "agents[1].start.time", "{e}");
        assert_eq!(e.line, Some(8), "{e}");
        assert!(e.message.contains(says), "{e}");
    }
    let scene = Scene::from_yaml(&crossing(", time: 2.46"), "late.yaml", None).unwrap();
    assert_eq!(
        scene.agents[1].spec.enter_step, 25,
        "rounded to whole steps"
    );
    let again = Scene::from_yaml(&scene.file.to_yaml().unwrap(), "again.yaml", None).unwrap();
    assert_eq!(again.agents[1].spec.enter_step, 25);
    // Agents entering at other times may start where another started.
    let same_place =
        crossing(", time: 8.0").replace("position: [0.0, 0.0]", "position: [-5.0, 0.0]");
    Scene::from_yaml(&same_place, "same.yaml", None).unwrap();
    let e = Scene::from_yaml(
        &crossing("").replace("position: [0.0, 0.0]", "position: [-5.0, 0.0]"),
        "x.yaml",
        None,
    )
    .unwrap_err();
    assert!(e.message.contains("start overlaps"), "{e}");
}

/// Three blind walkers crossing an open room, the second and third walking into view
/// later; each with its own profile (so that its `v_max` can be fitted alone).
fn walkers(dir: &std::path::Path, speeds: [f64; 3]) -> Scene {
    std::fs::create_dir_all(dir.join("agents")).unwrap();
    for (k, v) in speeds.iter().enumerate() {
        let text = ipgsim::builtin::profile("blind")
            .unwrap()
            .replace("v_max: 1.2", &format!("v_max: {v}"))
            .replace("goal_tolerance: 0.2", "goal_tolerance: 0.02");
        std::fs::write(dir.join(format!("agents/walker{k}.yaml")), text).unwrap();
    }
    let yaml = "name: walkers
dt: 0.1
max_steps: 300
on_collision: continue
boundary: {min: [-8.0, -8.0], max: [8.0, 8.0]}
agents:
  - {name: a, profile: walker0, start: {position: [-6.0, 0.0]}, goal: {position: [6.0, 0.5]}}
  - {name: b, profile: walker1, start: {position: [0.5, -6.0], time: 3.0}, goal: {position: [0.0, 6.0]}}
  - {name: c, profile: walker2, start: {position: [6.0, 3.0], time: 5.5}, goal: {position: [-6.0, 2.0]}}
";
    let path = dir.join("walkers.yaml");
    std::fs::write(&path, yaml).unwrap();
    Scene::load(path.to_str().unwrap()).unwrap()
}

/// `scene` run to its end, written as `time,agent,x,y` for the agents in the scene at
/// each step (a walker is in the recording from its entry on, as in a dataset).
fn record(scene: &Scene) -> Resampled {
    let mut sim = scene.simulation().unwrap();
    let mut csv = String::from("time,agent,x,y\n");
    let note = |sim: &ipgsim::Simulation, csv: &mut String| {
        let w = sim.world();
        for ((a, s), st) in scene.agents.iter().zip(&w.states).zip(&w.status) {
            if *st != AgentStatus::Waiting {
                let _ = writeln!(csv, "{},{},{},{}", sim.time(), a.spec.name, s.x, s.y);
            }
        }
    };
    note(&sim, &mut csv);
    sim.run(|s| note(s, &mut csv));
    Recording::parse_csv(&csv, "walkers.csv")
        .unwrap()
        .resample(scene.settings.dt)
        .unwrap()
}

#[test]
fn a_recording_with_agents_walking_into_view_is_replayed_and_fitted() {
    let dir = tempfile::tempdir().unwrap();
    let truth = walkers(&dir.path().join("truth"), [1.2, 0.8, 1.0]);
    let rec = record(&truth);
    assert_eq!(
        rec.tracks.iter().map(|t| t.first_step).collect::<Vec<_>>(),
        vec![0, 30, 55]
    );
    // Replayed by the scene that made it: the same walks.
    let replayed = ipgsim::eval::recorded::score(&truth, &rec, "walkers.csv").unwrap();
    assert!(replayed.ade < 0.01, "ADE {}", replayed.ade);

    // From wrong speeds, the late walkers' speeds are found again.
    let start = walkers(&dir.path().join("start"), [1.2, 1.3, 0.6]);
    let before = ipgsim::eval::recorded::score(&start, &rec, "walkers.csv").unwrap();
    assert!(before.ade > 0.3, "ADE before {}", before.ade);
    let report = &fit(
        &start,
        &rec,
        "walkers.csv",
        &FitOptions {
            params: vec!["v_max".into()],
            agents: vec!["b".into(), "c".into()],
            ..Default::default()
        },
    )
    .unwrap()
    .report;
    for (agent, v) in [("b", 0.8), ("c", 1.0)] {
        let p = report
            .parameters
            .iter()
            .find(|p| p.parameter.agent == agent && p.parameter.name == "v_max")
            .unwrap();
        assert!(
            (p.fitted - v).abs() < 0.03,
            "{agent}: v_max {} (truth {v})",
            p.fitted
        );
    }
    assert!(report.after.ade < 0.03, "ADE after {}", report.after.ade);
}
