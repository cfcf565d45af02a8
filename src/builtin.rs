//! Scenes and agent profiles compiled into the binary, so `ipgsim run NAME` and
//! `profile: NAME` work from any directory. The files in `scenarios/` and `agents/`
//! are the sources; a test checks that this list and those folders agree.

macro_rules! embed {
    ($dir:literal: $($name:literal),* $(,)?) => {
        &[$(($name, include_str!(concat!("../", $dir, "/", $name, ".yaml")))),*]
    };
}

/// Built-in scenes: (name, YAML).
pub const SCENARIOS: &[(&str, &str)] = embed!("scenarios":
    "hallway_standard",
    "hallway_wide",
    "t_intersection",
    "t_intersection_wide",
    "intersection",
    "intersection_wide",
    "u_turn",
    "u_turn_wide",
    "ipg_hallway",
    "ipg_hallway_three",
    "ipg_hallway_mixed",
    "ipg_hallway_wide",
    "ipg_t_intersection",
    "ipg_t_intersection_wide",
    "ipg_intersection",
    "ipg_intersection_wide",
    "ipg_u_turn",
    "ipg_u_turn_wide",
    "orca_hallway",
    "orca_t_intersection",
    "orca_intersection",
    "orca_u_turn",
    "orca_circle",
    "orca_blocks",
);

/// Built-in agent profiles: (name, YAML).
pub const PROFILES: &[(&str, &str)] = embed!("agents":
    "blind",
    "blind_fast",
    "external",
    "ipg",
    "ipg_assertive",
    "ipg_cautious",
    "orca",
    "orca_holonomic",
);

/// The scene run when `ipgsim run` gets no scene.
pub const DEFAULT_SCENARIO: &str = "ipg_hallway";

/// The YAML of the built-in scene `name`, if there is one.
pub fn scenario(name: &str) -> Option<&'static str> {
    SCENARIOS.iter().find(|(n, _)| *n == name).map(|(_, t)| *t)
}

/// The YAML of the built-in agent profile `name`, if there is one.
pub fn profile(name: &str) -> Option<&'static str> {
    PROFILES.iter().find(|(n, _)| *n == name).map(|(_, t)| *t)
}

/// The names of the built-in scenes, in [`SCENARIOS`] order.
pub fn scenario_names() -> Vec<&'static str> {
    SCENARIOS.iter().map(|(n, _)| *n).collect()
}

/// The names of the built-in agent profiles, in [`PROFILES`] order.
pub fn profile_names() -> Vec<&'static str> {
    PROFILES.iter().map(|(n, _)| *n).collect()
}
