//! Planners from dynamic libraries (plugins), beside the typetag-registered ones.
//!
//! typetag's registry only sees types linked into this binary, so a plugin speaks the
//! small versioned C ABI of the `ipgsim-plugin-sdk` crate (`plugins/sdk`), and this
//! module keeps a run-time registry of the planner types plugins define. A scene names
//! a plugin planner by `type:` exactly like a built-in one; its other fields cross to the
//! plugin as JSON.
//!
//! Plugins come from `--plugin PATH`, the `IPGSIM_PLUGIN_PATH` variable and a scene's
//! `plugins:` list, loaded into a [`crate::registry::Registry`]. Opening ([`open`]) checks
//! the ABI version and the struct sizes before anything else is used; the registry refuses
//! a planner type defined twice, naming both sources; libraries are never unloaded. All
//! `unsafe` code is in `native.rs`.
//!
//! Thread safety: one plugin handle belongs to one agent; the simulation may call it from
//! any worker thread, never from two at once.

mod image;
mod native;

use std::path::{Path, PathBuf};
use std::sync::Arc;

use ipgsim_plugin_sdk as sdk;
use serde::Deserialize;

use crate::dynamics::{Control, Dynamics, State};
use crate::geometry::Vec2;
use crate::planner::{
    BuildContext, ConfigError, Observation, Plan, Planner, PlannerConfig, PlannerError,
};

pub use sdk::ABI_VERSION;

/// A plugin that cannot be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PluginError {
    /// There is no file at the path.
    #[error("plugin {path}: no such file")]
    NotFound {
        /// The library's path, as given.
        path: String,
    },
    /// The dynamic loader refused the library.
    #[error("plugin {path}: cannot load the library: {message}")]
    Open {
        /// The library's path.
        path: String,
        /// The loader's message.
        message: String,
    },
    /// The library lacks one of the plugin entry symbols.
    #[error("{path} is not an ipgsim plugin: it exports no `{symbol}`")]
    NotAPlugin {
        /// The library's path.
        path: String,
        /// The missing symbol, e.g. `ipgsim_plugin_vtable`.
        symbol: &'static str,
    },
    #[error(
        "plugin {path}: ABI version {found}, but this ipgsim speaks version {expected}; rebuild the plugin against this ipgsim's plugin SDK"
    )]
    /// The plugin was built for another ABI version.
    AbiMismatch {
        /// The library's path.
        path: String,
        /// The version the plugin speaks.
        found: u32,
        /// The version this ipgsim speaks ([`ABI_VERSION`]).
        expected: u32,
    },
    #[error(
        "plugin {path}: struct `{what}` is {found} bytes in the plugin but {expected} in ipgsim; rebuild the plugin against this ipgsim's plugin SDK"
    )]
    /// An ABI struct has another size in the plugin than in ipgsim.
    Layout {
        /// The library's path.
        path: String,
        /// The struct's field name in [`ipgsim_plugin_sdk::Layout`], e.g. `observation`.
        what: &'static str,
        /// Its size in the plugin (bytes).
        found: u32,
        /// Its size in ipgsim (bytes).
        expected: u32,
    },
    /// The vtable is unusable (a null entry point, a name that is not UTF-8, ...).
    #[error("plugin {path}: {message}")]
    BadVtable {
        /// The library's path.
        path: String,
        /// What is wrong.
        message: String,
    },
    /// The manifest is not JSON of the expected form, or names a planner type badly.
    #[error("plugin {path}: bad manifest: {message}")]
    BadManifest {
        /// The library's path.
        path: String,
        /// What is wrong.
        message: String,
    },
    /// Two sources define the same planner type name.
    #[error("planner type `{name}` is defined twice: by {first} and by {second}")]
    Duplicate {
        /// The planner type name.
        name: String,
        /// Who defined it first, e.g. `plugin PATH` or ipgsim itself.
        first: String,
        /// The plugin defining it again (`plugin PATH`).
        second: String,
    },
}

/// A loaded plugin library.
#[derive(Debug)]
pub struct PluginLibrary {
    /// The canonical path it was loaded from.
    pub path: PathBuf,
    /// The plugin's own name and version.
    pub name: String,
    /// The plugin's version text.
    pub version: String,
    /// The planner types it defines.
    pub types: Vec<String>,
    fns: native::Fns,
}

/// A planner type defined by a plugin.
#[derive(Debug)]
pub struct PluginType {
    /// The name scenes use as `type:`.
    pub name: String,
    /// One line describing it (from the manifest).
    pub description: String,
    /// A JSON schema of its config (the fields besides `type`).
    pub config_schema: serde_json::Value,
    /// The library that defines it.
    pub library: Arc<PluginLibrary>,
    /// `name`, leaked once per type (types are never unregistered).
    static_name: &'static str,
}

#[derive(Deserialize)]
struct Manifest {
    planners: Vec<ManifestPlanner>,
}

#[derive(Deserialize)]
struct ManifestPlanner {
    #[serde(rename = "type")]
    name: String,
    #[serde(default)]
    description: String,
    #[serde(default)]
    config_schema: serde_json::Value,
}

/// Opens a plugin library and reads its planner types, registering nothing (a
/// [`crate::registry::Registry`] does that). Checks the ABI version and struct sizes
/// first, then the manifest: every type name non-empty, without spaces.
pub fn open(path: impl AsRef<Path>) -> Result<(Arc<PluginLibrary>, Vec<PluginType>), PluginError> {
    let path = path.as_ref();
    let shown = path.display().to_string();
    if !path.is_file() {
        return Err(PluginError::NotFound { path: shown });
    }
    let canonical = std::fs::canonicalize(path).map_err(|e| PluginError::Open {
        path: shown.clone(),
        message: e.to_string(),
    })?;
    let opened = native::open(&canonical)?;
    let shown = canonical.display().to_string();
    let manifest: Manifest =
        serde_json::from_str(&opened.manifest).map_err(|e| PluginError::BadManifest {
            path: shown.clone(),
            message: e.to_string(),
        })?;
    for p in &manifest.planners {
        let n = p.name.as_str();
        if n.is_empty() || n.chars().any(|c| c.is_whitespace() || c.is_control()) {
            return Err(PluginError::BadManifest {
                path: shown,
                message: format!("planner type name `{n}` must be non-empty, without spaces"),
            });
        }
    }
    let lib = Arc::new(PluginLibrary {
        path: canonical,
        name: opened.name,
        version: opened.version,
        types: manifest.planners.iter().map(|p| p.name.clone()).collect(),
        fns: opened.fns,
    });
    let types = manifest
        .planners
        .into_iter()
        .map(|p| PluginType {
            // Leaked once per opened type: a type's name must be `&'static` for
            // `typetag_name`, and libraries are never unloaded anyway.
            static_name: Box::leak(p.name.clone().into_boxed_str()),
            name: p.name,
            description: p.description,
            config_schema: p.config_schema,
            library: lib.clone(),
        })
        .collect();
    Ok((lib, types))
}

/// The config of a plugin planner, as a scene gives it: the type and its other fields.
#[derive(Debug, Clone)]
pub struct PluginConfig {
    /// The plugin planner type named by `type`.
    pub plugin_type: Arc<PluginType>,
    /// The fields besides `type`, passed to the plugin's `create` as a JSON object.
    pub config: serde_json::Map<String, serde_json::Value>,
}

impl serde::Serialize for PluginConfig {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        // typetag adds `type` (from `typetag_name`) around this map.
        self.config.serialize(s)
    }
}

// Implemented by hand, not with `#[typetag::serde]`: a plugin type's name is only known
// at run time, and it must not enter typetag's (compile-time) registry. `typetag_name`
// is what serialisation writes as `type` and what reports show.
impl PlannerConfig for PluginConfig {
    fn build(&self, ctx: &BuildContext<'_>) -> Result<Box<dyn Planner>, ConfigError> {
        let json = serde_json::Value::Object(self.config.clone()).to_string();
        let ty = &self.plugin_type;
        let handle = ty
            .library
            .fns
            .create(&ty.name, &json)
            .map_err(|text| ConfigError::new("", text))?;
        Ok(Box::new(PluginPlanner {
            type_name: ty.static_name,
            dynamics: ctx.dynamics,
            handle,
            others: Vec::new(),
            obstacles: Vec::new(),
            trajectory: vec![sdk::AgentState::default(); TRAJECTORY_CAPACITY],
        }))
    }

    fn typetag_name(&self) -> &'static str {
        self.plugin_type.static_name
    }

    fn typetag_deserialize(&self) {}
}

/// Room for the trajectory a plugin may return (states).
const TRAJECTORY_CAPACITY: usize = 256;

/// A planner inside a plugin, driving one agent.
#[derive(Debug)]
struct PluginPlanner {
    type_name: &'static str,
    dynamics: Dynamics,
    handle: native::NativeHandle,
    // Buffers reused between steps.
    others: Vec<sdk::ObservedAgent>,
    obstacles: Vec<sdk::ObstaclePoint>,
    trajectory: Vec<sdk::AgentState>,
}

fn c_state(s: &State) -> sdk::AgentState {
    sdk::AgentState {
        x: s.x,
        y: s.y,
        theta: s.theta,
        v: s.v,
    }
}

impl Planner for PluginPlanner {
    fn plan(&mut self, obs: &Observation<'_>) -> Result<Plan, PlannerError> {
        let e = &obs.ego;
        let p = e.state.position();
        let vel = e.velocity;
        self.others.clear();
        self.others.extend(obs.others.iter().map(|a| {
            let v = a.velocity;
            sdk::ObservedAgent {
                id: a.id.0 as u64,
                state: c_state(&a.state),
                vx: v.x,
                vy: v.y,
                radius: a.radius,
                goal_x: a.goal_estimate.position[0],
                goal_y: a.goal_estimate.position[1],
                is_static: a.is_static as u32,
                reserved: 0,
            }
        }));
        self.obstacles.clear();
        for o in obs.map.obstacles() {
            let q = o.closest_point(p);
            self.obstacles.push(sdk::ObstaclePoint {
                x: q.x,
                y: q.y,
                distance: o.signed_distance(p),
            });
        }
        // The boundary's four sides, distances positive inside.
        let b = &obs.map.boundary;
        for (q, distance) in [
            (Vec2::new(b.min[0], p.y), p.x - b.min[0]),
            (Vec2::new(b.max[0], p.y), b.max[0] - p.x),
            (Vec2::new(p.x, b.min[1]), p.y - b.min[1]),
            (Vec2::new(p.x, b.max[1]), b.max[1] - p.y),
        ] {
            self.obstacles.push(sdk::ObstaclePoint {
                x: q.x,
                y: q.y,
                distance,
            });
        }
        self.obstacles
            .sort_by(|a, b| a.distance.total_cmp(&b.distance));
        let base = sdk::Observation {
            step: obs.step,
            time: obs.time,
            dt: obs.dt,
            ego_id: e.id.0 as u64,
            ego: c_state(&e.state),
            ego_vx: vel.x,
            ego_vy: vel.y,
            radius: e.radius,
            dynamics: match self.dynamics {
                Dynamics::Unicycle => sdk::DYNAMICS_UNICYCLE,
                Dynamics::Holonomic => sdk::DYNAMICS_HOLONOMIC,
            },
            reserved: 0,
            goal: sdk::Goal {
                x: e.goal.position[0],
                y: e.goal.position[1],
                tolerance: e.goal.tolerance,
                heading: e.goal.heading.unwrap_or(0.0),
                heading_tolerance: e.goal.heading_tolerance,
                has_heading: e.goal.heading.is_some() as u32,
                reserved: 0,
            },
            limits: sdk::Limits {
                v_min: e.limits.v_min,
                v_max: e.limits.v_max,
                a_max: e.limits.a_max,
                w_max: e.limits.w_max,
            },
            others: std::ptr::null(),
            others_len: 0,
            obstacles: std::ptr::null(),
            obstacles_len: 0,
        };
        let (c, n) = self
            .handle
            .plan(&base, &self.others, &self.obstacles, &mut self.trajectory)
            .map_err(|text| PlannerError(format!("plugin planner `{}`: {text}", self.type_name)))?;
        let control = match c.kind {
            sdk::CONTROL_UNICYCLE => Control::Unicycle { a: c.a, w: c.w },
            sdk::CONTROL_VELOCITY => Control::Velocity { vx: c.vx, vy: c.vy },
            k => {
                return Err(PlannerError(format!(
                    "plugin planner `{}` returned control kind {k}, which is neither unicycle (0) nor velocity (1)",
                    self.type_name
                )));
            }
        };
        let mut plan = Plan::control(control).with_status("plugin");
        plan.trajectory = self.trajectory[..n]
            .iter()
            .map(|s| State::new(s.x, s.y, s.theta, s.v))
            .collect();
        Ok(plan)
    }
}
