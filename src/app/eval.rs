//! `ipgsim eval` with a progress bar, and the replays of an evaluation's episodes
//! (`--replays`: one page per kept episode and an index, see
//! [`crate::output::eval_replays`]).

use super::AppError;
pub use crate::output::eval_replays::{KeepReplays, REPLAYS_DIR, ReplaysWritten};

/// `ipgsim eval`: see [`crate::eval::evaluate`]; with `progress`, a progress bar is
/// drawn (on a terminal only).
pub fn eval(
    opts: &crate::eval::EvalOptions,
    progress: bool,
) -> Result<crate::eval::EvalReport, AppError> {
    let bar = if progress {
        indicatif::ProgressBar::new(0)
    } else {
        indicatif::ProgressBar::hidden()
    };
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{bar:40} {pos}/{len} episodes, {elapsed} (eta {eta})",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let mut opts = opts.clone();
    let b = bar.clone();
    opts.progress = Some(crate::eval::ProgressObserver::new(move |p| {
        b.set_length(p.total as u64);
        b.set_position(p.done as u64);
    }));
    let r = crate::eval::evaluate(&opts);
    bar.finish_and_clear();
    Ok(r?)
}

/// Writes the replays `keep` asks for of an evaluation's `records` (what [`eval`]
/// returned): see [`crate::output::eval_replays::write_eval_replays`].
pub fn eval_replays(
    opts: &crate::eval::EvalOptions,
    records: &[crate::eval::EpisodeRecord],
    keep: KeepReplays,
) -> Result<Option<ReplaysWritten>, AppError> {
    if keep == KeepReplays::None {
        return Ok(None);
    }
    let eval = crate::eval::Evaluation::prepare(opts)?;
    Ok(crate::output::eval_replays::write_eval_replays(
        &eval, records, keep,
    )?)
}
