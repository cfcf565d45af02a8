//! ipgsim: simulate, learn from and evaluate interactive navigation.
//!
//! Reactive agents (imagined-potential-game, ORCA, blind, user-defined and
//! externally driven) share YAML-described scenes: hallways, T-junctions and
//! crossings where plain collision avoidance deadlocks.
//!
//! ```no_run
//! // A scene file, or the name of a built-in scene (works from any folder).
//! let scene = ipgsim::Scene::load("hallway_wide")?;
//! let mut sim = scene.simulation()?;
//! sim.run(|_| {});
//! for a in &scene.agents {
//!     println!("{}: {:?}", a.spec.name, sim.outcome(a.spec.id));
//! }
//! # Ok::<(), ipgsim::SceneError>(())
//! ```
//!
//! Beyond this API reference, the repository holds the guides (plain Markdown files, not
//! part of the generated documentation):
//!
//! - `ARCHITECTURE.md` (repository root): the map of modules and what happens in one step;
//! - the `docs/` folder: `scenes.md` (scene and profile files), `planners.md` (planner
//!   types and parameters), `plugins.md` (your own planners, in Rust or as plugins),
//!   `evaluation.md` and `metrics.md` (`ipgsim sample`/`eval` and what they measure),
//!   `results.md` (the paper's tables, measured) and `performance.md`.

// `!(x > 0.0)` is deliberate throughout: it also rejects NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord)]
// Only `plugin::native` may use `unsafe` (it loads and calls plugin libraries).
#![deny(unsafe_code)]
#![warn(missing_docs)]

pub mod agent;
#[cfg(feature = "cli")]
pub mod app;
pub mod builtin;
pub mod dynamics;
pub mod eval;
pub mod fsio;
pub mod geometry;
pub mod ilqr;
pub mod ipg;
pub mod learn;
pub mod map;
pub mod orca;
pub mod output;
pub mod planner;
pub mod plugin;
pub mod recording;
pub mod registry;
pub mod route;
pub mod scene;
pub mod sim;
pub mod spatial;
pub mod steering;

pub use agent::{AgentId, AgentSpec, Goal, Perception};
pub use dynamics::{Control, Dynamics, Limits, State};
pub use map::Map;
pub use planner::{
    BuildContext, ConfigError, Observation, Plan, Planner, PlannerConfig, PlannerError,
};
pub use registry::Registry;
pub use scene::{Scene, SceneError};

/// Re-exported so that a crate defining planner types needs only `ipgsim`: derive with
/// `#[derive(ipgsim::serde::Serialize, ipgsim::serde::Deserialize)]` and
/// `#[serde(crate = "ipgsim::serde")]`.
pub use serde;
pub use sim::{SimSettings, Simulation};
/// Re-exported so that a crate defining planner types needs only `ipgsim`: with
/// `use ipgsim::typetag;` in scope, `#[typetag::serde(name = "my_type")]` registers one.
pub use typetag;
