//! The replays of an evaluation's episodes (`ipgsim eval --replays`): each kept episode
//! simulated again with its plans recorded, one `replay.html` each, and an index page.

use std::path::{Path, PathBuf};

use rayon::prelude::*;

use super::replay::{self, FrameSpool, PlanRecorder, ReplayMeta};
use super::{AtomicFile, EpisodeReport, escape_markup, write_atomic};
use crate::eval::{EpisodeOutcome, EpisodeRecord, EvalError, Evaluation};

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> EvalError + '_ {
    move |source| EvalError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// Which evaluated episodes keep a replay (`ipgsim eval --replays`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum KeepReplays {
    /// None (the default).
    #[default]
    None,
    /// Episodes that did not end in success (a collision or a timeout).
    Failures,
    /// Every episode.
    All,
}

/// The replays of an evaluation: `DIR/replays/`.
pub const REPLAYS_DIR: &str = "replays";

/// What [`write_eval_replays`] wrote.
#[derive(Debug, Clone)]
pub struct ReplaysWritten {
    /// The replay pages, in summary order.
    pub pages: Vec<PathBuf>,
    /// `DIR/replays/index.html`, linking every page.
    pub index: PathBuf,
}

fn slug(s: &str) -> String {
    let mut out = String::new();
    for c in s.chars() {
        if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
            out.push(c);
        } else if !out.ends_with('_') {
            out.push('_');
        }
    }
    out.trim_matches('_').to_string()
}

/// Writes a replay (`replay.html`, plans recorded) of each kept episode of an evaluation
/// into `OUT/replays/` and an index page linking them, and links the index from
/// `OUT/summary.md`. The episodes are simulated
/// again from their scene and seed (evaluation is deterministic, so each replay is the
/// recorded episode; a replay whose step count differs from its record is an error).
pub fn write_eval_replays(
    eval: &Evaluation,
    records: &[EpisodeRecord],
    keep: KeepReplays,
) -> Result<Option<ReplaysWritten>, EvalError> {
    let kept: Vec<&EpisodeRecord> = records
        .iter()
        .filter(|r| match keep {
            KeepReplays::None => false,
            KeepReplays::Failures => r.outcome != EpisodeOutcome::Success,
            KeepReplays::All => true,
        })
        .collect();
    if keep == KeepReplays::None {
        return Ok(None);
    }
    let (scene, opts) = (&eval.scene, &eval.opts);
    let dir = opts.out.join(REPLAYS_DIR);
    std::fs::create_dir_all(&dir).map_err(io(&dir))?;
    let pages: Vec<PathBuf> = kept
        .par_iter()
        .map(|r| -> Result<PathBuf, EvalError> {
            let spec = eval
                .variants
                .iter()
                .find(|s| s.label() == r.variant)
                .expect("records are of these variants");
            let concrete = match &eval.replayed {
                Some(rec) => rec.episode_scene(scene, spec, r.seed)?,
                None => crate::eval::episode_scene(scene, spec, r.seed)?,
            };
            let mut sim = concrete.simulation()?;
            let path = dir.join(format!("{}-seed{}.html", slug(&r.variant), r.seed));
            let mut frames = FrameSpool::new(&dir, &sim).map_err(io(&dir))?;
            let mut plans = PlanRecorder::new(&sim);
            sim.run(|s| {
                frames.record(s);
                plans.record(s);
            });
            let frames = frames.finish().map_err(io(&dir))?;
            if sim.world().step != r.steps {
                return Err(io(&path)(std::io::Error::other(format!(
                    "episode `{}` seed {} ran {} steps again but {} in episodes.jsonl",
                    r.variant,
                    r.seed,
                    sim.world().step,
                    r.steps
                ))));
            }
            let report = EpisodeReport::new(&concrete, &sim);
            let plans = plans.finish();
            let meta = ReplayMeta::new(&concrete, &report, &plans);
            let mut page = AtomicFile::create(&path).map_err(io(&path))?;
            replay::write_replay_html(&mut page, &meta, &frames, &plans).map_err(io(&path))?;
            page.commit().map_err(io(&path))?;
            Ok(path)
        })
        .collect::<Result<_, _>>()?;
    let index = dir.join("index.html");
    write_atomic(&index, replay_index(&scene.name, &kept, &pages).as_bytes())
        .map_err(io(&index))?;
    // The summary links the index (evaluate wrote it whole just before).
    let summary = opts.out.join("summary.md");
    if let Ok(mut text) = std::fs::read_to_string(&summary) {
        text += &format!(
            "\n## Replays\n\n{} episodes kept (`--replays`), with every planner's plans: \
             [{REPLAYS_DIR}/index.html]({REPLAYS_DIR}/index.html).\n",
            kept.len()
        );
        write_atomic(&summary, text.as_bytes()).map_err(io(&summary))?;
    }
    Ok(Some(ReplaysWritten { pages, index }))
}

/// The index page of an evaluation's replays: one row per kept episode.
fn replay_index(scene: &str, kept: &[&EpisodeRecord], pages: &[PathBuf]) -> String {
    let mut rows = String::new();
    for (r, p) in kept.iter().zip(pages) {
        let name = p.file_name().and_then(|n| n.to_str()).unwrap_or_default();
        let outcome = format!("{:?}", r.outcome).to_lowercase();
        rows += &format!(
            "<tr class=\"{outcome}\"><td>{}</td><td>{}</td><td>{outcome}</td><td>{}</td><td>{}</td><td><a href=\"{}\">replay</a></td></tr>\n",
            escape_markup(&r.variant),
            r.seed,
            r.steps,
            escape_markup(r.end_reason.name()),
            escape_markup(name)
        );
    }
    format!(
        "<!doctype html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>{title} - ipgsim replays</title>\n\
<style>body{{font:14px system-ui,sans-serif;margin:2em;color:#222}}table{{border-collapse:collapse}}\
td,th{{padding:4px 12px;border-bottom:1px solid #ddd;text-align:left}}tr.collision td:nth-child(3){{color:#d62728}}\
tr.timeout td:nth-child(3){{color:#b8860b}}tr.success td:nth-child(3){{color:#2ca02c}}</style></head>\n\
<body><h1>{title}: {n} replays</h1>\n<table><thead><tr><th>variant</th><th>seed</th><th>outcome</th><th>steps</th><th>end</th><th></th></tr></thead>\n<tbody>\n{rows}</tbody></table>\n\
<p>Each replay shows the episode again, with every planner's plans and predictions. Written by <code>ipgsim eval --replays</code>.</p></body></html>\n",
        title = escape_markup(scene),
        n = kept.len()
    )
}
