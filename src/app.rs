//! The commands behind the `ipgsim` binary (feature `cli`), callable from any program.
//! Each takes the [`Registry`] of planner types the command line built once.

mod eval;
mod fit;

use std::path::{Path, PathBuf};

pub use eval::{KeepReplays, REPLAYS_DIR, ReplaysWritten, eval, eval_replays};
pub use fit::{FitCommand, FitOutcome, fit, fit_table};

use crate::builtin;
use crate::output::replay::{self, FrameSpool, PlanRecorder, ReplayMeta};
use crate::output::{
    AtomicFile, EpisodeReport, TrajectoryRecorder, commit_all, render_svg, stage_bytes,
    write_atomic,
};
use crate::plugin::PluginError;
use crate::registry::Registry;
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
    /// A replay cannot be read (exit code 2 when it is not a replay, 1 when unreadable).
    #[error("{0}")]
    Replay(#[from] replay::LoadError),
    /// A picture cannot be made (exit code 2 for a bad option or frame, else 1).
    #[error("{0}")]
    Render(#[from] crate::output::gif::GifError),
    /// An export failed (exit code 2 for a bad option, else 1).
    #[error("{0}")]
    Export(#[from] crate::output::mcap::McapError),
    /// A recording is unusable (exit code 2).
    #[error("{0}")]
    Recording(#[from] crate::recording::RecordingError),
    /// A fit cannot run: a bad option or parameter (exit code 2).
    #[error("{0}")]
    Fit(#[from] crate::eval::fit::FitError),
    /// Writing outputs failed (exit code 1).
    #[error("{path}: {source}")]
    Io {
        /// The file or folder written.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
}

impl AppError {
    /// The process exit code for this error.
    pub fn exit_code(&self) -> i32 {
        match self {
            AppError::BadInput(_)
            | AppError::Plugin(_)
            | AppError::Recording(_)
            | AppError::Fit(_) => 2,
            AppError::Eval(crate::eval::EvalError::Io { .. }) => 1,
            AppError::Eval(_) => 2,
            AppError::Replay(replay::LoadError::Format { .. }) => 2,
            AppError::Replay(_) => 1,
            AppError::Render(
                crate::output::gif::GifError::Options(_)
                | crate::output::gif::GifError::NoFrame { .. }
                | crate::output::gif::GifError::Empty,
            ) => 2,
            AppError::Render(_) => 1,
            AppError::Export(crate::output::mcap::McapError::Options { .. }) => 2,
            AppError::Export(_) => 1,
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
    /// Record every planner's plans, predictions and diagnostics (`plans.safetensors`,
    /// and in `replay.html`). Off by default.
    pub record_plans: bool,
}

/// What `run` produced.
#[derive(Debug, Clone)]
pub struct RunResult {
    /// What `episode.json` holds.
    pub report: EpisodeReport,
    /// The folder the outputs went to.
    pub out_dir: PathBuf,
}

/// Loads a scene (file or built-in name; `None`: the demo) with optional seed and step
/// overrides.
pub fn load_scene(
    registry: &Registry,
    scene: Option<&str>,
    seed: Option<u64>,
    steps: Option<u64>,
) -> Result<Scene, SceneError> {
    let mut s = Scene::load_with(scene.unwrap_or(builtin::DEFAULT_SCENARIO), registry)?;
    if let Some(seed) = seed {
        s.set_seed(seed);
    }
    if let Some(n) = steps {
        s.set_max_steps(n)?;
    }
    Ok(s)
}

/// `ipgsim run`: simulates one episode and writes trajectory.csv, episode.json,
/// trajectory.svg and replay.html (and plans.safetensors when recording plans) to the
/// output folder.
pub fn run(registry: &Registry, opts: &RunOptions) -> Result<RunResult, AppError> {
    let scene = load_scene(registry, opts.scene.as_deref(), opts.seed, opts.steps)?;
    let out_dir = opts
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("out").join(&scene.name));
    std::fs::create_dir_all(&out_dir).map_err(io(&out_dir))?;
    let mut sim = scene.simulation()?;

    let csv_path = out_dir.join("trajectory.csv");
    let mut rec = TrajectoryRecorder::new(&csv_path, &sim).map_err(io(&csv_path))?;
    // Frames go to a spool file in the output folder as the run goes: memory stays
    // O(agents), whatever the number of steps.
    let mut frames = FrameSpool::new(&out_dir, &sim).map_err(io(&out_dir))?;
    let mut plans = opts.record_plans.then(|| PlanRecorder::new(&sim));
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
        frames.record(sim);
        if let Some(p) = &mut plans {
            p.record(sim);
        }
    });
    bar.finish_and_clear();
    if let Some(e) = write_error {
        return Err(io(&csv_path)(e));
    }
    let frames = frames.finish().map_err(io(&out_dir))?;
    // Every output is written and synced under a temporary name first, then all are
    // renamed into place: a failure leaves the previous run's set whole.
    let mut staged = vec![rec.finish_staged().map_err(io(&csv_path))?];

    let report = EpisodeReport::new(&scene, &sim);
    let json_path = out_dir.join("episode.json");
    let mut json = AtomicFile::create(&json_path).map_err(io(&json_path))?;
    serde_json::to_writer_pretty(&mut json, &report)
        .map_err(std::io::Error::from)
        .map_err(io(&json_path))?;
    staged.push(json.stage().map_err(io(&json_path))?);
    let svg_path = out_dir.join("trajectory.svg");
    let svg = render_svg(&scene, &report, &frames).map_err(io(&out_dir))?;
    staged.push(stage_bytes(&svg_path, svg.as_bytes()).map_err(io(&svg_path))?);
    let plans = plans.map(PlanRecorder::finish).unwrap_or_default();
    if opts.record_plans {
        let path = out_dir.join(replay::PLANS_FILE);
        staged.push(stage_bytes(&path, &replay::plans_bytes(&plans)).map_err(io(&path))?);
    }
    let meta = ReplayMeta::new(&scene, &report, &plans);
    let html_path = out_dir.join(replay::REPLAY_FILE);
    let mut html = AtomicFile::create(&html_path).map_err(io(&html_path))?;
    replay::write_replay_html(&mut html, &meta, &frames, &plans).map_err(io(&html_path))?;
    staged.push(html.stage().map_err(io(&html_path))?);
    commit_all(staged).map_err(|(path, e)| io(&path)(e))?;
    Ok(RunResult { report, out_dir })
}

/// `ipgsim validate`: loads and checks a scene; returns a one-line description.
pub fn validate(registry: &Registry, scene: &str) -> Result<String, AppError> {
    let s = Scene::load_with(scene, registry)?;
    Ok(format!(
        "{}: ok ({} agents, {} obstacles, {} zones, dt {} s, max {} steps)",
        s.source,
        s.agents.len(),
        s.map.obstacles().len(),
        s.zones.len(),
        s.settings.dt,
        s.settings.max_steps
    ))
}

/// `ipgsim planners`: every planner type with its parameters and their defaults (for a
/// plugin type, its config schema).
pub fn planners(registry: &Registry) -> String {
    let mut out = String::new();
    for name in registry.names() {
        if let Some(t) = registry.plugin_type(&name) {
            out += &format!(
                "{name} (plugin {}): {}\n  config schema: {}\n",
                t.library.path.display(),
                t.description,
                serde_json::to_string(&t.config_schema).unwrap_or_default()
            );
            continue;
        }
        out += &format!("{name}\n");
        let defaults = crate::planner::linked_default_config(&name);
        match defaults.and_then(|c| serde_json::to_value(&c).ok()) {
            Some(serde_json::Value::Object(fields)) => {
                let params: Vec<_> = fields.iter().filter(|(k, _)| *k != "type").collect();
                if params.is_empty() {
                    out += "  (no parameters)\n";
                }
                for (k, v) in params {
                    push_parameter(&mut out, k, v);
                }
            }
            _ => out += "  (has required parameters; see its documentation)\n",
        }
    }
    out
}

/// One `  name: default` line per parameter, nested ones dotted (`solver.max_iterations`).
fn push_parameter(out: &mut String, name: &str, value: &serde_json::Value) {
    match value {
        serde_json::Value::Object(fields) if !fields.is_empty() => {
            for (k, v) in fields {
                push_parameter(out, &format!("{name}.{k}"), v);
            }
        }
        v => *out += &format!("  {name}: {v}\n"),
    }
}

/// `ipgsim builtins`: the built-in scenes and agent profiles, each with its description.
pub fn builtins(registry: &Registry) -> String {
    let mut out = String::from("scenes (ipgsim run NAME; ipgsim show NAME prints the YAML):\n");
    let width = builtin::SCENARIOS
        .iter()
        .chain(builtin::PROFILES)
        .map(|(n, _)| n.len())
        .max()
        .unwrap_or(0);
    for (name, _) in builtin::SCENARIOS {
        let description = Scene::load_with(name, registry)
            .ok()
            .and_then(|s| s.description)
            .unwrap_or_default();
        out += &format!("  {name:<width$}  {}\n", one_line(&description));
    }
    out += "profiles (profile: NAME in a scene, --mix NAME):\n";
    let demo = Scene::load_with(builtin::DEFAULT_SCENARIO, registry).ok();
    for (name, _) in builtin::PROFILES {
        let description = demo
            .as_ref()
            .and_then(|s| s.profile(name).ok())
            .and_then(|(p, _, _)| p.description)
            .unwrap_or_default();
        out += &format!("  {name:<width$}  {}\n", one_line(&description));
    }
    out
}

fn one_line(text: &str) -> String {
    text.split_whitespace().collect::<Vec<_>>().join(" ")
}

/// `ipgsim show NAME`: the YAML of a built-in scene or profile, to start a new one from.
pub fn show(name: &str) -> Result<String, AppError> {
    let stem = name.strip_suffix(".yaml").unwrap_or(name);
    match (builtin::scenario(stem), builtin::profile(stem)) {
        (Some(scene), Some(_)) => Ok(format!(
            "# built-in scene `{stem}` (a profile has the same name: `ipgsim show profile:{stem}`)\n{scene}"
        )),
        (Some(scene), None) => Ok(scene.to_string()),
        (None, Some(profile)) => Ok(profile.to_string()),
        (None, None) => match stem.strip_prefix("profile:").and_then(builtin::profile) {
            Some(profile) => Ok(profile.to_string()),
            None => Err(AppError::BadInput(SceneError::unlocated(
                name,
                "",
                format!(
                    "no built-in scene or profile of that name; scenes: {}; profiles: {}",
                    builtin::scenario_names().join(", "),
                    builtin::profile_names().join(", ")
                ),
            ))),
        },
    }
}

/// The command line's registry: the linked planner types, the plugins of
/// `IPGSIM_PLUGIN_PATH`, then `paths` (`--plugin`).
pub fn registry(paths: &[PathBuf]) -> Result<Registry, AppError> {
    let mut r = Registry::from_env()?;
    for p in paths {
        r.load_plugin(p)?;
    }
    Ok(r)
}

/// `ipgsim plugins`: each loaded plugin planner type, its source and config schema.
pub fn plugins(registry: &Registry) -> String {
    let types: Vec<_> = registry.plugin_types().collect();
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
    registry: &Registry,
    scene: &str,
    spec: &crate::eval::SampleSpec,
    seed: u64,
    steps: Option<u64>,
    out: Option<&Path>,
) -> Result<String, AppError> {
    let s = load_scene(registry, Some(scene), None, steps)?;
    let yaml = crate::eval::sample::sampled_yaml(&s, scene, spec, seed)?;
    if let Some(p) = out {
        write_atomic(p, yaml.as_bytes()).map_err(io(p))?;
    }
    Ok(yaml)
}

/// What `ipgsim view PATH` shows: a run folder's `replay.html`, an evaluation folder's
/// `replays/index.html`, or the page given.
pub fn view_page(path: &Path) -> Result<PathBuf, AppError> {
    let candidates = if path.is_dir() {
        vec![
            path.join(replay::REPLAY_FILE),
            path.join(REPLAYS_DIR).join("index.html"),
        ]
    } else {
        vec![path.to_path_buf()]
    };
    candidates
        .iter()
        .find(|p| p.is_file())
        .cloned()
        .ok_or_else(|| {
            io(path)(std::io::Error::new(
                std::io::ErrorKind::NotFound,
                format!(
                    "no replay here: expected {} (written by `ipgsim run`) or {}/index.html \
                     (by `ipgsim eval --replays failures|all`)",
                    replay::REPLAY_FILE,
                    REPLAYS_DIR
                ),
            ))
        })
}

/// Opens `page` in the system's browser (`xdg-open`, `open`, `start`); false when no
/// browser could be started (the caller prints the path instead).
pub fn open_in_browser(page: &Path) -> bool {
    let page = page.canonicalize().unwrap_or_else(|_| page.to_path_buf());
    let mut cmd = if cfg!(target_os = "macos") {
        std::process::Command::new("open")
    } else if cfg!(windows) {
        let mut c = std::process::Command::new("cmd");
        c.args(["/C", "start", ""]);
        c
    } else {
        if std::env::var_os("DISPLAY").is_none() && std::env::var_os("WAYLAND_DISPLAY").is_none() {
            return false;
        }
        std::process::Command::new("xdg-open")
    };
    cmd.arg(&page)
        .stdin(std::process::Stdio::null())
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .is_ok()
}

/// `ipgsim export DIR --mcap OUT`: the replay of a run folder (or replay page) as MCAP for
/// Foxglove (see [`crate::output::mcap`]).
pub fn export_mcap(
    path: &Path,
    out: &Path,
    opts: &crate::output::mcap::McapOptions,
) -> Result<crate::output::mcap::McapSummary, AppError> {
    let replay = replay::load_dir(&replay::replay_page(path))?;
    Ok(crate::output::mcap::write_mcap(&replay, opts, out)?)
}

/// What [`render`] wrote: the GIF's summary and the PNG's (frame, width, height).
pub type Rendered = (
    Option<crate::output::gif::GifSummary>,
    Option<(usize, u32, u32)>,
);

/// `ipgsim render DIR --gif OUT [--png OUT --frame K]`: pictures of a run's replay (the
/// PNG's frame defaults to the last).
pub fn render(
    path: &Path,
    gif: Option<&Path>,
    png: Option<(&Path, Option<usize>)>,
    opts: &crate::output::gif::GifOptions,
) -> Result<Rendered, AppError> {
    let replay = replay::load_dir(&replay::replay_page(path))?;
    let anim = gif
        .map(|out| crate::output::gif::write_gif(&replay, opts, out))
        .transpose()?;
    let still = match png {
        Some((out, frame)) => {
            let f = frame.unwrap_or(replay.frames().saturating_sub(1));
            let (w, h) = crate::output::gif::write_png(&replay, f, &opts.raster, out)?;
            Some((f, w, h))
        }
        None => None,
    };
    Ok((anim, still))
}
