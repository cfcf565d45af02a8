//! Agent profile files as text, read by a scene that uses the profile: never a panic,
//! and a profile that reads gives a scene that steps.
#![no_main]

use std::path::PathBuf;
use std::sync::OnceLock;

use libfuzzer_sys::fuzz_target;

/// A folder of its own for the profile file, made once per process.
fn folder() -> &'static PathBuf {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let d = std::env::temp_dir().join(format!("ipgsim-fuzz-profile-{}", std::process::id()));
        // Profiles are looked up in `agents/` beside the scene's folder.
        std::fs::create_dir_all(d.join("agents")).expect("a temporary folder");
        d
    })
}

const SCENE: &str = concat!(
    "name: fuzz\nmax_steps: 3\nboundary: {min: [-5, -5], max: [5, 5]}\nagents:\n",
    "  - {profile: fuzzed, start: {position: [-2, 0]}, goal: {position: [2, 0]}}\n",
    "  - {profile: blind, start: {position: [2, 0.5]}, goal: {position: [-2, 0.5]}}\n",
);

fuzz_target!(|data: &[u8]| {
    let dir = folder();
    if std::fs::write(dir.join("agents").join("fuzzed.yaml"), data).is_err() {
        return;
    }
    if let Ok(scene) = ipgsim::Scene::from_yaml(SCENE, "fuzz.yaml", Some(dir))
        && let Ok(mut sim) = scene.simulation()
    {
        sim.step();
    }
});
