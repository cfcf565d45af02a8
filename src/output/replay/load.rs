//! A replay read back from what a run wrote: its folder (its `replay.html`) or a replay
//! page itself (`eval --replays` writes one per kept episode).

use std::path::{Path, PathBuf};

use super::Replay;
use super::html::{REPLAY_FILE, replay_from_html};

/// A replay that cannot be read.
#[derive(Debug, thiserror::Error)]
pub enum LoadError {
    /// The page cannot be read.
    #[error("{path}: {source}")]
    Io {
        /// The page.
        path: PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// The page holds no usable replay.
    #[error("{path}: {message}")]
    Format {
        /// The page.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
}

/// The replay page of `path`: `path` itself when it is a file, else `path/replay.html`.
pub fn replay_page(path: &Path) -> PathBuf {
    if path.is_dir() {
        path.join(REPLAY_FILE)
    } else {
        path.to_path_buf()
    }
}

/// Reads the replay of a run folder or of a replay page.
pub fn load_dir(path: &Path) -> Result<Replay, LoadError> {
    let page = replay_page(path);
    let text = std::fs::read_to_string(&page).map_err(|source| LoadError::Io {
        path: page.clone(),
        source,
    })?;
    replay_from_html(&text).map_err(|e| LoadError::Format {
        path: page,
        message: format!("{e} (expected a replay.html written by `ipgsim run`)"),
    })
}
