//! Same scene and seed give bit-identical results at any thread count.

use crate::common;
use ipgsim::Scene;

/// Runs a scene in a pool of `threads` and returns every state bit pattern and the events.
fn fingerprint(scene: &Scene, threads: usize) -> (Vec<u64>, String) {
    common::in_pool(threads, || {
        let mut sim = scene.simulation().unwrap();
        let mut bits = Vec::new();
        common::push_state_bits(&sim, &mut bits);
        sim.run(|sim| common::push_state_bits(sim, &mut bits));
        (bits, serde_json::to_string(sim.events()).unwrap())
    })
}

/// A crowd: 48 blind agents crossing an open square with a few obstacles, so that
/// planning really runs on several threads.
fn crowd() -> Scene {
    let mut agents = String::new();
    for k in 0..48 {
        let a = k as f64 * std::f64::consts::TAU / 48.0;
        let (x, y) = (8.0 * a.cos(), 8.0 * a.sin());
        agents.push_str(&format!(
            "  - {{profile: blind, start: {{position: [{x}, {y}]}}, goal: {{position: [{}, {}]}}}}\n",
            -x, -y
        ));
    }
    let yaml = common::open_scene(
        "on_collision: continue\nobstacles:\n  - {shape: circle, center: [0, 0], radius: 1.0}\n  - {shape: rectangle, center: [3, -3], size: [1, 0.5], angle: 0.4}",
        &agents,
    );
    common::scene(&yaml).unwrap()
}

#[test]
fn one_and_two_threads_agree_bit_for_bit() {
    let mut scenes = vec![crowd()];
    for name in ["hallway_standard", "t_intersection_wide", "intersection"] {
        scenes.push(Scene::load(&format!("scenarios/{name}.yaml")).unwrap());
    }
    for scene in &scenes {
        let one = fingerprint(scene, 1);
        let two = fingerprint(scene, 2);
        let four = fingerprint(scene, 4);
        assert!(
            one.0.len() > scene.agents.len() * 4,
            "{}: it ran",
            scene.name
        );
        assert_eq!(one, two, "{}: 1 vs 2 threads", scene.name);
        assert_eq!(one, four, "{}: 1 vs 4 threads", scene.name);
    }
}

#[test]
fn the_crowd_really_interacts() {
    // Guard against a vacuous determinism test: the crowd must produce contacts.
    let (_, events) = fingerprint(&crowd(), 2);
    assert!(events.contains("agent_collision"), "{events}");
}
