//! A run's frames stream to a spool file in its output folder and are read back a block
//! of agents at a time: what the spool gives back is what was recorded, and the pages
//! and pictures drawn from it are those drawn from the frames held in memory.

use std::path::Path;

use ipgsim::Scene;
use ipgsim::output::replay::{
    FrameRecorder, FrameSource, FrameSpool, Replay, ReplayMeta, SpooledFrames, replay_html,
    write_replay_html,
};
use ipgsim::output::{EpisodeReport, render_svg};

use crate::common;

/// `scene` run to its end, its frames recorded in memory and spooled to `dir`.
fn record(scene: &Scene, dir: &Path) -> (Replay, SpooledFrames, EpisodeReport) {
    let mut sim = scene.simulation().unwrap();
    let mut memory = FrameRecorder::new(&sim);
    let mut spool = FrameSpool::new(dir, &sim).unwrap();
    sim.run(|sim| {
        memory.record(sim);
        spool.record(sim);
    });
    let report = EpisodeReport::new(scene, &sim);
    let replay = Replay::new(scene, &report, memory, None);
    (replay, spool.finish().unwrap(), report)
}

fn assert_same_frames(a: &dyn FrameSource, b: &dyn FrameSource, block: usize) {
    assert_eq!((a.agents(), a.frames()), (b.agents(), b.frames()));
    let n = a.agents();
    for start in (0..n).step_by(block) {
        let agents = start..(start + block).min(n);
        for c in 0..4 {
            assert_eq!(
                a.column(c, agents.clone()).unwrap(),
                b.column(c, agents.clone()).unwrap(),
                "component {c} of agents {agents:?}"
            );
        }
        assert_eq!(
            a.status_column(agents.clone()).unwrap(),
            b.status_column(agents).unwrap()
        );
    }
    let f = a.frames();
    assert_eq!(
        a.status_frames(0..f).unwrap(),
        b.status_frames(0..f).unwrap()
    );
    assert_eq!(
        a.status_frames(f / 3..f / 2).unwrap(),
        b.status_frames(f / 3..f / 2).unwrap()
    );
}

#[test]
fn spooled_frames_give_back_what_was_recorded() {
    // Agents removed at their goals (their last frames say so) among others still going.
    let yaml = common::open_scene(
        "on_goal: remove",
        "  - {profile: blind, start: {position: [0, 0]}, goal: {position: [1, 0]}}\n  - {profile: blind, start: {position: [0, 3]}, goal: {position: [6, 3]}}\n  - {profile: ipg, start: {position: [-5, -3]}, goal: {position: [5, -3.5]}}\n",
    );
    let scene = common::scene(&yaml).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let (replay, spooled, report) = record(&scene, dir.path());
    assert!(spooled.frames() > 10);
    for block in [1, 2, 3] {
        assert_same_frames(&replay, &spooled, block);
    }
    // The page and the picture drawn from the spool are those drawn from memory.
    let meta = ReplayMeta::new(&scene, &report, &Default::default());
    let mut page = Vec::new();
    write_replay_html(&mut page, &meta, &spooled, &Default::default()).unwrap();
    assert_eq!(String::from_utf8(page).unwrap(), replay_html(&replay));
    assert_eq!(
        render_svg(&scene, &report, &spooled).unwrap(),
        render_svg(&scene, &report, &replay).unwrap()
    );
    // Nothing is left in the folder: the spool is an unnamed file.
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
}

#[test]
fn wide_crowds_read_back_frame_by_frame() {
    // 1200 agents: a block's slice of a frame is wide enough to be read on its own
    // rather than through whole chunks of frames.
    let mut agents = String::new();
    for k in 0..1200 {
        let (x, y) = (-60.0 + 3.0 * (k % 40) as f64, -45.0 + 3.0 * (k / 40) as f64);
        agents.push_str(&format!(
            "  - {{profile: blind, start: {{position: [{x}, {y}]}}, goal: {{position: [{}, {y}]}}}}\n",
            x + 0.5
        ));
    }
    let yaml = format!(
        "name: wide\nmax_steps: 6\nboundary: {{min: [-70, -50], max: [70, 50]}}\nagents:\n{agents}"
    );
    let scene = common::scene(&yaml).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let (replay, spooled, _) = record(&scene, dir.path());
    assert_eq!(spooled.frames(), 7);
    for block in [1200, 1100, 7] {
        assert_same_frames(&replay, &spooled, block);
    }
}
