//! An evaluation ready to run ([`Evaluation`]): the scene read and checked, its variants,
//! the recording it replays, its fingerprint; and the same as a self-contained value
//! ([`EvalBundle`]) that another process or machine turns back into an equal evaluation.
//!
//! [`super::evaluate`] is [`Evaluation::prepare`], a [`super::RecordsFolder`], one
//! [`Evaluation::run`] per pending (variant, seed), [`super::RecordsFolder::finish`]. A
//! distributed driver does the same with the runs on other machines: every episode is
//! seeded by its (variant, seed) alone, so where it runs does not change its record.

use std::collections::BTreeSet;
use std::path::PathBuf;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::{
    EpisodeRecord, EvalError, EvalOptions, MetricSettings, SampleSpec, recorded, run_episode,
    sample, variants,
};
use crate::registry::Registry;
use crate::scene::{PinnedProfiles, Scene, SceneError};

/// The layout of an episode record: changed whenever a record gains or changes a field,
/// so that resuming never mixes lines that lack it (2: `impact_speed`; 3: `ade`, `fde`).
const RECORD_FORMAT: &str = "3";

/// The layout of an [`EvalBundle`].
const BUNDLE_FORMAT: u32 = 1;

/// An evaluation whose scene, variants and recording are read and checked.
#[derive(Debug, Clone)]
pub struct Evaluation {
    /// The options it was prepared from (`scene` as given, `out` for the summary's
    /// command line).
    pub opts: EvalOptions,
    /// The scene, `--steps` applied.
    pub scene: Scene,
    /// The variants, in summary order (see [`variants`]).
    pub variants: Vec<SampleSpec>,
    /// The recording replayed instead of sampled configurations, if any.
    pub replayed: Option<recorded::Replayed>,
    /// Identifies the evaluation in every record it writes.
    pub fingerprint: String,
}

impl Evaluation {
    /// Reads the scene (and recording) of `opts` and checks every variant against it, so
    /// that a bad scene, profile, mix or recording is refused before any episode runs.
    pub fn prepare(opts: &EvalOptions) -> Result<Self, EvalError> {
        let mut scene = match &opts.registry {
            Some(r) => Scene::load_with(&opts.scene, r)?,
            None => Scene::load(&opts.scene)?,
        };
        if let Some(n) = opts.steps {
            scene.set_max_steps(n)?;
        }
        let replayed = recorded::Replayed::of(&scene, opts)?;
        Self::checked(opts.clone(), scene, replayed)
    }

    fn checked(
        opts: EvalOptions,
        scene: Scene,
        replayed: Option<recorded::Replayed>,
    ) -> Result<Self, EvalError> {
        let specs = variants(&opts);
        for spec in &specs {
            match &replayed {
                Some(r) => r.check(&scene, spec, opts.agents)?,
                None => sample::check(&scene, spec)?,
            }
        }
        let fingerprint = fingerprint(&scene, &opts, replayed.as_ref())?;
        Ok(Self {
            opts,
            scene,
            variants: specs,
            replayed,
            fingerprint,
        })
    }

    /// The variants' labels (`episodes.jsonl`'s `variant`), in summary order.
    pub fn labels(&self) -> Vec<String> {
        self.variants.iter().map(SampleSpec::label).collect()
    }

    /// Every (variant index, seed) of the evaluation, in variant then seed order.
    pub fn pairs(&self) -> Vec<(usize, u64)> {
        let seeds = self.opts.seeds.clone();
        (0..self.variants.len())
            .flat_map(|v| seeds.clone().map(move |s| (v, s)))
            .collect()
    }

    /// Runs episode `seed` of variant `variant` (and, with `solo`, each agent alone).
    pub fn run(&self, variant: usize, seed: u64) -> Result<EpisodeRecord, SceneError> {
        let spec = self.variants.get(variant).ok_or_else(|| {
            SceneError::unlocated(
                &self.scene.source,
                "variant",
                format!(
                    "variant {variant} does not exist: the evaluation has {}",
                    self.variants.len()
                ),
            )
        })?;
        let (solo, metrics, fp) = (self.opts.solo, &self.opts.metrics, &self.fingerprint);
        match &self.replayed {
            Some(rec) => rec.run_episode(&self.scene, spec, seed, solo, metrics, fp),
            None => run_episode(&self.scene, spec, seed, solo, metrics, fp),
        }
    }

    /// Runs `pairs` of (variant index, seed) in parallel (in the current rayon pool):
    /// their records in the order of `pairs`.
    pub fn run_pairs(&self, pairs: &[(usize, u64)]) -> Result<Vec<EpisodeRecord>, SceneError> {
        pairs.par_iter().map(|&(v, s)| self.run(v, s)).collect()
    }

    /// The evaluation as a self-contained value: the scene's text, the text of every
    /// profile its variants use, the recording's text, the plugin libraries' paths and
    /// the options. [`Evaluation::from_bundle`] on another machine needs only the
    /// plugins there, at the same paths.
    pub fn bundle(&self) -> Result<EvalBundle, EvalError> {
        let mut profiles = PinnedProfiles::new();
        for name in profile_names(&self.scene, &self.opts) {
            let (_, text, file) = self.scene.profile(&name)?;
            match file {
                Some(f) => {
                    // Sampled scenes name a profile file by its absolute path: pin
                    // it under that path too.
                    let abs = std::fs::canonicalize(&f).unwrap_or(f).display().to_string();
                    profiles.insert(abs.clone(), (text.clone(), abs.clone()));
                    profiles.insert(name, (text, abs));
                }
                None => {
                    let src = format!("builtin:agents/{name}");
                    profiles.insert(name, (text, src));
                }
            }
        }
        // Relative paths in the scene (its `plugins:`) must mean the same elsewhere.
        let dir = self
            .scene
            .dir
            .as_ref()
            .map(|d| std::fs::canonicalize(d).unwrap_or_else(|_| d.clone()));
        let m = &self.opts.metrics;
        Ok(EvalBundle {
            format: BUNDLE_FORMAT,
            version: env!("CARGO_PKG_VERSION").to_string(),
            scene_yaml: self.scene.file.to_yaml()?,
            source: self.scene.source.clone(),
            dir,
            profiles,
            plugins: self
                .scene
                .registry
                .libraries()
                .map(|l| l.path.clone())
                .collect(),
            recording: self
                .replayed
                .as_ref()
                .map(|r| (r.source.clone(), r.text.clone())),
            scene: self.opts.scene.clone(),
            mixes: self.opts.mixes.clone(),
            agents: self.opts.agents,
            seeds: (self.opts.seeds.start, self.opts.seeds.end),
            ablate: self.opts.ablate.clone(),
            steps: self.opts.steps,
            solo: self.opts.solo,
            metrics_bits: [
                m.stall_speed.to_bits(),
                m.deadlock_window.to_bits(),
                m.deadlock_displacement.to_bits(),
            ],
            recording_option: self.opts.recording.clone(),
            out: self.opts.out.clone(),
            fingerprint: self.fingerprint.clone(),
        })
    }

    /// The evaluation a [`EvalBundle`] describes, its plugins loaded into `registry` (the
    /// planner types of this machine). Refused when this build of ipgsim differs from
    /// the one that made it, a plugin cannot be loaded here, or the result is not the
    /// same evaluation (another fingerprint).
    pub fn from_bundle(bundle: &EvalBundle, registry: &Registry) -> Result<Self, EvalError> {
        let bad = |message: String| EvalError::Bundle { message };
        if bundle.format != BUNDLE_FORMAT || bundle.version != env!("CARGO_PKG_VERSION") {
            return Err(bad(format!(
                "made by ipgsim {} (bundle format {}); this is ipgsim {} (format {BUNDLE_FORMAT}): install the same version everywhere",
                bundle.version,
                bundle.format,
                env!("CARGO_PKG_VERSION")
            )));
        }
        let mut registry = registry.clone();
        for p in &bundle.plugins {
            registry.load_plugin(p).map_err(|e| {
                bad(format!(
                    "the plugin {} cannot be loaded here: {e} (plugins must exist at the same path on every machine)",
                    p.display()
                ))
            })?;
        }
        let mut scene = Scene::with_pinned_profiles(
            &bundle.scene_yaml,
            &bundle.source,
            bundle.dir.as_deref(),
            &registry,
            bundle.profiles.clone(),
        )?;
        let [stall, window, displacement] = bundle.metrics_bits.map(f64::from_bits);
        let opts = EvalOptions {
            scene: bundle.scene.clone(),
            mixes: bundle.mixes.clone(),
            agents: bundle.agents,
            seeds: bundle.seeds.0..bundle.seeds.1,
            out: bundle.out.clone(),
            ablate: bundle.ablate.clone(),
            steps: bundle.steps,
            solo: bundle.solo,
            metrics: MetricSettings {
                stall_speed: stall,
                deadlock_window: window,
                deadlock_displacement: displacement,
            },
            registry: Some(registry),
            progress: None,
            recording: bundle.recording_option.clone(),
        };
        if let Some(n) = opts.steps {
            scene.set_max_steps(n)?;
        }
        let replayed = match &bundle.recording {
            Some((source, text)) => Some(recorded::Replayed::from_text(
                &scene,
                text.clone(),
                source.clone(),
            )?),
            None => None,
        };
        let eval = Self::checked(opts, scene, replayed)?;
        if eval.fingerprint != bundle.fingerprint {
            return Err(bad(format!(
                "the scene read here is not the one sent (fingerprint {} here, {} sent)",
                eval.fingerprint, bundle.fingerprint
            )));
        }
        Ok(eval)
    }
}

/// An [`Evaluation`] as plain data (serde): what a distributed driver sends its workers.
/// Numbers that must survive exactly travel as text or bit patterns.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EvalBundle {
    /// The bundle's layout.
    pub format: u32,
    /// The ipgsim version that made it (workers must run the same).
    pub version: String,
    /// The scene as YAML (exact: [`crate::scene::SceneFile::to_yaml`]).
    pub scene_yaml: String,
    /// Where the scene was read from (in messages).
    pub source: String,
    /// The scene file's folder, absolute (relative `plugins:` paths resolve from it).
    pub dir: Option<PathBuf>,
    /// Every profile the scene and the mixes name: name -> (text, where it was read).
    pub profiles: PinnedProfiles,
    /// The plugin libraries' paths (canonical).
    pub plugins: Vec<PathBuf>,
    /// The recording replayed: (where it was read, its text).
    pub recording: Option<(String, String)>,
    /// [`EvalOptions::scene`] as given.
    pub scene: String,
    /// [`EvalOptions::mixes`].
    pub mixes: Vec<Vec<String>>,
    /// [`EvalOptions::agents`].
    pub agents: Option<usize>,
    /// [`EvalOptions::seeds`] as (start, end).
    pub seeds: (u64, u64),
    /// [`EvalOptions::ablate`].
    pub ablate: Vec<String>,
    /// [`EvalOptions::steps`].
    pub steps: Option<u64>,
    /// [`EvalOptions::solo`].
    pub solo: bool,
    /// [`EvalOptions::metrics`]: stall speed, deadlock window, deadlock displacement as
    /// `f64::to_bits`.
    pub metrics_bits: [u64; 3],
    /// [`EvalOptions::recording`] as given.
    pub recording_option: Option<PathBuf>,
    /// [`EvalOptions::out`].
    pub out: PathBuf,
    /// The evaluation's fingerprint; the worker's must equal it.
    pub fingerprint: String,
}

/// The profiles an evaluation's episodes may read: the mixes' and the scene agents'.
fn profile_names(scene: &Scene, opts: &EvalOptions) -> BTreeSet<String> {
    let mut names: BTreeSet<String> = opts.mixes.iter().flatten().cloned().collect();
    names.extend(scene.file.agents.iter().filter_map(|a| a.profile.clone()));
    names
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

fn fingerprint(
    scene: &Scene,
    opts: &EvalOptions,
    recording: Option<&recorded::Replayed>,
) -> Result<String, SceneError> {
    let yaml = scene.file.to_yaml()?;
    let profiles = profile_names(scene, opts);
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
