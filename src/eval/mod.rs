//! Evaluation: random interactive configurations ([`mod@sample`]), batch runs of many seeds
//! and agent mixes in parallel ([`evaluate`]), per-agent metrics ([`metrics`]) and their
//! summaries ([`summary`]).
//!
//! `evaluate` streams one JSON line per finished episode to `DIR/episodes.jsonl` and
//! skips the episodes already there, so a killed run resumes where it stopped.

mod evaluation;
pub mod fit;
pub mod metrics;
pub mod recorded;
mod records;
pub mod sample;
pub mod summary;

use std::path::{Path, PathBuf};
use std::sync::Mutex;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

pub use evaluation::{EvalBundle, Evaluation};
pub use metrics::{AgentResult, MetricSettings, Track};
pub use records::RecordsFolder;
pub use sample::{SampleSpec, sample};

use crate::registry::Registry;
use crate::scene::{Scene, SceneError, SceneFile};
use crate::sim::{EndReason, Outcome};

/// An episode's class: `success` when every agent reached its goal, `collision` when any
/// agent collided, `timeout` otherwise.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EpisodeOutcome {
    /// Every agent reached its goal.
    Success,
    /// Some agent collided.
    Collision,
    /// No collision, but some agent did not reach its goal (e.g. the step limit came first).
    Timeout,
}

impl EpisodeOutcome {
    /// The class of an episode whose agents ended as `agents`.
    pub fn of(agents: &[AgentResult]) -> Self {
        if agents.iter().any(|a| a.outcome == Outcome::Collided) {
            EpisodeOutcome::Collision
        } else if agents.iter().all(|a| a.outcome == Outcome::Reached) {
            EpisodeOutcome::Success
        } else {
            EpisodeOutcome::Timeout
        }
    }
}

/// One line of `episodes.jsonl`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EpisodeRecord {
    /// The variant: mix and ablations, e.g. `ipg -conservative` (see [`SampleSpec::label`]).
    pub variant: String,
    /// The sampling seed (the scene's agents and goals are drawn from it).
    pub seed: u64,
    /// Identifies the evaluation (scene, profiles, agent count, steps, version): episodes
    /// of another evaluation are never mixed in.
    pub fingerprint: String,
    /// The scene's name.
    pub scene: String,
    /// Steps simulated.
    pub steps: u64,
    /// Why the episode ended.
    pub end_reason: EndReason,
    /// The episode's class.
    pub outcome: EpisodeOutcome,
    /// Per-agent results, in agent order.
    pub agents: Vec<AgentResult>,
}

/// Options of [`evaluate`] (`ipgsim eval`). `Default` gives the built-in demo scene, no
/// mix (the scene's own agents), seed 0 only, output `out/eval`, `solo` on, no progress.
#[derive(Debug, Clone)]
pub struct EvalOptions {
    /// A scene file or built-in scene name; it must have at least two zones.
    pub scene: String,
    /// Agent mixes compared (one variant each); an empty mix keeps the scene's agents.
    pub mixes: Vec<Vec<String>>,
    /// Agents sampled per episode. Default: as many as the scene has.
    pub agents: Option<usize>,
    /// Seeds run: `first..end` (end excluded).
    pub seeds: std::ops::Range<u64>,
    /// Output folder.
    pub out: PathBuf,
    /// Each entry adds one variant per mix with that strategy switched off (`a+b`: both).
    pub ablate: Vec<String>,
    /// Replaces the scene's `max_steps`.
    pub steps: Option<u64>,
    /// Also run each agent alone for the `extra_time` metric. Default true.
    pub solo: bool,
    /// How the metrics are computed (thresholds).
    pub metrics: MetricSettings,
    /// The planner types the scene is read with; `None`: the linked types and the plugins
    /// of `IPGSIM_PLUGIN_PATH`.
    pub registry: Option<Registry>,
    /// Told after every finished episode (e.g. to draw a progress bar).
    pub progress: Option<ProgressObserver>,
    /// A recording to replay instead of sampling configurations (overrides the scene's
    /// `recording:`): each variant's agents start as recorded, head for the recorded
    /// last positions, and are scored by ADE/FDE too. Default: none.
    pub recording: Option<PathBuf>,
}

impl Default for EvalOptions {
    fn default() -> Self {
        Self {
            scene: crate::builtin::DEFAULT_SCENARIO.to_string(),
            mixes: Vec::new(),
            agents: None,
            seeds: 0..1,
            out: PathBuf::from("out/eval"),
            ablate: Vec::new(),
            steps: None,
            solo: true,
            metrics: MetricSettings::default(),
            registry: None,
            progress: None,
            recording: None,
        }
    }
}

/// How far an evaluation has come: episodes finished now and to run in all (those
/// resumed from `episodes.jsonl` are in neither).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Progress {
    /// Episodes finished so far in this call.
    pub done: usize,
    /// Episodes this call runs.
    pub total: usize,
}

/// A callback told of an evaluation's [`Progress`] (called from worker threads, once per
/// finished episode and once before the first).
#[derive(Clone)]
pub struct ProgressObserver(pub std::sync::Arc<dyn Fn(Progress) + Send + Sync>);

impl std::fmt::Debug for ProgressObserver {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("ProgressObserver")
    }
}

impl ProgressObserver {
    /// Wraps a callback.
    pub fn new(f: impl Fn(Progress) + Send + Sync + 'static) -> Self {
        Self(std::sync::Arc::new(f))
    }
}

/// A failed evaluation.
#[derive(Debug, thiserror::Error)]
pub enum EvalError {
    /// Bad scene, profile, mix or strategy.
    #[error("{0}")]
    BadInput(#[from] SceneError),
    /// The recording to replay is unusable.
    #[error("{0}")]
    Recording(#[from] crate::recording::RecordingError),
    /// `episodes.jsonl` holds something else.
    #[error("{path}:{line}: {message}")]
    BadRecords {
        /// The records file.
        path: PathBuf,
        /// The offending line (1-based).
        line: usize,
        /// What is wrong with it.
        message: String,
    },
    /// An evaluation sent to another process cannot be run there.
    #[error("{message}")]
    Bundle {
        /// What does not match.
        message: String,
    },
    /// Another evaluation is writing into the same folder.
    #[error(
        "{}: another `ipgsim eval` is writing into this folder; wait for it to finish or use another --out",
        dir.display()
    )]
    Busy {
        /// The output folder.
        dir: PathBuf,
    },
    #[error("{path}: {source}")]
    /// Reading or writing a file failed.
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> EvalError + '_ {
    move |source| EvalError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// What [`evaluate`] did.
#[derive(Debug, Clone)]
pub struct EvalReport {
    /// Episodes run now.
    pub ran: usize,
    /// Episodes found in `episodes.jsonl` and not run again.
    pub resumed: usize,
    /// The summary rows, one per variant (as in `summary.csv`).
    pub summary: Vec<summary::VariantSummary>,
    /// `summary.md`'s text.
    pub markdown: String,
    /// The records of exactly these variants and seeds, in summary order.
    pub records: Vec<EpisodeRecord>,
}

/// The variants of an evaluation: every mix, then every mix with each ablation.
pub fn variants(opts: &EvalOptions) -> Vec<SampleSpec> {
    let mixes: Vec<Vec<String>> = if opts.mixes.is_empty() {
        vec![Vec::new()]
    } else {
        opts.mixes.clone()
    };
    let mut out = Vec::new();
    for mix in &mixes {
        for ablate in std::iter::once(None).chain(opts.ablate.iter().map(Some)) {
            out.push(SampleSpec {
                mix: mix.clone(),
                agents: opts.agents,
                // `a+b` switches several strategies off in one variant.
                ablate: ablate
                    .into_iter()
                    .flat_map(|a| a.split('+').map(|s| s.trim().to_string()))
                    .collect(),
            });
        }
    }
    out
}

/// The concrete scene of episode `seed` of variant `spec` (what [`run_episode`] runs; its
/// `source` is `SOURCE#seedN`, as there): simulating it again gives the same episode.
pub fn episode_scene(scene: &Scene, spec: &SampleSpec, seed: u64) -> Result<Scene, SceneError> {
    let file = sample(scene, spec, seed)?;
    scene.variant(&file, &format!("{}#seed{seed}", scene.source))
}

/// Runs one sampled episode (and, with `solo`, each of its agents alone).
pub fn run_episode(
    scene: &Scene,
    spec: &SampleSpec,
    seed: u64,
    solo: bool,
    settings: &MetricSettings,
    fingerprint: &str,
) -> Result<EpisodeRecord, SceneError> {
    let file = sample(scene, spec, seed)?;
    let concrete = scene.variant(&file, &format!("{}#seed{seed}", scene.source))?;
    let run = EpisodeRun {
        scene: &scene.name,
        variant: spec.label(),
        seed,
        solo,
        settings,
        fingerprint,
    };
    Ok(run.simulate(&concrete)?.0)
}

/// What an episode's record says besides its simulation.
pub(super) struct EpisodeRun<'a> {
    /// The evaluated scene's name.
    pub scene: &'a str,
    /// The variant's label.
    pub variant: String,
    /// The episode's seed.
    pub seed: u64,
    /// Also run each agent alone (`extra_time`).
    pub solo: bool,
    /// Metric thresholds.
    pub settings: &'a MetricSettings,
    /// The evaluation's fingerprint.
    pub fingerprint: &'a str,
}

impl EpisodeRun<'_> {
    /// Simulates `concrete` (and, with `solo`, each of its agents alone): the episode's
    /// record and every agent's positions.
    pub(super) fn simulate(self, concrete: &Scene) -> Result<(EpisodeRecord, Track), SceneError> {
        let mut sim = concrete.simulation()?;
        let mut track = Track::default();
        track.record(&sim);
        sim.run(|s| track.record(s));
        let n = concrete.file.agents.len();
        let time_alone: Vec<Option<f64>> = if self.solo {
            (0..n)
                .map(|i| time_alone(concrete, &concrete.file, i))
                .collect::<Result<_, _>>()?
        } else {
            vec![None; n]
        };
        let agents = metrics::agent_results(concrete, &sim, &track, &time_alone, self.settings);
        let record = EpisodeRecord {
            variant: self.variant,
            seed: self.seed,
            fingerprint: self.fingerprint.to_string(),
            scene: self.scene.to_string(),
            steps: sim.world().step,
            end_reason: sim.end_reason().unwrap_or(EndReason::MaxSteps),
            outcome: EpisodeOutcome::of(&agents),
            agents,
        };
        Ok((record, track))
    }
}

/// Agent `i` of `file` alone in the scene: its time to goal (s), if it gets there.
pub(super) fn time_alone(
    scene: &Scene,
    file: &SceneFile,
    i: usize,
) -> Result<Option<f64>, SceneError> {
    let mut alone = file.clone();
    alone.agents = vec![file.agents[i].clone()];
    let s = scene.variant(&alone, &format!("{}#alone{i}", scene.source))?;
    let mut sim = s.simulation()?;
    sim.run(|_| {});
    let entered = s.agents[0].spec.enter_step;
    Ok(sim.metrics()[0]
        .reached_step
        .filter(|_| sim.metrics()[0].collided_step.is_none())
        .map(|k| k.saturating_sub(entered) as f64 * s.settings.dt))
}

/// `ipgsim eval`: runs every variant on every seed (in parallel; episodes already in
/// `DIR/episodes.jsonl` are skipped), then writes `summary.md`, `summary.csv` and
/// `summary.svg` for exactly these variants and seeds.
pub fn evaluate(opts: &EvalOptions) -> Result<EvalReport, EvalError> {
    let eval = Evaluation::prepare(opts)?;
    let folder = RecordsFolder::open(&opts.out, &eval.fingerprint)?;
    let jobs = folder.pending(&eval);
    let total = jobs.len();
    let tell = |done: usize| {
        if let Some(p) = &opts.progress {
            (p.0)(Progress { done, total });
        }
    };
    tell(0);
    let sink = Mutex::new(folder);
    let results: Vec<Result<(), EvalError>> = jobs
        .par_iter()
        .map(|&(v, seed)| {
            let r = eval.run(v, seed)?;
            let mut folder = sink.lock().unwrap_or_else(|p| p.into_inner());
            folder.append(r)?;
            let done = folder.appended();
            drop(folder);
            tell(done);
            Ok(())
        })
        .collect();
    let folder = sink.into_inner().unwrap_or_else(|p| p.into_inner());
    if let Some(e) = results.into_iter().find_map(Result::err) {
        // What was recorded stays: a run started again resumes after it.
        drop(folder);
        return Err(e);
    }
    folder.finish(&eval)
}
