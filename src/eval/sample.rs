//! Random interactive configurations (paper, "High Interactive configurations
//! generation"): starts and goals drawn in a scene's zones, each agent's goal in another
//! zone than its start, so that paths cross and agents must interact.

use std::path::Path;
use std::sync::Arc;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::geometry::{Aabb, Shape, Vec2};
use crate::map::{Map, Obstacle};
use crate::planner::PlannerConfig;
use crate::route::{plan_route, route_keeping};
use crate::scene::{
    AgentEntry, GoalEntry, LimitsPatch, Profile, Scene, SceneError, SceneFile, StartEntry,
};
use crate::sim::OnGoal;
use crate::spatial::Buckets;

/// Clearance kept from walls and obstacles by sampled starts and goals (m).
pub const WALL_MARGIN: f64 = 0.05;
/// Gap kept between the bodies of any two sampled starts or goals (m).
pub const AGENT_GAP: f64 = 0.3;
/// Positions tried per start or goal before the configuration is drawn anew.
pub const MAX_TRIES: usize = 200;
/// Whole configurations drawn before sampling gives up.
pub const MAX_CONFIGURATIONS: usize = 100;

/// What to sample from a scene.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SampleSpec {
    /// Agent profiles (names in `agents/`, or paths) given to the sampled agents in order,
    /// cycling. Empty: the scene's own agents are the templates, cycling.
    pub mix: Vec<String>,
    /// How many agents to sample. Default: as many as the scene has.
    pub agents: Option<usize>,
    /// Strategies switched off in every planner that has them (see
    /// the registry's [`crate::registry::Registry::strategies`]).
    pub ablate: Vec<String>,
}

impl SampleSpec {
    /// A short label: the mix (or `scene`) and the ablations, e.g. `ipg,blind -conservative`.
    pub fn label(&self) -> String {
        let mut s = if self.mix.is_empty() {
            "scene".to_string()
        } else {
            self.mix.join(",")
        };
        for a in &self.ablate {
            s += &format!(" -{a}");
        }
        s
    }
}

fn bad(scene: &Scene, path: &str, message: String) -> SceneError {
    SceneError::unlocated(&scene.source, path, message)
}

/// The random number stream of sample `seed` (independent of the episode's own streams,
/// which derive from the seed through [`crate::scene::agent_seed`]).
fn stream(seed: u64) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(seed ^ 0x5EED_5A3F_1E00_0000)
}

/// Checks a spec against a scene without sampling: zones, agent count, profiles, strategies.
pub fn check(scene: &Scene, spec: &SampleSpec) -> Result<(), SceneError> {
    sample(scene, spec, 0).map(|_| ())
}

/// A concrete scene: `scene` with its agents replaced by `spec.agents` sampled agents, all
/// randomness fixed by `seed` (which also becomes the scene's seed).
pub fn sample(scene: &Scene, spec: &SampleSpec, seed: u64) -> Result<SceneFile, SceneError> {
    let zones: Vec<(&String, &Aabb)> = scene.zones.iter().collect();
    if zones.len() < 2 {
        return Err(bad(
            scene,
            "zones",
            format!(
                "sampling needs at least two zones (each start and goal lie in different zones); the scene has {}",
                zones.len()
            ),
        ));
    }
    let n = spec.agents.unwrap_or(scene.file.agents.len());
    if n == 0 {
        return Err(bad(scene, "--agents", "must be at least 1".into()));
    }
    let known = scene.registry.strategies();
    for s in &spec.ablate {
        if !known.contains(&s.as_str()) {
            return Err(bad(
                scene,
                "--ablate",
                format!("unknown strategy `{s}`; allowed: {}", known.join(", ")),
            ));
        }
    }
    let templates: Vec<AgentEntry> = if spec.mix.is_empty() {
        scene.file.agents.clone()
    } else {
        spec.mix
            .iter()
            .map(|p| AgentEntry {
                name: None,
                // A path on the command line is relative to the working directory.
                profile: Some(absolute_profile(p)),
                planner: None,
                radius: None,
                dynamics: None,
                limits: None,
                perception: None,
                start: StartEntry {
                    position: [0.0, 0.0],
                    heading: None,
                    speed: None,
                    velocity: None,
                    time: None,
                },
                goal: GoalEntry {
                    position: [0.0, 0.0],
                    heading: None,
                    tolerance: None,
                    heading_tolerance: None,
                },
            })
            .collect()
    };

    // Each template's profile, found and checked once (not per agent and draw).
    let profiles = templates
        .iter()
        .enumerate()
        .map(|(j, t)| match &t.profile {
            None => Ok(None),
            Some(name) if spec.mix.is_empty() => template_profile(scene, name)
                .map(Some)
                .map_err(|err| bad(scene, &format!("agents[{j}].profile"), err.to_string())),
            Some(name) => template_profile(scene, name)
                .map(Some)
                .map_err(|err| mix_profile_error(scene, &spec.mix[j], err)),
        })
        .collect::<Result<Vec<_>, SceneError>>()?;

    let mut rng = stream(seed);
    let mut failure = None;
    let mut agents = None;
    let mut blocked = None;
    for _ in 0..MAX_CONFIGURATIONS {
        match configuration(spec, &templates, &profiles, scene, &zones, n, &mut rng) {
            Ok((a, radii)) => match parked_blocker(scene, &a, &radii) {
                Some(pair) => blocked = Some(pair),
                None => {
                    agents = Some(a);
                    break;
                }
            },
            Err(f) => failure = Some(f),
        }
    }
    let Some(agents) = agents else {
        if let Some((k, j)) = blocked.filter(|_| failure.is_none()) {
            return Err(bad(
                scene,
                "on_goal",
                format!(
                    "in all {MAX_CONFIGURATIONS} configurations drawn some agent cannot reach its goal \
                     while the others stand on theirs (last: agent {j}'s goal blocks agent {k}); \
                     with `on_goal: stay` arrived agents are obstacles: use `on_goal: remove` or \
                     wider zones"
                ),
            ));
        }
        let (k, what, zone, r) = failure.expect("at least one attempt");
        return Err(bad(
            scene,
            &format!("zones.{zone}"),
            format!(
                "no room for the {what} of sampled agent {k} (radius {r:.3} m) in {MAX_CONFIGURATIONS} \
                 configurations: the zones are too small or too crowded for {n} agents"
            ),
        ));
    };

    let mut file = scene.file.clone();
    file.name = format!("{}_seed{seed}", scene.file.name);
    file.description = Some(format!(
        "{} agents sampled from {} ({}) with seed {seed}",
        n,
        scene.source,
        spec.label()
    ));
    file.seed = seed;
    file.agents = agents;
    Ok(file)
}

/// `ipgsim sample`'s output: the scene YAML of sample `seed` of `scene` (named `name` on
/// the command line), headed by a comment with the command that makes it, and checked
/// like any scene file before it is handed out.
pub fn sampled_yaml(
    scene: &Scene,
    name: &str,
    spec: &SampleSpec,
    seed: u64,
) -> Result<String, SceneError> {
    let file = sample(scene, spec, seed)?;
    scene.variant(&file, &format!("{}#seed{seed}", scene.source))?;
    let mut command = format!("ipgsim sample {name} --seed {seed}");
    if !spec.mix.is_empty() {
        command += &format!(" --mix {}", spec.mix.join(","));
    }
    if let Some(n) = spec.agents {
        command += &format!(" --agents {n}");
    }
    for a in &spec.ablate {
        command += &format!(" --ablate {a}");
    }
    Ok(format!(
        "# Sampled by ipgsim {}: {command}\n{}",
        env!("CARGO_PKG_VERSION"),
        file.to_yaml()?
    ))
}

/// Where a configuration did not fit: (agent, `start` or `goal`, zone, radius).
type NoRoom = (usize, &'static str, String, f64);

/// A template's profile and, for one read from a file, that file's absolute path (so the
/// sampled scene finds the same profile wherever it is written; a name would be looked up
/// beside the new file).
type TemplateProfile = (Profile, Option<String>);

fn template_profile(scene: &Scene, name: &str) -> Result<TemplateProfile, SceneError> {
    let (profile, _, file) = scene.profile(name)?;
    // A profile pinned in memory (a scene shipped to a worker) names its file by the
    // absolute path it had where it was read; the file need not exist here.
    let path = file
        .and_then(|f| {
            std::fs::canonicalize(&f)
                .ok()
                .or(f.is_absolute().then_some(f))
        })
        .map(|p| p.display().to_string());
    Ok((profile, path))
}

/// One draw of all agents; `Err(..)` when a start or goal found no room.
fn configuration(
    spec: &SampleSpec,
    templates: &[AgentEntry],
    profiles: &[Option<TemplateProfile>],
    scene: &Scene,
    zones: &[(&String, &Aabb)],
    n: usize,
    rng: &mut ChaCha8Rng,
) -> Result<(Vec<AgentEntry>, Vec<f64>), NoRoom> {
    // Start zones go round a shuffled list of the zones, so agents come from as many
    // sides as possible (two agents in a hallway always meet head-on).
    let mut order: Vec<usize> = Vec::new();
    // Bodies placed so far (starts and goals), by position; the largest radius among
    // them bounds how far a clash can reach.
    let mut placed: Placed = (Buckets::new(1.0), 0.0);
    let mut agents = Vec::with_capacity(n);
    let mut radii = Vec::with_capacity(n);
    for k in 0..n {
        let template = &templates[k % templates.len()];
        let mut e = template.clone();
        // The scene's own names while they are unique, else numbered.
        e.name = Some(match (&template.name, k < templates.len()) {
            (Some(name), true) => name.clone(),
            (Some(name), false) => format!("{name}_{k}"),
            (None, _) => format!(
                "{}{k}",
                template
                    .profile
                    .as_deref()
                    .map_or("agent".into(), profile_stem)
            ),
        });

        // Body parameters: the template's own values win over the profile's ranges.
        let mut planner: Option<Arc<dyn PlannerConfig>> = e.planner.clone();
        let mut r = e.radius.unwrap_or(0.35);
        if let Some((profile, file)) = &profiles[k % templates.len()] {
            if let Some(path) = file {
                e.profile = Some(path.clone());
            }
            let mut radius = e.radius;
            let mut limits = e.limits.unwrap_or_default();
            for (field, range) in profile.randomize.fields() {
                let Some([lo, hi]) = range else { continue };
                let v = lo + (hi - lo) * rng.random::<f64>();
                let slot = match field {
                    "radius" => &mut radius,
                    "v_max" => &mut limits.v_max,
                    "a_max" => &mut limits.a_max,
                    _ => &mut limits.w_max,
                };
                if slot.is_none() {
                    *slot = Some(v);
                }
            }
            if limits != LimitsPatch::default() {
                e.limits = Some(limits);
            }
            e.radius = radius;
            r = radius.unwrap_or(profile.radius);
            planner = planner.or(Some(profile.planner.clone()));
        }
        for s in &spec.ablate {
            if let Some(p) = planner.as_ref().and_then(|p| p.without_strategy(s)) {
                planner = Some(p.clone());
                e.planner = Some(p);
            }
        }

        if order.is_empty() {
            order = (0..zones.len()).collect();
            for i in (1..order.len()).rev() {
                order.swap(i, rng.random_range(0..=i));
            }
        }
        let zs = order.remove(0);
        let mut zg = rng.random_range(0..zones.len() - 1);
        if zg >= zs {
            zg += 1;
        }
        let Some(start) = place(scene, rng, zones[zs], r, &placed) else {
            return Err((k, "start", zones[zs].0.clone(), r));
        };
        placed.0.insert(start, r);
        placed.1 = placed.1.max(r);
        let Some(goal) = place(scene, rng, zones[zg], r, &placed) else {
            return Err((k, "goal", zones[zg].0.clone(), r));
        };
        placed.0.insert(goal, r);
        e.start = StartEntry {
            position: [start.x, start.y],
            heading: None,
            speed: None,
            velocity: None,
            // A template entering later still does.
            time: e.start.time,
        };
        e.goal = GoalEntry {
            position: [goal.x, goal.y],
            heading: None,
            ..template.goal
        };
        agents.push(e);
        radii.push(r);
    }
    Ok((agents, radii))
}

/// Under `on_goal: stay` (`radii` the agents' radii, m) an arrived agent is an obstacle
/// for good, so a goal that stands in the only way of another agent (in a lane one body
/// wide) makes the configuration unsolvable whenever its owner arrives first. Each agent
/// must be able to reach its goal with every other agent standing on its own: the first
/// `(agent, an agent whose goal is in its way)` that cannot, or `None`. Goals are put on
/// the map only as a route comes near them (then the route is sought again), so the
/// common case costs one route per agent.
fn parked_blocker(scene: &Scene, agents: &[AgentEntry], radii: &[f64]) -> Option<(usize, usize)> {
    if scene.file.on_goal != OnGoal::Stay || agents.len() < 2 {
        return None;
    }
    let point = |p: [f64; 2]| Vec2::new(p[0], p[1]);
    // Every goal as the disc its agent will occupy.
    let discs: Vec<Option<Obstacle>> = agents
        .iter()
        .zip(radii)
        .map(|(e, &radius)| {
            let shape = Shape::Circle {
                center: e.goal.position,
                radius,
            };
            Obstacle::new(None, shape).ok()
        })
        .collect();
    // The goal discs indexed, to find those near a route without testing them all.
    let goal_map = Map::new(
        scene.map.boundary,
        discs.iter().flatten().cloned().collect(),
    );
    let disc_of: Vec<usize> = (0..agents.len()).filter(|&j| discs[j].is_some()).collect();
    for (k, e) in agents.iter().enumerate() {
        let (start, goal, r) = (point(e.start.position), point(e.goal.position), radii[k]);
        let mut route = vec![start];
        route.extend(plan_route(&scene.map, start, goal, r + 0.1, r));
        let mut map = (*scene.map).clone();
        let mut on_map = vec![false; agents.len()];
        on_map[k] = true;
        loop {
            // Goals the route touches that are not yet on the map, in agent order.
            let mut touched: Vec<usize> = Vec::new();
            for w in route.windows(2) {
                goal_map.obstacles_near_segment(w[0], w[1], r, |i| touched.push(disc_of[i]));
            }
            touched.sort_unstable();
            touched.dedup();
            touched.retain(|&j| {
                !on_map[j]
                    && discs[j].as_ref().is_some_and(|d| {
                        route.windows(2).any(|w| d.segment_distance(w[0], w[1]) < r)
                    })
            });
            let Some(&first) = touched.first() else {
                break;
            };
            for &j in &touched {
                on_map[j] = true;
                if let Some(d) = &discs[j] {
                    map.add_obstacle(d.clone());
                }
            }
            let Some(way) = route_keeping(&map, start, goal, r) else {
                return Some((k, first));
            };
            route.truncate(1);
            route.extend(way);
        }
    }
    None
}

/// Bodies placed so far (position, radius) and their largest radius (m).
type Placed = (Buckets<f64>, f64);

/// A uniform point in `zone` where a body of radius `r` clears walls, obstacles and the
/// bodies already placed.
fn place(
    scene: &Scene,
    rng: &mut ChaCha8Rng,
    zone: (&String, &Aabb),
    r: f64,
    placed: &Placed,
) -> Option<Vec2> {
    let z = zone.1;
    for _ in 0..MAX_TRIES {
        let p = Vec2::new(
            z.min[0] + (z.max[0] - z.min[0]) * rng.random::<f64>(),
            z.min[1] + (z.max[1] - z.min[1]) * rng.random::<f64>(),
        );
        let clear = scene.map.boundary_clearance(p) >= r + WALL_MARGIN
            && scene.map.obstacle_distance(p).0 >= r + WALL_MARGIN
            && {
                let mut apart = true;
                placed.0.near(p, r + placed.1 + AGENT_GAP, |q, rq| {
                    apart = apart && (p - q).norm() >= r + rq + AGENT_GAP;
                });
                apart
            };
        if clear {
            return Some(p);
        }
    }
    None
}

/// A `--mix` entry whose profile is not there is the command line's mistake, not the
/// scene's: say so, and say when the name is a planner type rather than a profile.
fn mix_profile_error(scene: &Scene, p: &str, e: SceneError) -> SceneError {
    if e.file != scene.source {
        // Found but unusable: the error points into the profile file.
        return e;
    }
    let is_type = scene.registry.names().iter().any(|t| t == p);
    let hint = if is_type {
        format!(
            "; `{p}` is a planner type, but --mix takes agent profiles: write one (e.g. \
             agents/{p}.yaml with `planner: {{type: {p}}}`) and name it"
        )
    } else {
        String::new()
    };
    SceneError::unlocated("--mix", "", format!("{}{hint}", e.message))
}

/// `ipg` for `agents/ipg.yaml` or `ipg`.
fn profile_stem(p: &str) -> String {
    Path::new(p)
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| p.to_string())
}

/// A profile path given on the command line is relative to the working directory: made
/// absolute here, as the scene would look it up beside itself. Names stay names (profiles
/// found in files are made absolute after lookup, in [`configuration`]).
pub(super) fn absolute_profile(p: &str) -> String {
    let looks_like_path = p.ends_with(".yaml") || p.contains('/');
    if !looks_like_path {
        return p.to_string();
    }
    std::fs::canonicalize(p)
        .map(|c| c.display().to_string())
        .unwrap_or_else(|_| p.to_string())
}
