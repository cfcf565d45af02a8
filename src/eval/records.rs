//! An evaluation's folder: `episodes.jsonl`, appended one whole line per episode, read
//! back to resume, locked against a second writer; and the summaries written at the end.
//!
//! Whoever runs the episodes (rayon threads in [`super::evaluate`], Ray workers through
//! the Python package) hands every record to one [`RecordsFolder`], which keeps the
//! file's rules: one write per line, never two records of one (variant, seed), nothing
//! from another evaluation.

use std::collections::BTreeSet;
use std::fs::{File, OpenOptions};
use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};

use super::{EpisodeRecord, EvalError, EvalReport, Evaluation, io, summary};

/// The open folder of an evaluation: its lock held, its records read.
#[derive(Debug)]
pub struct RecordsFolder {
    dir: PathBuf,
    path: PathBuf,
    file: File,
    // Held for the folder's lifetime: the system releases it with the process, so a
    // killed run leaves no stale lock behind.
    _lock: File,
    old: Vec<EpisodeRecord>,
    new: Vec<EpisodeRecord>,
    recorded: BTreeSet<(String, u64)>,
}

impl RecordsFolder {
    /// Opens (creating it if needed) the folder `dir` for the evaluation of
    /// `fingerprint`: takes its lock (a second evaluation into it is refused with
    /// [`EvalError::Busy`]), reads `episodes.jsonl` (a last line cut short by a killed
    /// run is dropped from the file, a repeated (variant, seed) is counted once, with a
    /// warning) and refuses records of another evaluation.
    pub fn open(dir: &Path, fingerprint: &str) -> Result<Self, EvalError> {
        std::fs::create_dir_all(dir).map_err(io(dir))?;
        let lock_path = dir.join(".eval.lock");
        let lock = OpenOptions::new()
            .create(true)
            .truncate(false)
            .write(true)
            .open(&lock_path)
            .map_err(io(&lock_path))?;
        match lock.try_lock() {
            Ok(()) => {}
            Err(std::fs::TryLockError::WouldBlock) => {
                return Err(EvalError::Busy {
                    dir: dir.to_path_buf(),
                });
            }
            Err(std::fs::TryLockError::Error(e)) => return Err(io(&lock_path)(e)),
        }
        let path = dir.join("episodes.jsonl");
        let old = dedup(&path, read_records(&path)?);
        if let Some((k, r)) = old
            .iter()
            .enumerate()
            .find(|(_, r)| r.fingerprint != fingerprint)
        {
            return Err(EvalError::BadRecords {
                path: path.clone(),
                line: k + 1,
                message: format!(
                    "episode `{}` seed {} comes from another evaluation (a different scene, profile, \
                     --agents, --steps or ipgsim version); use another --out or delete the file",
                    r.variant, r.seed
                ),
            });
        }
        let file = OpenOptions::new()
            .create(true)
            .append(true)
            .open(&path)
            .map_err(io(&path))?;
        let recorded = old.iter().map(|r| (r.variant.clone(), r.seed)).collect();
        Ok(Self {
            dir: dir.to_path_buf(),
            path,
            file,
            _lock: lock,
            old,
            new: Vec::new(),
            recorded,
        })
    }

    /// The (variant index, seed) pairs of `eval` not recorded yet, in variant then seed
    /// order.
    pub fn pending(&self, eval: &Evaluation) -> Vec<(usize, u64)> {
        let labels = eval.labels();
        eval.pairs()
            .into_iter()
            .filter(|&(v, s)| !self.recorded.contains(&(labels[v].clone(), s)))
            .collect()
    }

    /// Whether an episode of `variant` and `seed` is recorded.
    pub fn contains(&self, variant: &str, seed: u64) -> bool {
        self.recorded.contains(&(variant.to_string(), seed))
    }

    /// Appends `record` as one line (one write, flushed). A record of a (variant, seed)
    /// already recorded (a task that ran twice) is not written: returns `false`.
    pub fn append(&mut self, record: EpisodeRecord) -> Result<bool, EvalError> {
        if !self.recorded.insert((record.variant.clone(), record.seed)) {
            return Ok(false);
        }
        let mut line = serde_json::to_string(&record).expect("records serialise");
        line.push('\n');
        // One write per line: a killed run leaves at most one cut line behind.
        self.file
            .write_all(line.as_bytes())
            .map_err(io(&self.path))?;
        self.file.flush().map_err(io(&self.path))?;
        self.new.push(record);
        Ok(true)
    }

    /// Records appended since the folder was opened.
    pub fn appended(&self) -> usize {
        self.new.len()
    }

    /// Records read when the folder was opened.
    pub fn resumed_records(&self) -> &[EpisodeRecord] {
        &self.old
    }

    /// Syncs `episodes.jsonl` and writes `summary.md`, `summary.csv` and `summary.svg`
    /// for exactly `eval`'s variants and seeds (each file whole or not at all).
    pub fn finish(self, eval: &Evaluation) -> Result<EvalReport, EvalError> {
        self.file.sync_all().map_err(io(&self.path))?;
        let ran = self.new.len();
        let labels = eval.labels();
        let wanted: BTreeSet<(String, u64)> = eval
            .pairs()
            .into_iter()
            .map(|(v, s)| (labels[v].clone(), s))
            .collect();
        let resumed = self
            .old
            .iter()
            .filter(|r| wanted.contains(&(r.variant.clone(), r.seed)))
            .count();
        let mut records: Vec<EpisodeRecord> = self
            .old
            .into_iter()
            .chain(self.new)
            .filter(|r| wanted.contains(&(r.variant.clone(), r.seed)))
            .collect();
        records.sort_by_key(|r| (labels.iter().position(|l| *l == r.variant), r.seed));
        let rows = summary::summarise(&labels, &records);
        let markdown = summary::markdown(&eval.scene, &eval.opts, &rows, &records);
        let files = [
            ("summary.md", markdown.clone()),
            ("summary.csv", summary::csv(&rows)),
            ("summary.svg", summary::svg(&eval.scene.name, &rows)),
        ];
        for (name, text) in files {
            let p = self.dir.join(name);
            crate::fsio::write_atomic(&p, text.as_bytes()).map_err(io(&p))?;
        }
        Ok(EvalReport {
            ran,
            resumed,
            summary: rows,
            markdown,
            records,
        })
    }
}

/// Reads the records of `path`; a last line cut short by a killed run is dropped from
/// the file.
fn read_records(path: &Path) -> Result<Vec<EpisodeRecord>, EvalError> {
    let f = match File::open(path) {
        Ok(f) => f,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Vec::new()),
        Err(e) => return Err(io(path)(e)),
    };
    let mut records = Vec::new();
    let mut whole = 0u64;
    let mut reader = BufReader::new(f);
    let mut line = String::new();
    let mut n = 0;
    loop {
        line.clear();
        let len = reader.read_line(&mut line).map_err(io(path))?;
        if len == 0 {
            break;
        }
        n += 1;
        if !line.ends_with('\n') {
            tracing::warn!("{}:{n}: dropping an unfinished last line", path.display());
            break;
        }
        whole += len as u64;
        if line.trim().is_empty() {
            continue;
        }
        let r: EpisodeRecord = serde_json::from_str(&line).map_err(|e| EvalError::BadRecords {
            path: path.to_path_buf(),
            line: n,
            message: format!("not an episode record: {e}"),
        })?;
        records.push(r);
    }
    let f = OpenOptions::new()
        .write(true)
        .open(path)
        .map_err(io(path))?;
    if f.metadata().map_err(io(path))?.len() != whole {
        f.set_len(whole).map_err(io(path))?;
    }
    Ok(records)
}

/// `records` with only the first record of each (variant, seed): a record met twice (a
/// copied line, two runs that once wrote into one folder) would count twice. Warns
/// with the line numbers of those dropped.
fn dedup(path: &Path, records: Vec<EpisodeRecord>) -> Vec<EpisodeRecord> {
    let mut seen = BTreeSet::new();
    let mut kept = Vec::with_capacity(records.len());
    for (k, r) in records.into_iter().enumerate() {
        if seen.insert((r.variant.clone(), r.seed)) {
            kept.push(r);
        } else {
            tracing::warn!(
                "{}: record {}: episode `{}` seed {} is already recorded above; this copy is not counted",
                path.display(),
                k + 1,
                r.variant,
                r.seed
            );
        }
    }
    kept
}
