//! Resolution: a parsed [`SceneFile`] checked for meaning (sizes, limits, overlaps,
//! bounds; profiles merged field by field: defaults < profile < agent entry) and turned
//! into a [`Scene`]. Errors are located through the file's span tree.

use std::collections::BTreeMap;
use std::path::Path;
use std::sync::Arc;

use super::file::{default_goal_tolerance, default_radius};
use super::{
    AgentEntry, PinnedProfiles, Profile, Scene, SceneAgent, SceneError, SceneFile, SpanTree,
};
use crate::agent::{AgentId, AgentSpec, Goal, Perception};
use crate::dynamics::{Dynamics, Limits, State};
use crate::geometry::{Shape, Vec2};
use crate::map::{Map, Obstacle};
use crate::registry::Registry;
use crate::sim::SimSettings;

mod agents;

pub(super) struct Resolver<'a> {
    pub(super) origin: &'a str,
    pub(super) spans: &'a SpanTree,
    pub(super) dir: Option<&'a Path>,
    /// Loaded profiles: (profile, its file, its span tree).
    pub(super) profiles: BTreeMap<String, (Profile, String, SpanTree)>,
    /// Profiles fixed in memory (see [`Scene::pinned_profiles`]), looked up first.
    pub(super) pinned: Arc<PinnedProfiles>,
}

/// Bounds on the scene's numbers that keep the arithmetic finite and precise: steps of
/// at most 10 s and at least a microsecond; coordinates and sizes within 10,000 km (f64
/// then still resolves nanometres).
pub const MIN_DT: f64 = 1e-6;
/// See [`MIN_DT`].
pub const MAX_DT: f64 = 10.0;
/// See [`MIN_DT`] (m).
pub const MAX_COORD: f64 = 1e7;
/// Bounds of `plan_timeout` (s): a millisecond to a day.
pub const MIN_PLAN_TIMEOUT: f64 = 1e-3;
/// See [`MIN_PLAN_TIMEOUT`].
pub const MAX_PLAN_TIMEOUT: f64 = 86_400.0;

/// Checks a scene's or an agent's name, which become folder names, CSV cells and labels:
/// not empty or blank, no surrounding white space, no control or invisible format
/// characters (NUL, tab, newline, a byte-order mark, ...). On failure: why, for a message.
pub fn plain_name(n: &str) -> Result<(), String> {
    let shown = n.escape_debug();
    if n.trim().is_empty() {
        return Err(format!(
            "\"{shown}\" must be a non-empty name, not only white space"
        ));
    }
    if n.trim() != n {
        return Err(format!(
            "\"{shown}\" must not start or end with white space"
        ));
    }
    // Cc: control characters; U+FEFF and the other format characters render as nothing.
    let invisible = |c: char| {
        c.is_control()
            || matches!(c, '\u{200b}'..='\u{200f}' | '\u{2028}'..='\u{202e}' | '\u{2060}'..='\u{206f}' | '\u{feff}')
    };
    if let Some(c) = n.chars().find(|&c| invisible(c)) {
        return Err(format!(
            "\"{shown}\" must not contain control or invisible characters (found U+{:04X})",
            c as u32
        ));
    }
    Ok(())
}

/// `v` for a message: in scientific notation when very large or small.
fn number(v: f64) -> String {
    if v != 0.0 && v.is_finite() && !(1e-4..1e6).contains(&v.abs()) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

/// Every number of a shape that is a coordinate or a size (m), with its field name.
fn shape_numbers(shape: &Shape) -> Vec<(String, f64)> {
    match shape {
        Shape::Circle { center, radius } => vec![
            ("center[0]".into(), center[0]),
            ("center[1]".into(), center[1]),
            ("radius".into(), *radius),
        ],
        Shape::Rectangle { center, size, .. } => vec![
            ("center[0]".into(), center[0]),
            ("center[1]".into(), center[1]),
            ("size[0]".into(), size[0]),
            ("size[1]".into(), size[1]),
        ],
        Shape::Polygon { vertices } => vertices
            .iter()
            .enumerate()
            .flat_map(|(i, v)| {
                [
                    (format!("vertices[{i}][0]"), v[0]),
                    (format!("vertices[{i}][1]"), v[1]),
                ]
            })
            .collect(),
    }
}

impl Resolver<'_> {
    pub(super) fn err(&self, path: impl Into<String>, message: impl Into<String>) -> SceneError {
        let path = path.into();
        SceneError::located(self.origin, self.spans.locate(&path), path, message)
    }

    pub(super) fn positive(&self, path: &str, v: f64) -> Result<(), SceneError> {
        if v > 0.0 {
            Ok(())
        } else {
            Err(self.err(path, format!("must be > 0 (got {v})")))
        }
    }

    pub(super) fn resolve(
        mut self,
        file: SceneFile,
        registry: &Registry,
    ) -> Result<Scene, SceneError> {
        self.check_header(&file)?;
        // From here on, mistakes in different obstacles, zones and agents are independent:
        // all of them are reported at once.
        let mut errors = Vec::new();
        let map = self.map(&file, &mut errors)?;
        let agents = self.agents(&file, &map, &mut errors);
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
                plan_timeout: file.plan_timeout,
            },
            seed: file.seed,
            map,
            zones: file.zones.clone(),
            agents,
            file,
            dir: self.dir.map(Path::to_path_buf),
            pinned_profiles: self.pinned.clone(),
            registry: registry.clone(),
        };
        self.check_planners(&scene)?;
        Ok(scene)
    }

    /// The scene-wide fields: name, dt, max_steps, boundary, default perception.
    fn check_header(&self, file: &SceneFile) -> Result<(), SceneError> {
        // The name becomes the default output folder: one plain path component.
        let n = &file.name;
        if let Err(why) = plain_name(n) {
            return Err(self.err("name", why));
        }
        if n == "." || n == ".." || n.contains(['/', '\\']) {
            return Err(self.err(
                "name",
                format!("`{n}` must be a non-empty name without path separators"),
            ));
        }
        if !(MIN_DT..=MAX_DT).contains(&file.dt) {
            return Err(self.err(
                "dt",
                format!("must be in [1e-6, {MAX_DT}] s (got {})", number(file.dt)),
            ));
        }
        if file.max_steps == 0 {
            return Err(self.err("max_steps", "must be at least 1"));
        }
        if let Some(t) = file.plan_timeout
            && !(MIN_PLAN_TIMEOUT..=MAX_PLAN_TIMEOUT).contains(&t)
        {
            return Err(self.err(
                "plan_timeout",
                format!(
                    "must be in [{MIN_PLAN_TIMEOUT}, {MAX_PLAN_TIMEOUT}] s (got {})",
                    number(t)
                ),
            ));
        }
        let b = file.boundary;
        for (k, v) in [b.min[0], b.min[1], b.max[0], b.max[1]]
            .into_iter()
            .enumerate()
        {
            if !(v.abs() <= MAX_COORD) {
                let field = ["min[0]", "min[1]", "max[0]", "max[1]"][k];
                return Err(self.err(
                    format!("boundary.{field}"),
                    format!("must be within +-{MAX_COORD:e} m (got {})", number(v)),
                ));
            }
        }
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
        Ok(())
    }

    /// The map: obstacles (each checked) and zones. An unusable obstacle ends the check
    /// here, since the agents are checked against all obstacles.
    fn map(&self, file: &SceneFile, errors: &mut Vec<SceneError>) -> Result<Arc<Map>, SceneError> {
        let b = file.boundary;
        let mut obstacles = Vec::new();
        for (k, entry) in file.obstacles.iter().enumerate() {
            let (name, shape) = entry.split();
            if let Some((field, v)) = shape_numbers(&shape)
                .into_iter()
                .find(|(_, v)| !(v.abs() <= MAX_COORD))
            {
                errors.push(self.err(
                    format!("obstacles[{k}].{field}"),
                    format!("must be within +-{MAX_COORD:e} m (got {})", number(v)),
                ));
                continue;
            }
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
            && let Some(e) = SceneError::collect(std::mem::take(errors))
        {
            // The agents are checked against the obstacles: without all of them, stop here.
            return Err(e);
        }
        Ok(Arc::new(Map::new(b, obstacles)))
    }

    /// Builds every planner once to check its parameters; an error in a planner that came
    /// from a profile points into the profile.
    fn check_planners(&self, scene: &Scene) -> Result<(), SceneError> {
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
                    let message = format!("{} (used by agents[{i}])", e.message);
                    SceneError::located(src, spans.locate(&in_profile), in_profile, message)
                }
                None => self.err(e.path.clone(), e.message),
            }
        })?;
        Ok(())
    }

    /// `start.time` in whole steps: a finite time >= 0 within the episode.
    fn enter_step(&self, i: usize, e: &AgentEntry, file: &SceneFile) -> Result<u64, SceneError> {
        let Some(t) = e.start.time else {
            return Ok(0);
        };
        let path = format!("agents[{i}].start.time");
        if !(t.is_finite() && t >= 0.0) {
            return Err(self.err(path, format!("must be a time >= 0 s (got {t})")));
        }
        // A bad dt is reported by the header's checks.
        let dt = file.dt.clamp(MIN_DT, MAX_DT);
        let k = (t / dt).round();
        if k > file.max_steps as f64 {
            return Err(self.err(
                path,
                format!(
                    "{t} s is after the episode's end ({} steps of {dt} s): the agent would never enter",
                    file.max_steps
                ),
            ));
        }
        Ok(k as u64)
    }

    pub(super) fn check_perception(&self, path: &str, p: &Perception) -> Result<(), SceneError> {
        self.positive(&format!("{path}.range"), p.range)?;
        if !(p.behind_radius >= 0.0) {
            return Err(self.err(
                format!("{path}.behind_radius"),
                format!("must be >= 0 (got {})", p.behind_radius),
            ));
        }
        Ok(())
    }

    pub(super) fn agent(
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
        let limits = self.limits(i, e, profile.as_ref())?;
        // Layered field by field: scene defaults < profile < agent entry.
        let mut perception = file.perception;
        for patch in [profile.as_ref().and_then(|p| p.perception), e.perception]
            .into_iter()
            .flatten()
        {
            patch.apply(&mut perception);
        }
        self.check_perception(&at("perception"), &perception)?;

        let goal = self.goal(i, e, profile.as_ref())?;
        let start = self.start(i, e, &goal, dynamics, &limits)?;

        // Bounds and obstacles: the body must fit at the start and at the goal.
        let p0 = start.position();
        for (what, q) in [("start.position", p0), ("goal.position", goal.position())] {
            self.fits(&at(what), q, radius, map)?;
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
                reactive: planner.reacts_to_others(),
                enter_step: self.enter_step(i, e, file)?,
            },
            start,
            planner,
            profile: e.profile.clone(),
        })
    }

    /// The agent's limits: defaults < profile < entry, checked.
    fn limits(
        &self,
        i: usize,
        e: &AgentEntry,
        profile: Option<&Profile>,
    ) -> Result<Limits, SceneError> {
        let at = |f: &str| format!("agents[{i}].{f}");
        let mut limits = Limits::default();
        if let Some(p) = profile {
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
        Ok(limits)
    }

    /// The agent's goal with its tolerances (entry < profile < default).
    fn goal(
        &self,
        i: usize,
        e: &AgentEntry,
        profile: Option<&Profile>,
    ) -> Result<Goal, SceneError> {
        let at = |f: &str| format!("agents[{i}].{f}");
        let g = &e.goal;
        let tolerance = g
            .tolerance
            .or(profile.map(|p| p.goal_tolerance))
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

        Ok(goal)
    }

    /// The agent's start state: heading toward the goal unless given, speed or velocity
    /// within the limits.
    fn start(
        &self,
        i: usize,
        e: &AgentEntry,
        goal: &Goal,
        dynamics: Dynamics,
        limits: &Limits,
    ) -> Result<State, SceneError> {
        let at = |f: &str| format!("agents[{i}].{f}");
        let g = &e.goal;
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

        Ok(start)
    }

    /// A body of `radius` at `q` lies inside the boundary and clear of every obstacle.
    fn fits(&self, path: &str, q: Vec2, radius: f64, map: &Map) -> Result<(), SceneError> {
        let clearance = map.boundary_clearance(q);
        if clearance < radius {
            let b = map.boundary;
            return Err(self.err(
                path,
                format!(
                    "[{}, {}] puts the body (radius {radius}) outside the boundary x [{}, {}], y [{}, {}]",
                    q.x, q.y, b.min[0], b.max[0], b.min[1], b.max[1]
                ),
            ));
        }
        for (k, o) in map.obstacles().iter().enumerate() {
            let d = o.signed_distance(q);
            if d < radius {
                let label = o
                    .name
                    .as_ref()
                    .map(|n| format!("obstacles[{k}] `{n}`"))
                    .unwrap_or(format!("obstacles[{k}]"));
                return Err(self.err(
                    path,
                    format!(
                        "[{}, {}] overlaps {label} (distance {d:.3} m < radius {radius})",
                        q.x, q.y
                    ),
                ));
            }
        }
        Ok(())
    }
}
