//! The commands behind the `ipgsim` binary, callable from any program.

use std::path::{Path, PathBuf};

use crate::builtin;
use crate::output::{EpisodeReport, TrajectoryRecorder, render_svg, write_atomic};
use crate::planner::registered_planner_types;
use crate::plugin::PluginError;
use crate::scene::{Scene, SceneError};

/// A command failed.
#[derive(Debug, thiserror::Error)]
pub enum AppError {
    /// The user's input is unusable (exit code 2).
    #[error("{0}")]
    BadInput(#[from] SceneError),
    /// A plugin cannot be loaded (exit code 2).
    #[error("{0}")]
    Plugin(#[from] PluginError),
    /// An evaluation's records are unusable (exit code 2).
    #[error("{0}")]
    Eval(crate::eval::EvalError),
    /// Writing outputs failed (exit code 1).
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
}

impl AppError {
    /// The process exit code for this error.
    pub fn exit_code(&self) -> i32 {
        match self {
            AppError::BadInput(_) | AppError::Plugin(_) => 2,
            AppError::Eval(crate::eval::EvalError::Io { .. }) => 1,
            AppError::Eval(_) => 2,
            AppError::Io { .. } => 1,
        }
    }
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> AppError + '_ {
    move |source| AppError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// Options of `ipgsim run`.
#[derive(Debug, Clone, Default)]
pub struct RunOptions {
    /// A scene file or built-in scene name; `None` runs the built-in hallway demo.
    pub scene: Option<String>,
    /// Output folder. Default `out/<scene name>`.
    pub out: Option<PathBuf>,
    /// Replaces the scene's seed.
    pub seed: Option<u64>,
    /// Replaces the scene's `max_steps`.
    pub steps: Option<u64>,
    /// Show a progress bar (only drawn on a terminal).
    pub progress: bool,
}

/// What `run` produced.
#[derive(Debug, Clone)]
pub struct RunResult {
    pub report: EpisodeReport,
    pub out_dir: PathBuf,
}

/// Loads a scene (file or built-in name) with optional seed and step overrides.
pub fn load_scene(
    scene: Option<&str>,
    seed: Option<u64>,
    steps: Option<u64>,
) -> Result<Scene, SceneError> {
    let mut s = Scene::load(scene.unwrap_or(builtin::DEFAULT_SCENARIO))?;
    if let Some(seed) = seed {
        s.seed = seed;
        s.file.seed = seed;
    }
    if let Some(n) = steps {
        if n == 0 {
            return Err(SceneError {
                file: "--steps".into(),
                line: None,
                column: None,
                path: String::new(),
                message: "must be at least 1".into(),
            });
        }
        s.settings.max_steps = n;
        s.file.max_steps = n;
    }
    Ok(s)
}

/// `ipgsim run`: simulates one episode and writes trajectory.csv, episode.json and
/// trajectory.svg to the output folder.
pub fn run(opts: &RunOptions) -> Result<RunResult, AppError> {
    let scene = load_scene(opts.scene.as_deref(), opts.seed, opts.steps)?;
    let out_dir = opts
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("out").join(&scene.name));
    std::fs::create_dir_all(&out_dir).map_err(io(&out_dir))?;
    let mut sim = scene.simulation()?;

    let csv_path = out_dir.join("trajectory.csv");
    let mut rec = TrajectoryRecorder::new(Some(&csv_path), &sim).map_err(io(&csv_path))?;
    let bar = if opts.progress {
        indicatif::ProgressBar::new(scene.settings.max_steps)
    } else {
        indicatif::ProgressBar::hidden()
    };
    let mut write_error = None;
    sim.run(|sim| {
        bar.set_position(sim.world().step);
        if write_error.is_none() {
            write_error = rec.record(sim).err();
        }
    });
    bar.finish_and_clear();
    if let Some(e) = write_error {
        return Err(io(&csv_path)(e));
    }
    let paths = rec.finish().map_err(io(&csv_path))?;

    let report = EpisodeReport::new(&scene, &sim);
    let json_path = out_dir.join("episode.json");
    let json = serde_json::to_vec_pretty(&report).expect("report serialises");
    write_atomic(&json_path, &json).map_err(io(&json_path))?;
    let svg_path = out_dir.join("trajectory.svg");
    write_atomic(&svg_path, render_svg(&scene, &report, &paths).as_bytes())
        .map_err(io(&svg_path))?;
    Ok(RunResult { report, out_dir })
}

/// `ipgsim validate`: loads and checks a scene; returns a one-line description.
pub fn validate(scene: &str) -> Result<String, AppError> {
    let s = Scene::load(scene)?;
    Ok(format!(
        "{}: ok ({} agents, {} obstacles, {} zones, dt {} s, max {} steps)",
        s.source,
        s.agents.len(),
        s.map.obstacles.len(),
        s.zones.len(),
        s.settings.dt,
        s.settings.max_steps
    ))
}

/// `ipgsim planners`: the registered planner types.
pub fn planners() -> Vec<String> {
    registered_planner_types()
}

/// Loads the plugins of `IPGSIM_PLUGIN_PATH`, then `paths` (`--plugin`).
pub fn load_plugins(paths: &[PathBuf]) -> Result<(), AppError> {
    crate::plugin::load_env()?;
    for p in paths {
        crate::plugin::load(p)?;
    }
    Ok(())
}

/// `ipgsim plugins`: each loaded plugin planner type, its source and config schema.
pub fn plugins() -> String {
    let types = crate::plugin::plugin_types();
    if types.is_empty() {
        return "no plugins loaded (use --plugin PATH or IPGSIM_PLUGIN_PATH)\n".into();
    }
    let mut out = String::new();
    for t in types {
        let lib = &t.library;
        out += &format!(
            "{}\n  {}\n  from {} {} ({})\n  config schema: {}\n",
            t.name,
            t.description,
            lib.name,
            lib.version,
            lib.path.display(),
            serde_json::to_string_pretty(&t.config_schema)
                .unwrap_or_default()
                .replace('\n', "\n  ")
        );
    }
    out
}

impl From<crate::eval::EvalError> for AppError {
    fn from(e: crate::eval::EvalError) -> Self {
        match e {
            crate::eval::EvalError::BadInput(s) => AppError::BadInput(s),
            crate::eval::EvalError::Io { path, source } => AppError::Io { path, source },
            other => AppError::Eval(other),
        }
    }
}

/// `ipgsim sample`: a concrete scene sampled from `scene`'s zones, as YAML (written
/// atomically to `out` when given).
pub fn sample(
    scene: &str,
    spec: &crate::eval::SampleSpec,
    seed: u64,
    steps: Option<u64>,
    out: Option<&Path>,
) -> Result<String, AppError> {
    let s = load_scene(Some(scene), None, steps)?;
    let file = crate::eval::sample(&s, spec, seed)?;
    // Checked like any scene file before it is handed out.
    Scene::from_file(&file, &format!("{}#seed{seed}", s.source), s.dir.as_deref())?;
    let yaml = format!(
        "# Sampled by ipgsim {}: ipgsim sample {scene} --seed {seed}{}{}{}\n{}",
        env!("CARGO_PKG_VERSION"),
        if spec.mix.is_empty() {
            String::new()
        } else {
            format!(" --mix {}", spec.mix.join(","))
        },
        spec.agents
            .map(|n| format!(" --agents {n}"))
            .unwrap_or_default(),
        spec.ablate
            .iter()
            .map(|a| format!(" --ablate {a}"))
            .collect::<String>(),
        file.to_yaml()?
    );
    if let Some(p) = out {
        write_atomic(p, yaml.as_bytes()).map_err(io(p))?;
    }
    Ok(yaml)
}

/// `ipgsim eval`: see [`crate::eval::evaluate`].
pub fn eval(opts: &crate::eval::EvalOptions) -> Result<crate::eval::EvalReport, AppError> {
    Ok(crate::eval::evaluate(opts)?)
}
