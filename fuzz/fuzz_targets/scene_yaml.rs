//! Scene files as text: reading must never panic (every mistake is a located error), and
//! a scene that reads must build its simulation and take a step.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    // No folder: profiles are the built-in ones.
    if let Ok(scene) = ipgsim::Scene::from_yaml(text, "fuzz.yaml", None)
        && scene.agents.len() <= 64
        && let Ok(mut sim) = scene.simulation()
    {
        sim.step();
    }
});
