//! Files written whole or not at all: content goes to a temporary file beside the target,
//! renamed over it only once complete and synced (so a killed run never leaves half a file).

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

/// A file being written: invisible under its final name until [`AtomicFile::commit`].
pub struct AtomicFile {
    target: PathBuf,
    tmp: PathBuf,
    out: Option<BufWriter<File>>,
}

impl AtomicFile {
    /// Starts writing `target`: the bytes go to a hidden temporary file beside it.
    pub fn create(target: &Path) -> std::io::Result<Self> {
        let name = target
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_else(|| "out".into());
        static COUNTER: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
        let k = COUNTER.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let tmp = target.with_file_name(format!(".{name}.{}.{k}.tmp", std::process::id()));
        let f = File::create(&tmp)?;
        Ok(Self {
            target: target.to_path_buf(),
            tmp,
            out: Some(BufWriter::new(f)),
        })
    }

    /// Flushes, syncs and renames the file into place.
    pub fn commit(self) -> std::io::Result<()> {
        self.stage()?.commit()
    }

    /// Flushes and syncs the file, still under its temporary name: [`Staged::commit`]
    /// (or [`commit_all`] for several) renames it into place.
    pub fn stage(mut self) -> std::io::Result<Staged> {
        let out = self.out.take().expect("staged once");
        let staged = Staged {
            target: std::mem::take(&mut self.target),
            tmp: std::mem::take(&mut self.tmp),
        };
        let f = out.into_inner().map_err(|e| e.into_error())?;
        f.sync_all()?;
        Ok(staged)
    }
}

/// A complete, synced file under its temporary name; removed if dropped uncommitted.
#[derive(Debug)]
pub struct Staged {
    target: PathBuf,
    tmp: PathBuf,
}

impl Staged {
    /// The file's final name.
    pub fn target(&self) -> &Path {
        &self.target
    }

    /// Renames the file into place (a failed rename, e.g. onto a folder, leaves nothing
    /// behind either).
    pub fn commit(mut self) -> std::io::Result<()> {
        let tmp = std::mem::take(&mut self.tmp);
        std::fs::rename(&tmp, &self.target).inspect_err(|_| {
            let _ = std::fs::remove_file(&tmp);
        })
    }
}

impl Drop for Staged {
    fn drop(&mut self) {
        if !self.tmp.as_os_str().is_empty() {
            let _ = std::fs::remove_file(&self.tmp);
        }
    }
}

/// Writes `bytes` to a staged file for `path` (see [`AtomicFile::stage`]).
pub fn stage_bytes(path: &Path, bytes: &[u8]) -> std::io::Result<Staged> {
    let mut f = AtomicFile::create(path)?;
    f.write_all(bytes)?;
    f.stage()
}

/// Renames every staged file into place, as a set: first checks that each target can be
/// replaced (not a folder), so that the usual failures (a full disk while writing, a
/// folder in the way) leave the old set whole and no temporaries behind. On failure:
/// the file that failed and why.
pub fn commit_all(files: Vec<Staged>) -> Result<(), (PathBuf, std::io::Error)> {
    if let Some(f) = files.iter().find(|f| f.target.is_dir()) {
        let e = std::io::Error::new(std::io::ErrorKind::IsADirectory, "a folder is in the way");
        return Err((f.target.clone(), e));
    }
    for f in files {
        let target = f.target.clone();
        f.commit().map_err(|e| (target, e))?;
    }
    Ok(())
}

impl Write for AtomicFile {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.out.as_mut().expect("not committed").write(buf)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        self.out.as_mut().expect("not committed").flush()
    }
}

impl Drop for AtomicFile {
    fn drop(&mut self) {
        if self.out.take().is_some() {
            let _ = std::fs::remove_file(&self.tmp);
        }
    }
}

/// Writes `bytes` to `path` atomically.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    stage_bytes(path, bytes)?.commit()
}
