//! Embedding ipgsim the way a user crate does: define a planner type and its config with
//! typetag, load a scene that names it, step the world and read the states. It uses only
//! `ipgsim` (which re-exports `serde` and `typetag`), so a user's Cargo.toml needs nothing
//! else.
//!
//! ```sh
//! cargo run --example embed
//! # the same hallway with a plugin agent too (a planner from a dynamic library):
//! cargo build -p social_force && cargo run --example embed -- target/debug/libsocial_force.so
//! ```

use ipgsim::serde::{Deserialize, Serialize};
use ipgsim::typetag;
use ipgsim::{
    AgentId, BuildContext, ConfigError, Control, Observation, Plan, Planner, PlannerConfig,
    PlannerError, Registry, Scene,
};

/// `cruise`: heads for the goal at `speed`, and waits while someone is within `gap`
/// metres ahead (surface to surface).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(crate = "ipgsim::serde", deny_unknown_fields)]
struct CruiseConfig {
    /// Cruising speed (m/s). Default 1.0.
    #[serde(default = "default_speed")]
    speed: f64,
    /// Free space wanted ahead (m). Default 0.6.
    #[serde(default = "default_gap")]
    gap: f64,
}

fn default_speed() -> f64 {
    1.0
}
fn default_gap() -> f64 {
    0.6
}

#[typetag::serde(name = "cruise")]
impl PlannerConfig for CruiseConfig {
    fn build(&self, _ctx: &BuildContext<'_>) -> Result<Box<dyn Planner>, ConfigError> {
        if self.speed.is_nan() || self.speed <= 0.0 {
            return Err(ConfigError::new(
                "speed",
                format!("must be > 0 (got {})", self.speed),
            ));
        }
        Ok(Box::new(Cruise(self.clone())))
    }
}

struct Cruise(CruiseConfig);

impl Planner for Cruise {
    fn plan(&mut self, obs: &Observation<'_>) -> Result<Plan, PlannerError> {
        let e = &obs.ego;
        let to_goal = e.goal.position() - e.state.position();
        let heading = to_goal.y.atan2(to_goal.x);
        let err = (heading - e.state.theta)
            .sin()
            .atan2((heading - e.state.theta).cos());
        let ahead = obs.others.iter().any(|o| {
            let rel = o.state.position() - e.state.position();
            let along = rel.x * e.state.theta.cos() + rel.y * e.state.theta.sin();
            along > 0.0 && rel.norm() - e.radius - o.radius < self.0.gap
        });
        let target = if ahead {
            0.0
        } else {
            self.0.speed.min(to_goal.norm())
        };
        Ok(Plan::control(Control::Unicycle {
            a: (target - e.state.v) / obs.dt,
            w: 2.0 * err,
        }))
    }
}

const SCENE: &str = "
name: embed_demo
max_steps: 300
boundary: {min: [-7, -2.5], max: [7, 2.5]}
obstacles:
  - {shape: rectangle, center: [0, 1.85], size: [2, 1.3]}
  - {shape: rectangle, center: [0, -1.85], size: [2, 1.3]}
agents:
  - {name: cruiser, planner: {type: cruise, speed: 0.9}, start: {position: [-5.5, 0.6]}, goal: {position: [5.5, 0.6]}}
  - {name: blind, profile: blind, start: {position: [5.5, -0.6]}, goal: {position: [-5.5, -0.6]}}
";

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut yaml = SCENE.to_string();
    // The planner types scenes may name: those linked into this program (`cruise` too).
    let mut registry = Registry::linked();
    if let Some(plugin) = std::env::args().nth(1) {
        // A plugin's planner types are named in scenes like any other.
        let lib = registry.load_plugin(&plugin)?;
        println!(
            "loaded plugin {} {} with {:?}",
            lib.name, lib.version, lib.types
        );
        yaml.push_str("  - {name: walker, planner: {type: social_force}, start: {position: [-4.0, 2.0]}, goal: {position: [-4.0, -1.5]}}\n");
    }
    // Profiles (`profile: blind`) are looked up beside the scene folder, then built in.
    let scene = Scene::from_yaml_with(&yaml, "embed_demo", None, &registry)?;
    let mut sim = scene.simulation()?;
    while sim.step() {
        if sim.world().step % 20 == 0 {
            let line: Vec<String> = (0..scene.agents.len())
                .map(|i| {
                    let s = sim.world().states[i];
                    format!("{} ({:5.2}, {:5.2})", scene.agents[i].spec.name, s.x, s.y)
                })
                .collect();
            println!("t={:4.1} s  {}", sim.time(), line.join("  "));
        }
    }
    for a in &scene.agents {
        println!(
            "{} [{}]: {:?}",
            a.spec.name,
            a.planner_type(),
            sim.outcome(AgentId(a.spec.id.0))
        );
    }
    Ok(())
}
