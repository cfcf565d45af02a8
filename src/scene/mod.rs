//! Scene files: the YAML format, agent profiles, validation, and building a
//! [`Simulation`] from a scene.
//!
//! Loading is three passes: the YAML is parsed (syntax, non-finite numbers), read
//! into the typed [`SceneFile`] (unknown fields, types, planner types), then checked
//! for meaning (sizes, limits, overlaps, bounds). Every error names the file, the
//! line and column, and the field path.

mod error;
mod file;
mod locate;
pub(crate) mod planner_field;
pub use planner_field::planner_from_json;
mod profile;
mod resolve;
mod yaml;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use serde::Deserialize;

use crate::agent::{AgentId, AgentSpec};
use crate::builtin;
use crate::dynamics::State;
use crate::geometry::Aabb;
use crate::map::Map;
use crate::planner::{BuildContext, Planner, PlannerConfig};
use crate::registry::Registry;
use crate::sim::{SimSettings, Simulation};

pub use error::SceneError;
pub use file::{
    AgentEntry, GoalEntry, LimitsPatch, ObstacleEntry, PerceptionPatch, SceneFile, StartEntry,
};
pub use locate::SpanTree;
pub use profile::{Profile, ProfileRandomize};

use resolve::Resolver;

/// One agent of a loaded scene, fully resolved.
#[derive(Debug, Clone)]
pub struct SceneAgent {
    /// Identity, body, limits, goal and senses.
    pub spec: AgentSpec,
    /// The start state.
    pub start: State,
    /// The planner's configuration (from the agent entry, else its profile).
    pub planner: Arc<dyn PlannerConfig>,
    /// The profile it came from, if any.
    pub profile: Option<String>,
}

impl SceneAgent {
    /// The planner's type name, e.g. `blind`.
    pub fn planner_type(&self) -> &'static str {
        self.planner.typetag_name()
    }
}

/// A validated, resolved scene, ready to simulate.
#[derive(Debug, Clone)]
pub struct Scene {
    /// The scene's name.
    pub name: String,
    /// Free text from the file, if any.
    pub description: Option<String>,
    /// Where it was read from (a path, or `builtin:NAME`).
    pub source: String,
    /// Step length, step limit and event policies.
    pub settings: SimSettings,
    /// Seed of all randomness in the episode (planners' seeds derive from it).
    pub seed: u64,
    /// Boundary and obstacles.
    pub map: Arc<Map>,
    /// Named start/goal regions for random configurations (`ipgsim sample`, `ipgsim eval`).
    pub zones: BTreeMap<String, Aabb>,
    /// The agents, in file order (index = [`AgentId`]).
    pub agents: Vec<SceneAgent>,
    /// The file as written (for writing concrete variants of it).
    pub file: SceneFile,
    /// The folder of the scene file (profiles are looked up relative to it).
    pub dir: Option<PathBuf>,
    /// The planner types it was read with (its own `plugins:` included); variants of it
    /// ([`Scene::variant`]) are read with the same.
    pub registry: Registry,
    /// Profiles fixed in memory, looked up by name before any folder: a scene rebuilt on
    /// another machine ([`Scene::with_pinned_profiles`]) finds the profiles it was first
    /// read with. Empty for a scene read from a file.
    pub pinned_profiles: Arc<PinnedProfiles>,
}

/// Agent profiles held in memory: name (as a scene or mix names it) -> (its text, where
/// it was read from, e.g. `agents/ipg.yaml` or `builtin:agents/ipg`).
pub type PinnedProfiles = BTreeMap<String, (String, String)>;

impl Scene {
    /// Reads a scene file, or a built-in scene by name (see [`builtin::SCENARIOS`]) when
    /// no such file exists, with the linked planner types and the plugins of
    /// `IPGSIM_PLUGIN_PATH`. A program that reads many scenes builds one [`Registry`] and
    /// calls [`Scene::load_with`].
    pub fn load(path_or_name: &str) -> Result<Scene, SceneError> {
        Self::load_with(path_or_name, &env_registry()?)
    }

    /// [`Scene::load`] with the planner types of `registry`.
    pub fn load_with(path_or_name: &str, registry: &Registry) -> Result<Scene, SceneError> {
        let path = Path::new(path_or_name);
        if !path.is_file() {
            let stem = path_or_name.strip_suffix(".yaml").unwrap_or(path_or_name);
            if let Some(text) = builtin::scenario(stem) {
                return Self::from_yaml_with(text, &format!("builtin:{stem}"), None, registry);
            }
        }
        let text = profile::read_text(path)?.ok_or_else(|| {
            let message = format!(
                "no such scene file; built-in scenes: {}",
                builtin::scenario_names().join(", ")
            );
            SceneError::unlocated(path_or_name, "", message)
        })?;
        Self::from_yaml_with(&text, path_or_name, path.parent(), registry)
    }

    /// Checks and resolves a scene built in memory (e.g. sampled), as if read from a file
    /// named `origin` in `dir`: it goes through YAML so it is checked exactly like a file.
    pub fn from_file(
        file: &SceneFile,
        origin: &str,
        dir: Option<&Path>,
    ) -> Result<Scene, SceneError> {
        Self::from_yaml(&file.to_yaml()?, origin, dir)
    }

    /// A concrete variant of this scene (e.g. sampled from its zones), checked like a file
    /// of the same origin and folder, with the planner types this scene was read with
    /// (its plugins are not loaded again). Resolved from the value itself, without a YAML
    /// round trip (which gives the same scene: numbers are written exactly), so a sampled
    /// crowd of 100,000 costs no text; its errors name the field but no line.
    pub fn variant(&self, file: &SceneFile, origin: &str) -> Result<Scene, SceneError> {
        self.registry.scope(|| {
            Resolver {
                origin,
                spans: &SpanTree::empty(),
                dir: self.dir.as_deref(),
                profiles: BTreeMap::new(),
                pinned: self.pinned_profiles.clone(),
            }
            .resolve(file.clone(), &self.registry)
        })
    }

    /// Scene YAML read as [`Scene::from_yaml_with`] does, with `pinned` profiles found by
    /// name before any folder (by the scene's agents and by everything that samples
    /// variants of it): a scene shipped to another machine with the profiles it was
    /// first read with resolves the same there.
    pub fn with_pinned_profiles(
        text: &str,
        origin: &str,
        dir: Option<&Path>,
        registry: &Registry,
        pinned: PinnedProfiles,
    ) -> Result<Scene, SceneError> {
        let registry = with_scene_plugins(text, origin, dir, registry)?;
        registry.scope(|| {
            let parsed = yaml::parse::<SceneFile>(origin, text)?;
            Resolver {
                origin,
                spans: &parsed.spans,
                dir,
                profiles: BTreeMap::new(),
                pinned: Arc::new(pinned),
            }
            .resolve(parsed.value, &registry)
        })
    }

    /// Parses scene YAML. `origin` names it in errors; profiles are looked up relative to
    /// `dir` (the scene file's folder), then `IPGSIM_AGENTS_PATH`, then the built-in
    /// profiles. Planner types: the linked ones and those of `IPGSIM_PLUGIN_PATH`.
    pub fn from_yaml(text: &str, origin: &str, dir: Option<&Path>) -> Result<Scene, SceneError> {
        Self::from_yaml_with(text, origin, dir, &env_registry()?)
    }

    /// [`Scene::from_yaml`] with the planner types of `registry`, to which the scene's
    /// own `plugins:` are added (in the returned scene's registry, not in `registry`).
    pub fn from_yaml_with(
        text: &str,
        origin: &str,
        dir: Option<&Path>,
        registry: &Registry,
    ) -> Result<Scene, SceneError> {
        let registry = with_scene_plugins(text, origin, dir, registry)?;
        parse_and_resolve(text, origin, dir, &registry)
    }

    /// Replaces the seed (of the scene and of its file).
    pub fn set_seed(&mut self, seed: u64) {
        self.seed = seed;
        self.file.seed = seed;
    }

    /// Replaces `max_steps` (of the scene and of its file); `steps` must be at least 1.
    pub fn set_max_steps(&mut self, steps: u64) -> Result<(), SceneError> {
        if steps == 0 {
            return Err(SceneError::unlocated("--steps", "", "must be at least 1"));
        }
        self.settings.max_steps = steps;
        self.file.max_steps = steps;
        Ok(())
    }

    /// Finds and checks the agent profile `name` as this scene's agents would (beside the
    /// scene file, `../agents`, `IPGSIM_AGENTS_PATH`, the built-ins). Returns the profile,
    /// its text, and the file it was read from (`None` for a built-in profile).
    pub fn profile(&self, name: &str) -> Result<(Profile, String, Option<PathBuf>), SceneError> {
        let spans = SpanTree::empty();
        let mut r = Resolver {
            origin: &self.source,
            spans: &spans,
            dir: self.dir.as_deref(),
            profiles: BTreeMap::new(),
            pinned: self.pinned_profiles.clone(),
        };
        let p = self.registry.scope(|| r.profile("profile", name))?;
        let (text, src) = r.find_profile(name)?.unwrap_or_default();
        let file = (!src.starts_with("builtin:")).then(|| PathBuf::from(src));
        Ok((p, text, file))
    }

    /// Builds one planner per agent.
    pub fn build_planners(&self) -> Result<Vec<Box<dyn Planner>>, SceneError> {
        self.agents
            .iter()
            .map(|a| {
                let ctx = BuildContext {
                    id: a.spec.id,
                    name: &a.spec.name,
                    radius: a.spec.radius,
                    dynamics: a.spec.dynamics,
                    limits: a.spec.limits,
                    dt: self.settings.dt,
                    seed: agent_seed(self.seed, a.spec.id),
                    perception: a.spec.perception,
                };
                a.planner.build(&ctx).map_err(|e| {
                    // A plugin's config error has no field: it points at the planner.
                    let path = match e.field.as_str() {
                        "" => format!("agents[{}].planner", a.spec.id),
                        f => format!("agents[{}].planner.{f}", a.spec.id),
                    };
                    SceneError::unlocated(&self.source, path, e.message)
                })
            })
            .collect()
    }

    /// Starts an episode of this scene.
    pub fn simulation(&self) -> Result<Simulation, SceneError> {
        let planners = self.build_planners()?;
        Simulation::new(
            self.settings,
            self.map.clone(),
            self.agents.iter().map(|a| a.spec.clone()).collect(),
            self.agents.iter().map(|a| a.start).collect(),
            planners,
        )
        .map_err(|e| SceneError::unlocated(&self.source, "", e.to_string()))
    }
}

/// The linked planner types and the plugins of `IPGSIM_PLUGIN_PATH`.
fn env_registry() -> Result<Registry, SceneError> {
    Registry::from_env().map_err(|e| SceneError::unlocated("IPGSIM_PLUGIN_PATH", "", e.to_string()))
}

/// `registry` with the scene's `plugins:` (relative to `dir`) loaded, so that their
/// planner types are known before the agents are read.
fn with_scene_plugins(
    text: &str,
    origin: &str,
    dir: Option<&Path>,
    registry: &Registry,
) -> Result<Registry, SceneError> {
    #[derive(Deserialize)]
    struct PluginList {
        #[serde(default)]
        plugins: Vec<String>,
    }
    let mut registry = registry.clone();
    if !text.contains("plugins") {
        return Ok(registry);
    }
    let list = yaml::parse::<PluginList>(origin, text)?;
    for (k, name) in list.value.plugins.iter().enumerate() {
        let p = match dir {
            Some(d) if Path::new(name).is_relative() => d.join(name),
            _ => PathBuf::from(name),
        };
        registry.load_plugin(&p).map_err(|e| {
            let path = format!("plugins[{k}]");
            SceneError::located(origin, list.spans.locate(&path), path, e.to_string())
        })?;
    }
    Ok(registry)
}

/// Parses and resolves scene YAML whose plugins are in `registry` already.
fn parse_and_resolve(
    text: &str,
    origin: &str,
    dir: Option<&Path>,
    registry: &Registry,
) -> Result<Scene, SceneError> {
    registry.scope(|| {
        let parsed = yaml::parse::<SceneFile>(origin, text)?;
        resolve_file(parsed.value, &parsed.spans, origin, dir, registry)
    })
}

/// Checks and resolves `file`, read from `origin` (its errors located through `spans`),
/// with profiles looked up from `dir`; inside `registry.scope`.
fn resolve_file(
    file: SceneFile,
    spans: &SpanTree,
    origin: &str,
    dir: Option<&Path>,
    registry: &Registry,
) -> Result<Scene, SceneError> {
    Resolver {
        origin,
        spans,
        dir,
        profiles: BTreeMap::new(),
        pinned: Arc::default(),
    }
    .resolve(file, registry)
}

/// The seed of agent `id`'s randomness: a SplitMix64 mix of the scene seed and the id.
pub fn agent_seed(seed: u64, id: AgentId) -> u64 {
    let mut z = seed
        ^ (id.0 as u64)
            .wrapping_add(1)
            .wrapping_mul(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}
