//! `replay.html`: the viewer page (`viewer.html`, inline JS and CSS) with the replay
//! embedded as base64 of the gzip of its safetensors bytes, decoded by the browser's
//! `DecompressionStream`: one file, no network, opens from disk.

use std::io::Write;

use base64::Engine;
use flate2::Compression;
use flate2::write::GzEncoder;

use super::Replay;
use super::container::replay_bytes;
use crate::output::escape_markup;

/// The viewer a run writes beside `trajectory.svg`.
pub const REPLAY_FILE: &str = "replay.html";

const TEMPLATE: &str = include_str!("viewer.html");
const DATA_SLOT: &str = "__IPGSIM_REPLAY_BASE64__";
const TITLE_SLOT: &str = "__IPGSIM_REPLAY_TITLE__";

/// The whole page of `replay`.
pub fn replay_html(replay: &Replay) -> String {
    let bytes = replay_bytes(replay);
    let mut gz = GzEncoder::new(Vec::with_capacity(bytes.len() / 3), Compression::default());
    gz.write_all(&bytes).expect("writes to memory");
    let packed = gz.finish().expect("writes to memory");
    let data = base64::engine::general_purpose::STANDARD.encode(packed);
    let title = escape_markup(&format!("{} - ipgsim replay", replay.meta.scene));
    // The data slot is replaced last: its text never contains the title slot.
    TEMPLATE
        .replacen(TITLE_SLOT, &title, 1)
        .replacen(DATA_SLOT, &data, 1)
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
