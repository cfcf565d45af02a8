//! Replays survive their containers, and recording reads without changing the run.

use super::*;
use crate::scene::Scene;

fn run(scene: &str, steps: u64, plans: bool) -> (Scene, Replay, Vec<[f64; 4]>) {
    let mut s = Scene::load(scene).expect("built-in");
    s.set_max_steps(steps).unwrap();
    let mut sim = s.simulation().unwrap();
    let mut frames = FrameRecorder::new(&sim);
    let mut rec = plans.then(|| PlanRecorder::new(&sim));
    sim.run(|sim| {
        frames.record(sim);
        if let Some(r) = &mut rec {
            r.record(sim);
        }
    });
    let last: Vec<[f64; 4]> = sim
        .world()
        .states
        .iter()
        .map(|s| [s.x, s.y, s.theta, s.v])
        .collect();
    let report = crate::output::EpisodeReport::new(&s, &sim);
    let replay = Replay::new(&s, &report, frames, rec.map(PlanRecorder::finish));
    (s, replay, last)
}

#[test]
fn replay_round_trips_through_its_page() {
    let (_, replay, _) = run("ipg_hallway", 40, true);
    assert!(replay.meta.has_plans);
    assert_eq!(replay.frames(), replay.meta.steps as usize + 1);
    let page = replay_html(&replay);
    assert!(!page.contains("__IPGSIM_REPLAY_BASE64__"));
    let back = replay_from_html(&page).expect("decodes");
    assert_eq!(back, replay);
}

#[test]
fn ipg_plans_hold_trajectories_predictions_and_diagnostics() {
    let (s, replay, _) = run("ipg_hallway", 60, true);
    let n = s.agents.len();
    // Every agent plans at every step while active.
    assert_eq!(replay.plans_at(0).len(), n);
    let mut predicted = 0;
    for p in &replay.plans.records {
        if p.predictions.is_empty() {
            continue;
        }
        assert!(p.trajectory.len() > 1, "a planned trajectory");
        let names: Vec<&str> = p
            .diagnostics
            .iter()
            .map(|(k, _)| replay.plans.diagnostics[*k as usize].as_str())
            .collect();
        assert!(
            names.contains(&"cost") && names.contains(&"d_safe"),
            "{names:?}"
        );
        // The plan starts at the agent's state of the frame it planned from (frames on a 1 mm grid).
        let st = replay.frame(p.step as usize)[p.agent as usize];
        assert!((p.trajectory[0][0] - st[0]).abs() <= 5e-4);
        assert!((p.trajectory[0][1] - st[1]).abs() <= 5e-4);
        for (other, states) in &p.predictions {
            assert_ne!(*other, p.agent);
            assert!(!states.is_empty());
            predicted += 1;
        }
    }
    assert!(
        predicted > 20,
        "the agents imagine each other once they meet ({predicted})"
    );
    let log = &replay.plans;
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join(PLANS_FILE);
    write_plans(&path, log).unwrap();
    assert_eq!(&read_plans(&std::fs::read(&path).unwrap()).unwrap(), log);
}

#[test]
fn recording_plans_changes_nothing() {
    let (_, a, last_a) = run("ipg_hallway", 60, false);
    let (_, b, last_b) = run("ipg_hallway", 60, true);
    assert_eq!(a.states, b.states);
    assert_eq!(last_a, last_b);
    assert!(!a.meta.has_plans && b.meta.has_plans);
}

#[test]
fn a_damaged_page_is_an_error_not_a_panic() {
    let (_, replay, _) = run("ipg_hallway", 5, false);
    let page = replay_html(&replay);
    let cut = page.replacen("id=\"replay-data\">", "id=\"replay-data\">AAAA", 1);
    assert!(replay_from_html(&cut).is_err());
    assert!(replay_from_html("<html></html>").is_err());
    assert!(read_replay(b"\x08\x00\x00\x00\x00\x00\x00\x00{}      ").is_err());
}
