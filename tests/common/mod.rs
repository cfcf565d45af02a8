#![allow(dead_code)]
use ipgsim::Scene;

/// The repository root (where Cargo.toml is).
pub fn root() -> std::path::PathBuf {
    std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Loads a scene from YAML text as if it were a file in scenarios/.
pub fn scene(yaml: &str) -> Result<Scene, ipgsim::SceneError> {
    Scene::from_yaml(yaml, "test.yaml", Some(&root().join("scenarios")))
}

/// A small open scene with the given agents block appended.
pub fn open_scene(extra: &str, agents: &str) -> String {
    format!(
        "name: open\ndt: 0.1\nmax_steps: 300\nboundary: {{min: [-10, -10], max: [10, 10]}}\n{extra}\nagents:\n{agents}"
    )
}
