//! Scene files: the YAML format, agent profiles, validation, and building a
//! [`Simulation`] from a scene.
//!
//! Loading is three passes: the YAML is parsed (syntax, non-finite numbers), read
//! into the typed [`SceneFile`] (unknown fields, types, planner types), then checked
//! for meaning (sizes, limits, overlaps, bounds). Every error names the file, the
//! line and column, and the field path.

mod locate;
mod yaml;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use serde::{Deserialize, Serialize};

use crate::agent::{AgentId, AgentSpec, Goal, Perception};
use crate::builtin;
use crate::dynamics::{Dynamics, Limits, State};
use crate::geometry::{Aabb, Shape, Vec2};
use crate::map::{Map, Obstacle};
use crate::planner::{BuildContext, Planner, PlannerConfig};
use crate::registry::Registry;
use crate::sim::{OnCollision, OnGoal, OnPlannerError, SimSettings, Simulation};

pub use locate::SpanTree;

/// A scene that cannot be used, and where. When a scene has several independent mistakes
/// (in different obstacles, zones or agents), the first is this error and the others are
/// in [`SceneError::more`]; `Display` shows them all, one per line.
#[derive(Clone, PartialEq, thiserror::Error)]
pub struct SceneError {
    /// The file (or `builtin:NAME`).
    pub file: String,
    /// 1-based line, when known.
    pub line: Option<u64>,
    /// 1-based column, when known.
    pub column: Option<u64>,
    /// Field path, e.g. `agents[1].limits.v_min` (empty for the whole document).
    pub path: String,
    /// What is wrong and what is allowed.
    pub message: String,
    /// Further independent errors of the same scene, in file order.
    pub more: Vec<SceneError>,
}

impl SceneError {
    /// The first error of `errors` with the others as [`SceneError::more`]; `None` when
    /// there is none.
    pub fn collect(errors: Vec<SceneError>) -> Option<SceneError> {
        let mut it = errors.into_iter();
        let mut first = it.next()?;
        first.more.extend(it);
        Some(first)
    }

    /// This error and the further ones, in order.
    pub fn all(&self) -> impl Iterator<Item = &SceneError> {
        std::iter::once(self).chain(self.more.iter())
    }
}

/// Shows the `Display` text, so that `main` returning a `SceneError` prints the location
/// and message rather than the struct.
impl std::fmt::Debug for SceneError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        std::fmt::Display::fmt(self, f)
    }
}

impl std::fmt::Display for SceneError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}", self.file)?;
        if let Some(l) = self.line {
            write!(f, ":{l}")?;
            if let Some(c) = self.column {
                write!(f, ":{c}")?;
            }
        }
        if !self.path.is_empty() {
            write!(f, ": {}", self.path)?;
        }
        write!(f, ": {}", self.message)?;
        // Enough to fix a batch; the rest are in `more`.
        const SHOWN: usize = 9;
        for e in self.more.iter().take(SHOWN) {
            write!(f, "\n{e}")?;
        }
        if self.more.len() > SHOWN {
            write!(f, "\n... and {} more errors", self.more.len() - SHOWN)?;
        }
        Ok(())
    }
}

fn default_dt() -> f64 {
    0.1
}
fn default_max_steps() -> u64 {
    400
}

/// A scene file as written.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneFile {
    pub name: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub description: Option<String>,
    /// Step length (s). Default 0.1.
    #[serde(default = "default_dt")]
    pub dt: f64,
    /// Episode length limit (steps). Default 400.
    #[serde(default = "default_max_steps")]
    pub max_steps: u64,
    /// Seed of all randomness in the episode. Default 0.
    #[serde(default)]
    pub seed: u64,
    #[serde(default)]
    pub on_collision: OnCollision,
    #[serde(default)]
    pub on_goal: OnGoal,
    #[serde(default)]
    pub on_planner_error: OnPlannerError,
    /// Default senses of every agent (profiles and agents may change single fields).
    #[serde(default)]
    pub perception: Perception,
    pub boundary: Aabb,
    #[serde(default)]
    pub obstacles: Vec<ObstacleEntry>,
    /// Named start/goal regions for random configurations.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub zones: BTreeMap<String, Aabb>,
    /// Plugin libraries to load before the agents are read (paths relative to the file).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub plugins: Vec<String>,
    pub agents: Vec<AgentEntry>,
}

impl SceneFile {
    /// The file as YAML (what `ipgsim sample` writes); reading it back gives the same scene.
    pub fn to_yaml(&self) -> Result<String, SceneError> {
        yaml::to_string(self).map_err(|message| SceneError {
            file: self.name.clone(),
            line: None,
            column: None,
            path: String::new(),
            message: format!("cannot write the scene as YAML: {message}"),
            more: Vec::new(),
        })
    }
}

/// An obstacle as written: a shape with an optional name.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(tag = "shape", rename_all = "snake_case", deny_unknown_fields)]
pub enum ObstacleEntry {
    Circle {
        #[serde(default, skip_serializing_if = "Option::is_none")]
        name: Option<String>,
        center: [f64; 2],
        radius: f64,
    },
    Rectangle {
        #[serde(default, skip_serializing_if = "Option::is_none")]
        name: Option<String>,
        center: [f64; 2],
        size: [f64; 2],
        #[serde(default)]
        angle: f64,
    },
    Polygon {
        #[serde(default, skip_serializing_if = "Option::is_none")]
        name: Option<String>,
        vertices: Vec<[f64; 2]>,
    },
}

impl ObstacleEntry {
    pub fn split(&self) -> (Option<String>, Shape) {
        match self.clone() {
            ObstacleEntry::Circle {
                name,
                center,
                radius,
            } => (name, Shape::Circle { center, radius }),
            ObstacleEntry::Rectangle {
                name,
                center,
                size,
                angle,
            } => (
                name,
                Shape::Rectangle {
                    center,
                    size,
                    angle,
                },
            ),
            ObstacleEntry::Polygon { name, vertices } => (name, Shape::Polygon { vertices }),
        }
    }
}

/// Limits as written: any subset; the rest comes from the profile or the defaults.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LimitsPatch {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub v_min: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub v_max: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub a_max: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub w_max: Option<f64>,
}

impl LimitsPatch {
    fn apply(&self, l: &mut Limits) {
        if let Some(v) = self.v_min {
            l.v_min = v;
        }
        if let Some(v) = self.v_max {
            l.v_max = v;
        }
        if let Some(v) = self.a_max {
            l.a_max = v;
        }
        if let Some(v) = self.w_max {
            l.w_max = v;
        }
    }
}

/// Perception as written in a profile or agent: any subset of the fields.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PerceptionPatch {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub range: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub line_of_sight: Option<bool>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rear_occlusion: Option<bool>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub behind_radius: Option<f64>,
}

impl PerceptionPatch {
    fn apply(&self, p: &mut Perception) {
        if let Some(v) = self.range {
            p.range = v;
        }
        if let Some(v) = self.line_of_sight {
            p.line_of_sight = v;
        }
        if let Some(v) = self.rear_occlusion {
            p.rear_occlusion = v;
        }
        if let Some(v) = self.behind_radius {
            p.behind_radius = v;
        }
    }
}

/// Start state as written.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StartEntry {
    /// `[x, y]` (m).
    pub position: [f64; 2],
    /// Heading (rad). Default: facing the goal.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub heading: Option<f64>,
    /// Initial signed speed along the heading (m/s). Default 0.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub speed: Option<f64>,
    /// Initial velocity `[vx, vy]` (m/s), instead of heading and speed (holonomic agents).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub velocity: Option<[f64; 2]>,
}

/// Goal as written.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GoalEntry {
    /// `[x, y]` (m).
    pub position: [f64; 2],
    /// Goal heading (rad); omit to accept any heading.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub heading: Option<f64>,
    /// Distance tolerance (m). Default: the profile's `goal_tolerance`, else 0.2.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tolerance: Option<f64>,
    /// Heading tolerance (rad). Default 0.2.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub heading_tolerance: Option<f64>,
}

/// An agent as written in a scene.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AgentEntry {
    /// Display name. Default `agent<index>`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    /// An agent profile: a name from `agents/` or a path to a YAML file.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub profile: Option<String>,
    /// An inline planner; replaces the profile's.
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        deserialize_with = "crate::plugin::de::planner_opt"
    )]
    pub planner: Option<Arc<dyn PlannerConfig>>,
    /// Body radius (m).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub radius: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dynamics: Option<Dynamics>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub limits: Option<LimitsPatch>,
    /// Changes single fields of the scene's default perception.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub perception: Option<PerceptionPatch>,
    pub start: StartEntry,
    pub goal: GoalEntry,
}

fn default_radius() -> f64 {
    0.35
}
fn default_goal_tolerance() -> f64 {
    0.2
}

/// An agent profile (a file in `agents/`): a planner plus body and limits.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Profile {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub description: Option<String>,
    /// Body radius (m). Default 0.35.
    #[serde(default = "default_radius")]
    pub radius: f64,
    #[serde(default)]
    pub dynamics: Dynamics,
    #[serde(default)]
    pub limits: LimitsPatch,
    /// Goal distance tolerance (m). Default 0.2.
    #[serde(default = "default_goal_tolerance")]
    pub goal_tolerance: f64,
    /// Changes single fields of the scene's default perception.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub perception: Option<PerceptionPatch>,
    #[serde(deserialize_with = "crate::plugin::de::planner")]
    pub planner: Arc<dyn PlannerConfig>,
    /// Ranges drawn per agent when scenes are sampled (`ipgsim sample`, `ipgsim eval`);
    /// ignored by scenes that name the profile directly.
    #[serde(default, skip_serializing_if = "ProfileRandomize::is_empty")]
    pub randomize: ProfileRandomize,
}

/// Uniform ranges `[low, high]` of body parameters, drawn per sampled agent and written
/// into the concrete scene (the planner's own `randomize` covers planner parameters).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProfileRandomize {
    /// Body radius (m).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub radius: Option<[f64; 2]>,
    /// Largest forward speed (m/s).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub v_max: Option<[f64; 2]>,
    /// Largest acceleration (m/s^2).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub a_max: Option<[f64; 2]>,
    /// Largest turn rate (rad/s).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub w_max: Option<[f64; 2]>,
}

impl ProfileRandomize {
    pub fn is_empty(&self) -> bool {
        self.fields().iter().all(|(_, r)| r.is_none())
    }
    /// `(field name, range)` in a fixed order (the order values are drawn in).
    pub fn fields(&self) -> [(&'static str, Option<[f64; 2]>); 4] {
        [
            ("radius", self.radius),
            ("v_max", self.v_max),
            ("a_max", self.a_max),
            ("w_max", self.w_max),
        ]
    }
}

/// One agent of a loaded scene, fully resolved.
#[derive(Debug, Clone)]
pub struct SceneAgent {
    pub spec: AgentSpec,
    pub start: State,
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
    pub name: String,
    pub description: Option<String>,
    /// Where it was read from (a path, or `builtin:NAME`).
    pub source: String,
    pub settings: SimSettings,
    pub seed: u64,
    pub map: Arc<Map>,
    pub zones: BTreeMap<String, Aabb>,
    pub agents: Vec<SceneAgent>,
    /// The file as written (for writing concrete variants of it).
    pub file: SceneFile,
    /// The folder of the scene file (profiles are looked up relative to it).
    pub dir: Option<PathBuf>,
    /// The planner types it was read with (its own `plugins:` included); variants of it
    /// ([`Scene::variant`]) are read with the same.
    pub registry: Registry,
}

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
        let text = std::fs::read_to_string(path).map_err(|e| SceneError {
            file: path_or_name.to_string(),
            line: None,
            column: None,
            path: String::new(),
            message: format!(
                "cannot read the scene file: {e}{}",
                if path.is_file() {
                    String::new()
                } else {
                    format!(
                        "; built-in scenes: {}",
                        builtin::scenario_names().join(", ")
                    )
                }
            ),
            more: Vec::new(),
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
    /// (its plugins are not loaded again).
    pub fn variant(&self, file: &SceneFile, origin: &str) -> Result<Scene, SceneError> {
        parse_and_resolve(
            &file.to_yaml()?,
            origin,
            self.dir.as_deref(),
            &self.registry,
        )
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
            return Err(SceneError {
                file: "--steps".into(),
                line: None,
                column: None,
                path: String::new(),
                message: "must be at least 1".into(),
                more: Vec::new(),
            });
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
        };
        let p = self.registry.scope(|| r.profile("profile", name))?;
        let (text, src) = r.find_profile(name).unwrap_or_default();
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
                a.planner.build(&ctx).map_err(|e| SceneError {
                    file: self.source.clone(),
                    line: None,
                    column: None,
                    // A plugin's config error has no field: it points at the planner.
                    path: match e.field.as_str() {
                        "" => format!("agents[{}].planner", a.spec.id),
                        f => format!("agents[{}].planner.{f}", a.spec.id),
                    },
                    message: e.message,
                    more: Vec::new(),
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
        .map_err(|e| SceneError {
            file: self.source.clone(),
            line: None,
            column: None,
            path: String::new(),
            message: e.to_string(),
            more: Vec::new(),
        })
    }
}

/// The linked planner types and the plugins of `IPGSIM_PLUGIN_PATH`.
fn env_registry() -> Result<Registry, SceneError> {
    Registry::from_env().map_err(|e| SceneError {
        file: "IPGSIM_PLUGIN_PATH".to_string(),
        line: None,
        column: None,
        path: String::new(),
        message: e.to_string(),
        more: Vec::new(),
    })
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
            let loc = list.spans.locate(&path);
            SceneError {
                file: origin.to_string(),
                line: loc.map(|l| l.0),
                column: loc.map(|l| l.1),
                path,
                message: e.to_string(),
                more: Vec::new(),
            }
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
        Resolver {
            origin,
            spans: &parsed.spans,
            dir,
            profiles: BTreeMap::new(),
        }
        .resolve(parsed.value, registry)
    })
}

/// The entry of `known` nearest to `word` in edits, if at most two edits away (a typo).
pub(crate) fn closest<'a>(word: &str, known: &'a [String]) -> Option<&'a str> {
    fn edits(a: &str, b: &str) -> usize {
        let b: Vec<char> = b.chars().collect();
        let mut row: Vec<usize> = (0..=b.len()).collect();
        for (i, ca) in a.chars().enumerate() {
            let mut prev = row[0];
            row[0] = i + 1;
            for (j, cb) in b.iter().enumerate() {
                let here = row[j + 1];
                row[j + 1] = (prev + usize::from(ca != *cb))
                    .min(row[j] + 1)
                    .min(here + 1);
                prev = here;
            }
        }
        row[b.len()]
    }
    known
        .iter()
        .map(|k| (edits(word, k), k))
        .filter(|(d, k)| *d <= 2 && *d < k.len())
        .min()
        .map(|(_, k)| k.as_str())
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

struct Resolver<'a> {
    origin: &'a str,
    spans: &'a SpanTree,
    dir: Option<&'a Path>,
    /// Loaded profiles: (profile, its file, its span tree).
    profiles: BTreeMap<String, (Profile, String, SpanTree)>,
}

impl Resolver<'_> {
    fn err(&self, path: impl Into<String>, message: impl Into<String>) -> SceneError {
        let path = path.into();
        let (line, column) = self
            .spans
            .locate(&path)
            .map(|(l, c)| (Some(l), Some(c)))
            .unwrap_or((None, None));
        SceneError {
            file: self.origin.to_string(),
            line,
            column,
            path,
            message: message.into(),
            more: Vec::new(),
        }
    }

    fn positive(&self, path: &str, v: f64) -> Result<(), SceneError> {
        if v > 0.0 {
            Ok(())
        } else {
            Err(self.err(path, format!("must be > 0 (got {v})")))
        }
    }

    fn resolve(mut self, file: SceneFile, registry: &Registry) -> Result<Scene, SceneError> {
        // The name becomes the default output folder: one plain path component.
        let n = &file.name;
        if n.is_empty() || n == "." || n == ".." || n.contains(['/', '\\', '\0']) {
            return Err(self.err(
                "name",
                format!("`{n}` must be a non-empty name without path separators"),
            ));
        }
        self.positive("dt", file.dt)?;
        if file.max_steps == 0 {
            return Err(self.err("max_steps", "must be at least 1"));
        }
        let b = file.boundary;
        if !(b.min[0] < b.max[0]
            && b.min[1] < b.max[1]
            && b.width().is_finite()
            && b.height().is_finite())
        {
            return Err(self.err(
                "boundary",
                format!(
                    "min {:?} must be below max {:?} in both x and y",
                    b.min, b.max
                ),
            ));
        }
        self.check_perception("perception", &file.perception)?;
        // From here on, mistakes in different obstacles, zones and agents are independent:
        // all of them are reported at once.
        let mut errors = Vec::new();
        let mut obstacles = Vec::new();
        for (k, entry) in file.obstacles.iter().enumerate() {
            let (name, shape) = entry.split();
            match Obstacle::new(name, shape) {
                Ok(o) => obstacles.push(o),
                Err(e) => {
                    let field = match e {
                        crate::geometry::ShapeError::NonPositive { field, .. } => field,
                        _ => "vertices",
                    };
                    errors.push(self.err(format!("obstacles[{k}].{field}"), e.to_string()));
                }
            }
        }
        for (name, z) in &file.zones {
            let p = format!("zones.{name}");
            if !(z.min[0] < z.max[0] && z.min[1] < z.max[1]) {
                errors.push(self.err(&p, "min must be below max in both x and y"));
            } else if !(b.contains(Vec2::new(z.min[0], z.min[1]))
                && b.contains(Vec2::new(z.max[0], z.max[1])))
            {
                errors.push(self.err(&p, "zone must lie inside the boundary"));
            }
        }
        if file.zones.len() == 1 {
            errors.push(self.err(
                "zones",
                "one zone is of no use: random configurations (`ipgsim sample`, `ipgsim eval`) put \
                 each agent's start and goal in two different zones; add a second zone or remove `zones`",
            ));
        }
        if obstacles.len() < file.obstacles.len()
            && let Some(e) = SceneError::collect(std::mem::take(&mut errors))
        {
            // The agents are checked against the obstacles: without all of them, stop here.
            return Err(e);
        }
        let map = Arc::new(Map::new(b, obstacles));
        if file.agents.is_empty() {
            errors.push(self.err("agents", "a scene needs at least one agent"));
        }
        let mut agents: Vec<SceneAgent> = Vec::new();
        for (i, entry) in file.agents.iter().enumerate() {
            let a = match self.agent(i, entry, &file, &map) {
                Ok(a) => a,
                Err(e) => {
                    errors.push(e);
                    continue;
                }
            };
            if let Some(prev) = agents.iter().find(|p| p.spec.name == a.spec.name) {
                errors.push(self.err(
                    format!("agents[{i}].name"),
                    format!(
                        "name `{}` is already used by agent {}",
                        a.spec.name, prev.spec.id
                    ),
                ));
            }
            for prev in &agents {
                let d = (prev.start.position() - a.start.position()).norm();
                if d < prev.spec.radius + a.spec.radius {
                    errors.push(self.err(
                        format!("agents[{i}].start.position"),
                        format!(
                            "start overlaps agent {} `{}` (centres {d:.3} m apart, radii sum {:.3} m)",
                            prev.spec.id,
                            prev.spec.name,
                            prev.spec.radius + a.spec.radius
                        ),
                    ));
                }
                // Agents that stay at their goals must fit there together: somewhere within
                // both tolerances the bodies must be apart.
                let g = (prev.spec.goal.position() - a.spec.goal.position()).norm();
                let room = g + prev.spec.goal.tolerance + a.spec.goal.tolerance;
                if file.on_goal == OnGoal::Stay && room < prev.spec.radius + a.spec.radius {
                    errors.push(self.err(
                        format!("agents[{i}].goal.position"),
                        format!(
                            "goal is {g:.3} m from the goal of agent {} `{}`; with both \
                             tolerances the bodies cannot be {:.3} m apart there: they would \
                             collide on arrival (move a goal, or use `on_goal: remove` to take \
                             agents out at their goals)",
                            prev.spec.id,
                            prev.spec.name,
                            prev.spec.radius + a.spec.radius
                        ),
                    ));
                    break;
                }
            }
            agents.push(a);
        }
        if let Some(e) = SceneError::collect(errors) {
            return Err(e);
        }
        let scene = Scene {
            name: file.name.clone(),
            description: file.description.clone(),
            source: self.origin.to_string(),
            settings: SimSettings {
                dt: file.dt,
                max_steps: file.max_steps,
                on_collision: file.on_collision,
                on_goal: file.on_goal,
                on_planner_error: file.on_planner_error,
            },
            seed: file.seed,
            map,
            zones: file.zones.clone(),
            agents,
            file,
            dir: self.dir.map(Path::to_path_buf),
            registry: registry.clone(),
        };
        // Building the planners checks their parameters.
        scene.build_planners().map_err(|e| {
            let i: usize = e
                .path
                .strip_prefix("agents[")
                .and_then(|r| r.split(']').next())
                .and_then(|s| s.parse().ok())
                .unwrap_or(0);
            let field = e.path.split(".planner.").nth(1).unwrap_or("").to_string();
            let in_profile = match field.as_str() {
                "" => "planner".to_string(),
                f => format!("planner.{f}"),
            };
            match scene.agents.get(i).and_then(|a| {
                scene.file.agents[i]
                    .planner
                    .is_none()
                    .then_some(a.profile.as_ref())
                    .flatten()
            }) {
                // The planner came from a profile: point at the profile.
                Some(profile) => {
                    let (_, src, spans) = &self.profiles[profile];
                    let path = in_profile;
                    let loc = spans.locate(&path);
                    SceneError {
                        file: src.clone(),
                        line: loc.map(|l| l.0),
                        column: loc.map(|l| l.1),
                        path,
                        message: format!("{} (used by agents[{i}])", e.message),
                        more: Vec::new(),
                    }
                }
                None => self.err(e.path.clone(), e.message),
            }
        })?;
        Ok(scene)
    }

    fn check_perception(&self, path: &str, p: &Perception) -> Result<(), SceneError> {
        self.positive(&format!("{path}.range"), p.range)?;
        if !(p.behind_radius >= 0.0) {
            return Err(self.err(
                format!("{path}.behind_radius"),
                format!("must be >= 0 (got {})", p.behind_radius),
            ));
        }
        Ok(())
    }

    fn agent(
        &mut self,
        i: usize,
        e: &AgentEntry,
        file: &SceneFile,
        map: &Map,
    ) -> Result<SceneAgent, SceneError> {
        let at = |f: &str| format!("agents[{i}].{f}");
        let profile = match &e.profile {
            Some(name) => Some(self.profile(&at("profile"), name)?),
            None => None,
        };
        let planner = match (&e.planner, &profile) {
            (Some(p), _) => p.clone(),
            (None, Some(p)) => p.planner.clone(),
            (None, None) => {
                return Err(self.err(
                    format!("agents[{i}]"),
                    format!(
                        "needs a `profile` or a `planner`; known planner types: {}",
                        crate::registry::Registry::with_current(|r| r.names()).join(", ")
                    ),
                ));
            }
        };
        let radius = e
            .radius
            .or(profile.as_ref().map(|p| p.radius))
            .unwrap_or_else(default_radius);
        self.positive(&at("radius"), radius)?;
        let dynamics = e
            .dynamics
            .or(profile.as_ref().map(|p| p.dynamics))
            .unwrap_or_default();
        let mut limits = Limits::default();
        if let Some(p) = &profile {
            p.limits.apply(&mut limits);
        }
        if let Some(l) = &e.limits {
            l.apply(&mut limits);
        }
        if let Err((field, err)) = limits.validate() {
            let path = if e.limits.is_some() {
                at(&format!("limits.{field}"))
            } else {
                at("profile")
            };
            return Err(self.err(path, err.to_string()));
        }
        // Layered field by field: scene defaults < profile < agent entry.
        let mut perception = file.perception;
        for patch in [profile.as_ref().and_then(|p| p.perception), e.perception]
            .into_iter()
            .flatten()
        {
            patch.apply(&mut perception);
        }
        self.check_perception(&at("perception"), &perception)?;

        let g = &e.goal;
        let tolerance = g
            .tolerance
            .or(profile.as_ref().map(|p| p.goal_tolerance))
            .unwrap_or_else(default_goal_tolerance);
        self.positive(&at("goal.tolerance"), tolerance)?;
        let heading_tolerance = g.heading_tolerance.unwrap_or(0.2);
        self.positive(&at("goal.heading_tolerance"), heading_tolerance)?;
        let goal = Goal {
            position: g.position,
            heading: g.heading,
            tolerance,
            heading_tolerance,
        };

        let s = &e.start;
        for (what, h) in [("start.heading", s.heading), ("goal.heading", g.heading)] {
            if let Some(h) = h
                && h.abs() > std::f64::consts::TAU
            {
                return Err(self.err(
                    at(what),
                    format!(
                        "{h} is more than a full turn: headings are in radians (90 degrees is \
                         1.5708, 180 degrees is 3.14159); give a value in [-6.2832, 6.2832]"
                    ),
                ));
            }
        }
        let p0 = Vec2::new(s.position[0], s.position[1]);
        let start = match s.velocity {
            Some(vel) => {
                if s.speed.is_some() {
                    return Err(self.err(
                        at("start.velocity"),
                        "give either `velocity` or `speed`, not both",
                    ));
                }
                let toward = goal.position() - p0;
                let heading = s.heading.unwrap_or(toward.y.atan2(toward.x));
                State::with_velocity(p0.x, p0.y, Vec2::new(vel[0], vel[1]), heading)
            }
            None => {
                let toward = goal.position() - p0;
                let heading = s.heading.unwrap_or(if toward.norm() > 0.0 {
                    toward.y.atan2(toward.x)
                } else {
                    0.0
                });
                State::new(p0.x, p0.y, heading, s.speed.unwrap_or(0.0))
            }
        };
        // Holonomic agents have no reverse gear: their speed is a magnitude.
        let v_low = match dynamics {
            Dynamics::Unicycle => limits.v_min,
            Dynamics::Holonomic => 0.0,
        };
        if start.v > limits.v_max + 1e-9 || start.v < v_low - 1e-9 {
            return Err(self.err(
                at("start"),
                format!(
                    "initial speed {} is outside [{v_low}, {}] allowed for this {} agent",
                    start.v,
                    limits.v_max,
                    dynamics.name()
                ),
            ));
        }

        // Bounds and obstacles: the body must fit at the start and at the goal.
        for (what, q) in [("start.position", p0), ("goal.position", goal.position())] {
            let clearance = map.boundary_clearance(q);
            if clearance < radius {
                let b = map.boundary;
                return Err(self.err(
                    at(what),
                    format!(
                        "[{}, {}] puts the body (radius {radius}) outside the boundary x [{}, {}], y [{}, {}]",
                        q.x, q.y, b.min[0], b.max[0], b.min[1], b.max[1]
                    ),
                ));
            }
            for (k, o) in map.obstacles.iter().enumerate() {
                let d = o.signed_distance(q);
                if d < radius {
                    let label = o
                        .name
                        .as_ref()
                        .map(|n| format!("obstacles[{k}] `{n}`"))
                        .unwrap_or(format!("obstacles[{k}]"));
                    return Err(self.err(
                        at(what),
                        format!(
                            "[{}, {}] overlaps {label} (distance {d:.3} m < radius {radius})",
                            q.x, q.y
                        ),
                    ));
                }
            }
        }

        Ok(SceneAgent {
            spec: AgentSpec {
                id: AgentId(i),
                name: e.name.clone().unwrap_or(format!("agent{i}")),
                radius,
                dynamics,
                limits,
                goal,
                perception,
            },
            start,
            planner,
            profile: e.profile.clone(),
        })
    }

    /// Finds, parses and checks a profile (cached per scene).
    fn profile(&mut self, path: &str, name: &str) -> Result<Profile, SceneError> {
        if let Some((p, _, _)) = self.profiles.get(name) {
            return Ok(p.clone());
        }
        let (text, src) = self
            .find_profile(name)
            .ok_or_else(|| self.err(path, self.no_profile_message(name)))?;
        let parsed = yaml::parse::<Profile>(&src, &text)?;
        let p = parsed.value;
        let perr = |field: &str, msg: String| {
            let (line, column) = parsed
                .spans
                .locate(field)
                .map(|(l, c)| (Some(l), Some(c)))
                .unwrap_or((None, None));
            SceneError {
                file: src.clone(),
                line,
                column,
                path: field.to_string(),
                message: msg,
                more: Vec::new(),
            }
        };
        if !(p.radius > 0.0) {
            return Err(perr("radius", format!("must be > 0 (got {})", p.radius)));
        }
        if !(p.goal_tolerance > 0.0) {
            return Err(perr(
                "goal_tolerance",
                format!("must be > 0 (got {})", p.goal_tolerance),
            ));
        }
        let mut l = Limits::default();
        p.limits.apply(&mut l);
        if let Err((field, e)) = l.validate() {
            return Err(perr(&format!("limits.{field}"), e.to_string()));
        }
        for (field, range) in p.randomize.fields() {
            if let Some([lo, hi]) = range
                && !(lo > 0.0 && lo <= hi)
            {
                return Err(perr(
                    &format!("randomize.{field}"),
                    format!("must be [low, high] with 0 < low <= high (got [{lo}, {hi}])"),
                ));
            }
        }
        self.profiles
            .insert(name.to_string(), (p.clone(), src, parsed.spans));
        Ok(p)
    }

    /// Why profile `name` was not found: where it was looked for, the built-ins, and the
    /// closest known name when one is near.
    fn no_profile_message(&self, name: &str) -> String {
        let dirs = self.profile_dirs();
        let looked = if dirs.is_empty() {
            "no profile folders: the scene is not a file and IPGSIM_AGENTS_PATH is unset"
                .to_string()
        } else {
            format!(
                "looked in {}",
                dirs.iter()
                    .map(|d| d.display().to_string())
                    .collect::<Vec<_>>()
                    .join(", ")
            )
        };
        let mut known: Vec<String> = builtin::profile_names()
            .iter()
            .map(|s| s.to_string())
            .collect();
        for d in &dirs {
            if let Ok(entries) = std::fs::read_dir(d) {
                known.extend(entries.filter_map(|e| {
                    let p = e.ok()?.path();
                    (p.extension()? == "yaml").then(|| p.file_stem()?.to_str().map(String::from))?
                }));
            }
        }
        let hint = closest(name, &known)
            .map(|k| format!("; did you mean `{k}`?"))
            .unwrap_or_default();
        format!(
            "no agent profile `{name}` ({looked}); built-in profiles: {}{hint}",
            builtin::profile_names().join(", ")
        )
    }

    fn profile_dirs(&self) -> Vec<PathBuf> {
        let mut dirs = Vec::new();
        if let Some(d) = self.dir {
            dirs.push(d.join("agents"));
            dirs.push(d.join("..").join("agents"));
        }
        if let Some(var) = std::env::var_os("IPGSIM_AGENTS_PATH") {
            dirs.extend(std::env::split_paths(&var));
        }
        dirs
    }

    fn find_profile(&self, name: &str) -> Option<(String, String)> {
        let looks_like_path = name.ends_with(".yaml") || name.contains('/');
        if looks_like_path {
            let p = match self.dir {
                Some(d) if Path::new(name).is_relative() => d.join(name),
                _ => PathBuf::from(name),
            };
            return std::fs::read_to_string(&p)
                .ok()
                .map(|t| (t, p.display().to_string()));
        }
        for d in self.profile_dirs() {
            let p = d.join(format!("{name}.yaml"));
            if let Ok(t) = std::fs::read_to_string(&p) {
                return Some((t, p.display().to_string()));
            }
        }
        builtin::profile(name).map(|t| (t.to_string(), format!("builtin:agents/{name}")))
    }
}
