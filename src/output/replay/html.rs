//! `replay.html`: the viewer page (`viewer.html`, inline JS and CSS) with the replay
//! embedded as base64 of the gzip of its safetensors bytes, decoded by the browser's
//! `DecompressionStream`: one file, no network, opens from disk.

use std::io::{BufWriter, Write};

use base64::Engine;
use base64::write::EncoderWriter;
use flate2::Compression;
use flate2::write::GzEncoder;

use super::container::write_replay;
use super::frames::FrameSource;
use super::{PlanLog, Replay, ReplayMeta};
use crate::output::escape_markup;

/// The viewer a run writes beside `trajectory.svg`.
pub const REPLAY_FILE: &str = "replay.html";

const TEMPLATE: &str = include_str!("viewer.html");
const DATA_SLOT: &str = "__IPGSIM_REPLAY_BASE64__";
const TITLE_SLOT: &str = "__IPGSIM_REPLAY_TITLE__";

/// The whole page of `replay`.
pub fn replay_html(replay: &Replay) -> String {
    let mut page = Vec::new();
    write_replay_html(&mut page, &replay.meta, replay, &replay.plans).expect("writes to memory");
    String::from_utf8(page).expect("the page is UTF-8")
}

/// Writes the page of the replay of `meta`, `frames` and `plans` to `out`, streaming the
/// data (safetensors, gzip, base64) so that spooled frames never sit whole in memory.
pub fn write_replay_html(
    out: &mut dyn Write,
    meta: &ReplayMeta,
    frames: &dyn FrameSource,
    plans: &PlanLog,
) -> std::io::Result<()> {
    let title = escape_markup(&format!("{} - ipgsim replay", meta.scene));
    // Split at the data slot first: a title can never be taken for it.
    let (before, after) = TEMPLATE
        .split_once(DATA_SLOT)
        .expect("the viewer has a data slot");
    out.write_all(before.replacen(TITLE_SLOT, &title, 1).as_bytes())?;
    {
        let b64 = EncoderWriter::new(&mut *out, &base64::engine::general_purpose::STANDARD);
        let mut gz = GzEncoder::new(
            BufWriter::with_capacity(1 << 16, b64),
            Compression::default(),
        );
        write_replay(&mut gz, meta, frames, plans)?;
        let mut b64 = gz.finish()?.into_inner().map_err(|e| e.into_error())?;
        b64.finish()?;
    }
    out.write_all(after.as_bytes())
}

/// Unpacks the replay embedded in a page written by [`replay_html`].
pub fn replay_from_html(page: &str) -> Result<Replay, super::container::ContainerError> {
    use std::io::Read;
    let bad = |m: &str| super::container::ContainerError(m.to_string());
    let start = page
        .find(r#"id="replay-data">"#)
        .ok_or_else(|| bad("no replay data in the page"))?
        + r#"id="replay-data">"#.len();
    let end = start
        + page[start..]
            .find('<')
            .ok_or_else(|| bad("unterminated replay data"))?;
    let packed = base64::engine::general_purpose::STANDARD
        .decode(page[start..end].trim())
        .map_err(|e| bad(&format!("replay data is not base64: {e}")))?;
    let mut bytes = Vec::new();
    flate2::read::GzDecoder::new(&packed[..])
        .read_to_end(&mut bytes)
        .map_err(|e| bad(&format!("replay data is not gzip: {e}")))?;
    super::container::read_replay(&bytes)
}
