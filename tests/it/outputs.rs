//! Run outputs: the trajectory CSV keeps every agent's rows.

use crate::common;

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
    let mut rec = ipgsim::output::TrajectoryRecorder::new(&path, &sim).unwrap();
    sim.run(|s| rec.record(s).unwrap());
    rec.finish().unwrap();
    let csv = std::fs::read_to_string(&path).unwrap();
    let rows = csv.lines().count() - 1;
    assert_eq!(rows as u64, 2 * (sim.world().step + 1));
    assert!(csv.contains(",removed"));
}
