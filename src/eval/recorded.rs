//! A scene's agents set going as a recording starts them, and scored against it: the
//! scene of a recorded interaction ([`recorded_scene`]: recorded first states, goals at
//! the recorded last positions, the recording's length) and the displacement errors of
//! its simulation ([`score`]), for any planner the scene's agents use.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use super::sample::absolute_profile;
use super::{EpisodeRecord, EpisodeRun, EvalError, EvalOptions, MetricSettings, SampleSpec, Track};
use crate::agent::AgentId;
use crate::dynamics::{Control, Dynamics, State};
use crate::planner::ExternalConfig;
use crate::recording::compare::{DisplacementErrors, displacement_errors};
use crate::recording::{Format, Recording, RecordingError, Resampled, ResampledTrack};
use crate::scene::{Scene, SceneError, SceneFile};

/// Which scene agent each track of `rec` is: the agent of that name, else the agent of
/// that index; every agent is matched exactly once.
fn match_agents(scene: &Scene, rec: &Resampled, source: &str) -> Result<Vec<usize>, SceneError> {
    let names: Vec<&str> = scene.agents.iter().map(|a| a.spec.name.as_str()).collect();
    let refuse = |message: String| SceneError::unlocated(source, "agents", message);
    if rec.tracks.len() != names.len() {
        return Err(refuse(format!(
            "the recording has {} agents ({}), the scene {} ({})",
            rec.tracks.len(),
            labels(&rec.tracks),
            names.len(),
            names.join(", ")
        )));
    }
    let mut taken = vec![false; names.len()];
    let mut out = Vec::with_capacity(names.len());
    for track in &rec.tracks {
        let k = names.iter().position(|n| *n == track.agent).or_else(|| {
            track
                .agent
                .parse::<usize>()
                .ok()
                .filter(|&k| k < names.len())
        });
        let Some(k) = k else {
            return Err(refuse(format!(
                "recorded agent `{}` is no agent of the scene (by name or index): its agents are {}",
                track.agent,
                names.join(", ")
            )));
        };
        if std::mem::replace(&mut taken[k], true) {
            return Err(refuse(format!(
                "recorded agent `{}` names scene agent `{}`, which another track already is",
                track.agent, names[k]
            )));
        }
        out.push(k);
    }
    Ok(out)
}

fn labels(tracks: &[ResampledTrack]) -> String {
    let all: Vec<&str> = tracks.iter().map(|t| t.agent.as_str()).collect();
    all.join(", ")
}

/// `scene` with its agents starting where, heading where and as fast as `rec` starts
/// them, bound for their recorded last positions, running for the recording's steps (on
/// `rec`'s grid, which must be the scene's `dt`). An agent recorded from a later step on
/// enters the scene at that step (`start.time`). The result's agents are in the scene's
/// order.
pub fn recorded_scene(scene: &Scene, rec: &Resampled, source: &str) -> Result<Scene, SceneError> {
    Ok(set_going(scene, rec, source)?.0)
}

/// [`recorded_scene`], and the scene agent of each track (in the recording's order).
pub fn set_going(
    scene: &Scene,
    rec: &Resampled,
    source: &str,
) -> Result<(Scene, Vec<usize>), SceneError> {
    if (rec.dt - scene.settings.dt).abs() > 1e-12 * scene.settings.dt {
        return Err(SceneError::unlocated(
            source,
            "dt",
            format!(
                "the recording is on a grid of {} s, the scene steps {} s: resample it to the scene's dt",
                rec.dt, scene.settings.dt
            ),
        ));
    }
    let matched = match_agents(scene, rec, source)?;
    let mut file = scene.file.clone();
    for (track, &k) in rec.tracks.iter().zip(&matched) {
        let (first, last) = (track.states[0], track.states[track.states.len() - 1]);
        let entry = &mut file.agents[k];
        entry.start.position = [first.x, first.y];
        entry.start.heading = Some(first.theta);
        entry.start.speed = Some(first.v);
        entry.start.velocity = None;
        // An agent recorded from later on enters then, where it was first recorded.
        entry.start.time = (track.first_step > 0).then_some(track.first_step as f64 * rec.dt);
        entry.goal.position = [last.x, last.y];
    }
    file.max_steps = (rec.steps().saturating_sub(1)) as u64;
    let concrete = scene.variant(&file, &format!("{}#recording", scene.source))?;
    Ok((concrete, matched))
}

/// The displacement errors of `scene`'s agents set going as `rec` starts them (see
/// [`recorded_scene`]), in the recording's agent order.
pub fn score(
    scene: &Scene,
    rec: &Resampled,
    source: &str,
) -> Result<DisplacementErrors, SceneError> {
    let (concrete, matched) = set_going(scene, rec, source)?;
    Ok(displacement_errors(rec, &simulate(&concrete, &matched)?))
}

/// The positions of the scene agents `agents` at every step of a run of `scene` (step 0
/// the start), in that order: the simulated side of a comparison with a recording.
pub fn simulate(scene: &Scene, agents: &[usize]) -> Result<Vec<Vec<[f64; 2]>>, SceneError> {
    let mut sim = scene.simulation()?;
    let mut track = Track::default();
    track.record(&sim);
    sim.run(|s| track.record(s));
    Ok(agents.iter().map(|&k| track.positions(k)).collect())
}

/// `file` with the scene agents `replayed` driven by the program (`external`), for
/// [`simulate_replaying`].
pub fn replaying(file: &SceneFile, replayed: &[usize]) -> SceneFile {
    let mut file = file.clone();
    for &k in replayed {
        file.agents[k].planner = Some(Arc::new(ExternalConfig::default()));
    }
    file
}

/// [`simulate`], with the tracks `replayed[i]` (indices into `rec`) walked as recorded:
/// their scene agents (which must be `external`, see [`replaying`]) are steered each step
/// onto the recorded path within their limits, so that the others plan against the
/// recorded motion. This decouples a fit: each agent's parameters can be chosen against
/// what the others really did.
pub fn simulate_replaying(
    scene: &Scene,
    agents: &[usize],
    rec: &Resampled,
    replayed: &[usize],
) -> Result<Vec<Vec<[f64; 2]>>, SceneError> {
    let mut sim = scene.simulation()?;
    let dt = scene.settings.dt;
    let mut track = Track::default();
    track.record(&sim);
    loop {
        let step = sim.world().step as usize;
        for &i in replayed {
            let k = agents[i];
            let w = sim.world();
            let spec = &w.agents[k];
            let control = follow(spec.dynamics, &w.states[k], &rec.tracks[i], step, dt);
            // An agent that has left (arrived, removed) takes no control: nothing to do.
            let _ = sim.set_control(AgentId(k), control);
        }
        if !sim.step() {
            break;
        }
        track.record(&sim);
    }
    Ok(agents.iter().map(|&k| track.positions(k)).collect())
}

/// The control that puts an agent in `state` at step `step` back onto `track`: a
/// holonomic body moves to the next recorded position; a unicycle (whose next position
/// is already set by its heading and speed) turns and speeds up so that the step after
/// reaches the recorded position two steps on. Limits apply in the dynamics.
fn follow(
    dynamics: Dynamics,
    state: &State,
    track: &ResampledTrack,
    step: usize,
    dt: f64,
) -> Control {
    let at = |k: usize| {
        let j = k
            .saturating_sub(track.first_step)
            .min(track.states.len() - 1);
        track.states[j]
    };
    match dynamics {
        Dynamics::Holonomic => {
            let next = at(step + 1);
            Control::Velocity {
                vx: (next.x - state.x) / dt,
                vy: (next.y - state.y) / dt,
            }
        }
        Dynamics::Unicycle => {
            let (s, c) = state.theta.sin_cos();
            let (x1, y1) = (state.x + dt * state.v * c, state.y + dt * state.v * s);
            let target = at(step + 2);
            let (dx, dy) = (target.x - x1, target.y - y1);
            let d = dx.hypot(dy);
            let (heading, speed) = if d < 1e-4 {
                (target.theta, 0.0)
            } else {
                (dy.atan2(dx), d / dt)
            };
            let turn = (heading - state.theta + std::f64::consts::PI)
                .rem_euclid(std::f64::consts::TAU)
                - std::f64::consts::PI;
            Control::Unicycle {
                a: (speed - state.v) / dt,
                w: turn / dt,
            }
        }
    }
}

/// A recording an evaluation replays (`ipgsim eval` with `--recording` or a scene's
/// `recording:`): each variant's agents set going as recorded instead of sampled
/// configurations, scored by ADE/FDE besides the usual metrics.
#[derive(Debug, Clone)]
pub struct Replayed {
    /// The recording on the scene's grid.
    pub grid: Resampled,
    /// Where it was read from.
    pub source: String,
    /// Its text (part of the evaluation's fingerprint).
    pub text: String,
}

impl Replayed {
    /// The recording of an evaluation: `opts.recording`, else the scene's `recording:`
    /// (relative to the scene file); `None` when there is neither.
    pub fn of(scene: &Scene, opts: &EvalOptions) -> Result<Option<Self>, EvalError> {
        let path = match (&opts.recording, &scene.file.recording) {
            (Some(p), _) => p.clone(),
            (None, Some(p)) => scene
                .dir
                .as_ref()
                .map_or_else(|| PathBuf::from(p), |d| d.join(p)),
            (None, None) => return Ok(None),
        };
        let source = path.display().to_string();
        let text = std::fs::read_to_string(&path).map_err(|e| RecordingError::Unusable {
            file: source.clone(),
            message: format!("cannot read the recording: {e}"),
        })?;
        Self::from_text(scene, text, source).map(Some)
    }

    /// A recording from its text, as read from the file `source` (whose extension gives
    /// the format, see [`Recording::format_of`]), on `scene`'s time grid.
    pub fn from_text(scene: &Scene, text: String, source: String) -> Result<Self, EvalError> {
        let rec = match Recording::format_of(Path::new(&source)) {
            Format::Csv => Recording::parse_csv(&text, &source)?,
            Format::PedestrianText { frame_dt } => {
                Recording::parse_pedestrian(&text, &source, frame_dt)?
            }
        };
        let grid = rec.resample(scene.settings.dt)?;
        Ok(Replayed { grid, source, text })
    }

    /// Checks variant `spec` against the recording before anything runs: one agent per
    /// track, `--agents` (if given) equal to it.
    pub fn check(
        &self,
        scene: &Scene,
        spec: &SampleSpec,
        agents: Option<usize>,
    ) -> Result<(), SceneError> {
        if let Some(n) = agents.filter(|&n| n != self.grid.tracks.len()) {
            return Err(SceneError::unlocated(
                &self.source,
                "agents",
                format!(
                    "--agents {n}: an evaluation that replays a recording has its {} recorded agents",
                    self.grid.tracks.len()
                ),
            ));
        }
        let file = variant_file(scene, spec, 0)?;
        let v = scene.variant(&file, &format!("{}#recorded", scene.source))?;
        set_going(&v, &self.grid, &self.source).map(|_| ())
    }

    /// The concrete scene of episode `seed` of variant `spec` (what
    /// [`Replayed::run_episode`] runs).
    pub fn episode_scene(
        &self,
        scene: &Scene,
        spec: &SampleSpec,
        seed: u64,
    ) -> Result<Scene, SceneError> {
        Ok(self.set_going(scene, spec, seed)?.0)
    }

    /// [`Replayed::episode_scene`], and the scene agent of each track.
    fn set_going(
        &self,
        scene: &Scene,
        spec: &SampleSpec,
        seed: u64,
    ) -> Result<(Scene, Vec<usize>), SceneError> {
        let file = variant_file(scene, spec, seed)?;
        let v = scene.variant(&file, &format!("{}#seed{seed}", scene.source))?;
        set_going(&v, &self.grid, &self.source)
    }

    /// Episode `seed` of variant `spec`: the scene's agents (with the mix's profiles,
    /// cycling, and its ablations; planners seeded by `seed`) set going as recorded.
    pub fn run_episode(
        &self,
        scene: &Scene,
        spec: &SampleSpec,
        seed: u64,
        solo: bool,
        settings: &MetricSettings,
        fingerprint: &str,
    ) -> Result<EpisodeRecord, SceneError> {
        let (concrete, matched) = self.set_going(scene, spec, seed)?;
        let run = EpisodeRun {
            scene: &scene.name,
            variant: spec.label(),
            seed,
            solo,
            settings,
            fingerprint,
        };
        let (mut record, track) = run.simulate(&concrete)?;
        let paths: Vec<Vec<[f64; 2]>> = matched.iter().map(|&k| track.positions(k)).collect();
        let errors = displacement_errors(&self.grid, &paths);
        for (e, &k) in errors.agents.iter().zip(&matched) {
            record.agents[k].ade = Some(e.ade);
            record.agents[k].fde = Some(e.fde);
        }
        Ok(record)
    }
}

/// The scene's file for variant `spec` of a replayed recording: each agent keeps its
/// name, start and goal; a mix gives the agents its profiles in order, cycling (their
/// bodies and planners then come from the profile); ablations switch strategies off;
/// the scene seed is `seed`.
fn variant_file(scene: &Scene, spec: &SampleSpec, seed: u64) -> Result<SceneFile, SceneError> {
    let mut file = scene.file.clone();
    file.seed = seed;
    file.recording = None;
    for (k, e) in file.agents.iter_mut().enumerate() {
        if !spec.mix.is_empty() {
            e.profile = Some(absolute_profile(&spec.mix[k % spec.mix.len()]));
            e.planner = None;
            e.radius = None;
            e.dynamics = None;
            e.limits = None;
            e.perception = None;
        }
        if spec.ablate.is_empty() {
            continue;
        }
        let mut planner = match (&e.planner, &e.profile) {
            (Some(p), _) => Some(p.clone()),
            (None, Some(name)) => Some(scene.profile(name)?.0.planner),
            (None, None) => None,
        };
        for s in &spec.ablate {
            if let Some(p) = planner.as_ref().and_then(|p| p.without_strategy(s)) {
                planner = Some(p.clone());
                e.planner = Some(p);
            }
        }
    }
    Ok(file)
}
