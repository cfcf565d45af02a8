//! `ipgsim fit`: a recording and a scene in, the fitted agents out (`fit.json`, one
//! profile per fitted agent in `profiles/`, the fitted scene `scene.yaml`, `fit.svg`),
//! written as a set or not at all.

use std::path::{Path, PathBuf};

use super::{AppError, io};
use crate::eval::fit::{Fit, FitOptions, agent_profile, fit as fit_recording};
use crate::output::fit_svg::{FitPicture, render_fit_svg};
use crate::output::{commit_all, stage_bytes};
use crate::recording::{Format, Recording};
use crate::registry::Registry;
use crate::scene::Scene;

/// Options of `ipgsim fit`.
#[derive(Debug, Clone)]
pub struct FitCommand {
    /// The recording (`.csv`, else the pedestrian text).
    pub recording: PathBuf,
    /// How to read it (default: by its extension, [`Recording::format_of`]).
    pub format: Option<Format>,
    /// The scene file or built-in name: the map and the recorded agents' bodies and planners.
    pub scene: String,
    /// What to fit and how.
    pub options: FitOptions,
    /// Output folder.
    pub out: PathBuf,
}

/// The outcome of `ipgsim fit`.
#[derive(Debug)]
pub struct FitOutcome {
    /// The fit.
    pub fit: Fit,
    /// The files written.
    pub files: Vec<PathBuf>,
}

/// A file name for an agent's profile: its label with anything but letters, digits,
/// `-` and `_` replaced (at most 64 characters).
fn file_stem(label: &str) -> String {
    let s: String = label
        .chars()
        .map(|c| {
            if c.is_alphanumeric() || c == '-' || c == '_' {
                c
            } else {
                '_'
            }
        })
        .take(64)
        .collect();
    if s.is_empty() { "agent".into() } else { s }
}

/// `ipgsim fit`: reads the recording, puts it on the scene's time grid, fits and writes
/// the outputs.
pub fn fit(registry: &Registry, cmd: &FitCommand) -> Result<FitOutcome, AppError> {
    let scene = Scene::load_with(&cmd.scene, registry)?;
    let format = cmd
        .format
        .unwrap_or_else(|| Recording::format_of(&cmd.recording));
    let recording = Recording::load(&cmd.recording, format)?;
    let grid = recording.resample(scene.settings.dt)?;
    let source = cmd.recording.display().to_string();
    let fit = fit_recording(&scene, &grid, &source, &cmd.options)?;
    std::fs::create_dir_all(&cmd.out).map_err(io(&cmd.out))?;
    let mut staged = Vec::new();
    let stage = |path: PathBuf, bytes: &[u8]| stage_bytes(&path, bytes).map_err(io(&path));
    let json = serde_json::to_vec_pretty(&fit.report).map_err(|e| io(&cmd.out)(e.into()))?;
    staged.push(stage(cmd.out.join("fit.json"), &json)?);
    staged.push(stage(
        cmd.out.join("scene.yaml"),
        fit.scene.file.to_yaml()?.as_bytes(),
    )?);
    let profiles = cmd.out.join("profiles");
    let fitted: Vec<&str> = fit
        .report
        .parameters
        .iter()
        .map(|p| p.parameter.agent.as_str())
        .collect();
    if !fitted.is_empty() {
        std::fs::create_dir_all(&profiles).map_err(io(&profiles))?;
    }
    for (i, track) in grid.tracks.iter().enumerate() {
        if !fitted.contains(&track.agent.as_str()) {
            continue;
        }
        let k = fit.agents[i];
        let description = format!(
            "{} fitted to agent `{}` of {} by ipgsim fit ({:?} {:.3} m -> {:.3} m)",
            fit.scene.agents[k].planner_type(),
            track.agent,
            source,
            fit.report.objective,
            fit.report.cost_before,
            fit.report.cost_after
        );
        let yaml = agent_profile(&fit.scene, k, description).to_yaml()?;
        staged.push(stage(
            profiles.join(format!("{}.yaml", file_stem(&track.agent))),
            yaml.as_bytes(),
        )?);
    }
    let svg = render_fit_svg(&FitPicture {
        scene: &fit.scene,
        recorded: &grid,
        before: &fit.before,
        after: &fit.after,
        errors_before: &fit.report.before,
        errors_after: &fit.report.after,
    });
    staged.push(stage(cmd.out.join("fit.svg"), svg.as_bytes())?);
    let files: Vec<PathBuf> = staged.iter().map(|s| s.target().to_path_buf()).collect();
    commit_all(staged).map_err(|(path, e)| io(&path)(e))?;
    Ok(FitOutcome { fit, files })
}

/// The fit's result as a table for the terminal.
pub fn fit_table(fit: &Fit, out: &Path) -> String {
    let r = &fit.report;
    let mut s = String::from("agent  parameter  range (from)  initial -> fitted\n");
    for p in &r.parameters {
        let q = &p.parameter;
        s.push_str(&format!(
            "{}  {}  [{}, {}] ({:?})  {} -> {:.4}\n",
            q.agent, q.name, q.bounds[0], q.bounds[1], q.bounds_from, q.initial, p.fitted
        ));
    }
    s.push_str(&format!(
        "ADE {:.3} m -> {:.3} m, FDE {:.3} m -> {:.3} m ({} episodes; best of {} starts: start {})\n",
        r.before.ade,
        r.after.ade,
        r.before.fde,
        r.after.fde,
        r.evaluations,
        r.starts.len(),
        r.best_start
    ));
    s.push_str(&format!(
        "wrote {}/{{fit.json,fit.svg,scene.yaml,profiles/}}\n",
        out.display()
    ));
    s
}
