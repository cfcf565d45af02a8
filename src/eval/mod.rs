//! Evaluation: random interactive configurations ([`mod@sample`]), batch runs of many seeds
//! and agent mixes in parallel ([`evaluate`]), per-agent metrics ([`metrics`]) and their
//! summaries ([`summary`]).
//!
//! `evaluate` streams one JSON line per finished episode to `DIR/episodes.jsonl` and
//! skips the episodes already there, so a killed run resumes where it stopped.

pub mod fit;
pub mod metrics;
pub mod recorded;
pub mod sample;
pub mod summary;

use std::collections::BTreeSet;
use std::fs::{File, OpenOptions};
use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

pub use metrics::{AgentResult, MetricSettings, Track};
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

/// Loads the scene with `--steps` applied.
fn load(opts: &EvalOptions) -> Result<Scene, SceneError> {
    let mut scene = match &opts.registry {
        Some(r) => Scene::load_with(&opts.scene, r)?,
        None => Scene::load(&opts.scene)?,
    };
    if let Some(n) = opts.steps {
        scene.set_max_steps(n)?;
    }
    Ok(scene)
}

/// FNV-1a, 64 bit: a stable fingerprint of the inputs (not for security).
fn fnv(parts: &[&str]) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for p in parts {
        for b in p.bytes().chain([0u8]) {
            h ^= b as u64;
            h = h.wrapping_mul(0x0100_0000_01b3);
        }
    }
    format!("{h:016x}")
}

/// The layout of an episode record: changed whenever a record gains or changes a field,
/// so that resuming never mixes lines that lack it (2: `impact_speed`; 3: `ade`, `fde`).
const RECORD_FORMAT: &str = "3";

fn fingerprint(
    scene: &Scene,
    opts: &EvalOptions,
    recording: Option<&recorded::Replayed>,
) -> Result<String, SceneError> {
    let yaml = scene.file.to_yaml()?;
    let mut profiles: BTreeSet<String> = opts.mixes.iter().flatten().cloned().collect();
    profiles.extend(scene.file.agents.iter().filter_map(|a| a.profile.clone()));
    let mut texts = Vec::new();
    for p in &profiles {
        // Unknown profiles are reported by the sampling check.
        texts.push(scene.profile(p).map(|(_, t, _)| t).unwrap_or_default());
    }
    let agents = format!("{:?}", opts.agents);
    let solo = opts.solo.to_string();
    let m = format!("{:?}", opts.metrics);
    let mut parts = vec![
        env!("CARGO_PKG_VERSION"),
        RECORD_FORMAT,
        &yaml,
        &agents,
        &solo,
        &m,
    ];
    parts.extend(profiles.iter().map(String::as_str));
    parts.extend(texts.iter().map(String::as_str));
    if let Some(r) = recording {
        parts.push(&r.text);
    }
    Ok(fnv(&parts))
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
    Ok(sim.metrics()[0]
        .reached_step
        .filter(|_| sim.metrics()[0].collided_step.is_none())
        .map(|k| k as f64 * s.settings.dt))
}

/// Reads the records of `path`; a last line cut short by a killed run is dropped from
/// the file.
fn read_records(path: &Path) -> Result<Vec<EpisodeRecord>, EvalError> {
    let f = match File::open(path) {
        Ok(f) => f,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Vec::new()),
        Err(e) => return Err(io(path)(e)),
    };
    let mut records = Vec::new();
    let mut whole = 0u64;
    let mut reader = BufReader::new(f);
    let mut line = String::new();
    let mut n = 0;
    loop {
        line.clear();
        let len = reader.read_line(&mut line).map_err(io(path))?;
        if len == 0 {
            break;
        }
        n += 1;
        if !line.ends_with('\n') {
            tracing::warn!("{}:{n}: dropping an unfinished last line", path.display());
            break;
        }
        whole += len as u64;
        if line.trim().is_empty() {
            continue;
        }
        let r: EpisodeRecord = serde_json::from_str(&line).map_err(|e| EvalError::BadRecords {
            path: path.to_path_buf(),
            line: n,
            message: format!("not an episode record: {e}"),
        })?;
        records.push(r);
    }
    let f = OpenOptions::new()
        .write(true)
        .open(path)
        .map_err(io(path))?;
    if f.metadata().map_err(io(path))?.len() != whole {
        f.set_len(whole).map_err(io(path))?;
    }
    Ok(records)
}

/// `records` with only the first record of each (variant, seed): a record met twice (a
/// copied line, two runs that once wrote into one folder) would count twice. Warns
/// with the line numbers of those dropped.
fn dedup(path: &Path, records: Vec<EpisodeRecord>) -> Vec<EpisodeRecord> {
    let mut seen = BTreeSet::new();
    let mut kept = Vec::with_capacity(records.len());
    for (k, r) in records.into_iter().enumerate() {
        if seen.insert((r.variant.clone(), r.seed)) {
            kept.push(r);
        } else {
            tracing::warn!(
                "{}: record {}: episode `{}` seed {} is already recorded above; this copy is not counted",
                path.display(),
                k + 1,
                r.variant,
                r.seed
            );
        }
    }
    kept
}

/// `ipgsim eval`: runs every variant on every seed (in parallel; episodes already in
/// `DIR/episodes.jsonl` are skipped), then writes `summary.md`, `summary.csv` and
/// `summary.svg` for exactly these variants and seeds.
pub fn evaluate(opts: &EvalOptions) -> Result<EvalReport, EvalError> {
    let scene = load(opts)?;
    let specs = variants(opts);
    let replayed = recorded::Replayed::of(&scene, opts)?;
    for spec in &specs {
        match &replayed {
            Some(r) => r.check(&scene, spec, opts.agents)?,
            None => sample::check(&scene, spec)?,
        }
    }
    let fp = fingerprint(&scene, opts, replayed.as_ref())?;
    std::fs::create_dir_all(&opts.out).map_err(io(&opts.out))?;
    // One evaluation per folder at a time. An advisory lock, so a killed run leaves no
    // stale lock behind (the system releases it with the process).
    let lock_path = opts.out.join(".eval.lock");
    let lock = OpenOptions::new()
        .create(true)
        .truncate(false)
        .write(true)
        .open(&lock_path)
        .map_err(io(&lock_path))?;
    match lock.try_lock() {
        Ok(()) => {}
        Err(std::fs::TryLockError::WouldBlock) => {
            return Err(EvalError::Busy {
                dir: opts.out.clone(),
            });
        }
        Err(std::fs::TryLockError::Error(e)) => return Err(io(&lock_path)(e)),
    }
    let path = opts.out.join("episodes.jsonl");
    let old = dedup(&path, read_records(&path)?);
    if let Some((k, r)) = old.iter().enumerate().find(|(_, r)| r.fingerprint != fp) {
        return Err(EvalError::BadRecords {
            path: path.clone(),
            line: k + 1,
            message: format!(
                "episode `{}` seed {} comes from another evaluation (a different scene, profile, \
                 --agents, --steps or ipgsim version); use another --out or delete the file",
                r.variant, r.seed
            ),
        });
    }
    let done: BTreeSet<(String, u64)> = old.iter().map(|r| (r.variant.clone(), r.seed)).collect();
    let jobs: Vec<(usize, u64)> = (0..specs.len())
        .flat_map(|v| opts.seeds.clone().map(move |s| (v, s)))
        .filter(|(v, s)| !done.contains(&(specs[*v].label(), *s)))
        .collect();
    let resumed = specs.len() * opts.seeds.clone().count() - jobs.len();

    let file = OpenOptions::new()
        .create(true)
        .append(true)
        .open(&path)
        .map_err(io(&path))?;
    let total = jobs.len();
    let tell = |done: usize| {
        if let Some(p) = &opts.progress {
            (p.0)(Progress { done, total });
        }
    };
    tell(0);
    let sink = Mutex::new((file, Vec::<EpisodeRecord>::new()));
    let results: Vec<Result<(), EvalError>> = jobs
        .par_iter()
        .map(|&(v, seed)| {
            let r = match &replayed {
                Some(rec) => {
                    rec.run_episode(&scene, &specs[v], seed, opts.solo, &opts.metrics, &fp)?
                }
                None => run_episode(&scene, &specs[v], seed, opts.solo, &opts.metrics, &fp)?,
            };
            let mut line = serde_json::to_string(&r).expect("records serialise");
            line.push('\n');
            let mut guard = sink.lock().unwrap_or_else(|p| p.into_inner());
            // One write per line: a killed run leaves at most one cut line behind.
            guard.0.write_all(line.as_bytes()).map_err(io(&path))?;
            guard.0.flush().map_err(io(&path))?;
            guard.1.push(r);
            let done = guard.1.len();
            drop(guard);
            tell(done);
            Ok(())
        })
        .collect();
    let (file, new) = sink.into_inner().unwrap_or_else(|p| p.into_inner());
    file.sync_all().map_err(io(&path))?;
    let ran = new.len();
    results.into_iter().collect::<Result<Vec<()>, _>>()?;

    let wanted: BTreeSet<(String, u64)> = specs
        .iter()
        .flat_map(|s| opts.seeds.clone().map(move |seed| (s.label(), seed)))
        .collect();
    let mut records: Vec<EpisodeRecord> = old
        .into_iter()
        .chain(new)
        .filter(|r| wanted.contains(&(r.variant.clone(), r.seed)))
        .collect();
    let order: Vec<String> = specs.iter().map(SampleSpec::label).collect();
    records.sort_by_key(|r| (order.iter().position(|l| *l == r.variant), r.seed));
    let rows = summary::summarise(&order, &records);
    let markdown = summary::markdown(&scene, opts, &rows, &records);
    let files = [
        ("summary.md", markdown.clone()),
        ("summary.csv", summary::csv(&rows)),
        ("summary.svg", summary::svg(&scene.name, &rows)),
    ];
    for (name, text) in files {
        let p = opts.out.join(name);
        crate::fsio::write_atomic(&p, text.as_bytes()).map_err(io(&p))?;
    }
    Ok(EvalReport {
        ran,
        resumed,
        summary: rows,
        markdown,
        records,
    })
}
