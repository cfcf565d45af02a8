//! `Evaluation` and `RecordsFolder`: `ipgsim eval` taken apart for drivers that run the
//! episodes elsewhere (`ipgsim.ray`). The driver prepares and checks the evaluation, opens
//! its folder (lock, resume), sends `bundle()` to workers, which rebuild it with
//! `Evaluation.from_bundle` and `run` their (variant, seed) pairs; the driver appends the
//! returned records and `finish`es with the same summaries as the CLI.

use std::path::PathBuf;
use std::sync::Arc;

use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict};

use ipgsim::output::eval_replays::{KeepReplays, write_eval_replays};

use crate::errors;
use crate::evaluate::{EvalArgs, report_dict};

/// `replays` as `--replays` reads it: `None`/`"none"`, `"failures"`, `"all"`.
pub(crate) fn keep_replays(replays: Option<&str>) -> PyResult<KeepReplays> {
    match replays {
        None | Some("none") => Ok(KeepReplays::None),
        Some("failures") => Ok(KeepReplays::Failures),
        Some("all") => Ok(KeepReplays::All),
        Some(other) => Err(pyo3::exceptions::PyValueError::new_err(format!(
            "replays: `{other}` is not one of none, failures, all"
        ))),
    }
}

pub(crate) fn eval_err(e: ipgsim::eval::EvalError) -> PyErr {
    match e {
        ipgsim::eval::EvalError::BadInput(s) => errors::scene(s),
        other => errors::EvalError::new_err(other.to_string()),
    }
}

/// An evaluation read and checked, ready to run anywhere.
#[pyclass(module = "ipgsim._ipgsim", frozen)]
pub struct Evaluation {
    inner: Arc<ipgsim::eval::Evaluation>,
}

#[pymethods]
impl Evaluation {
    /// Reads the scene (and recording) and checks every variant, raising `SceneError`
    /// (file:line:column) before anything runs. Arguments as `ipgsim.evaluate`.
    #[new]
    #[pyo3(signature = (scene, out, *, mixes = Vec::new(), agents = None, seeds = None, ablate = Vec::new(), steps = None, solo = true, plugins = Vec::new(), recording = None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        scene: String,
        out: PathBuf,
        mixes: Vec<Bound<'_, PyAny>>,
        agents: Option<usize>,
        seeds: Option<Bound<'_, PyAny>>,
        ablate: Vec<String>,
        steps: Option<u64>,
        solo: bool,
        plugins: Vec<String>,
        recording: Option<PathBuf>,
    ) -> PyResult<Self> {
        let opts = EvalArgs {
            scene,
            out,
            mixes: &mixes,
            agents,
            seeds,
            ablate,
            steps,
            solo,
            plugins: &plugins,
            recording,
        }
        .options()?;
        let inner = py
            .detach(|| ipgsim::eval::Evaluation::prepare(&opts))
            .map_err(eval_err)?;
        Ok(Self {
            inner: Arc::new(inner),
        })
    }

    /// Rebuilds an evaluation from `bundle()`'s bytes on this machine (its plugins must
    /// exist at the same paths; `plugins`: more libraries to load first). Raises
    /// `EvalError` when this ipgsim differs from the sender's or the scene read here is
    /// not the one sent.
    #[staticmethod]
    #[pyo3(signature = (data, plugins = Vec::new()))]
    fn from_bundle(py: Python<'_>, data: &[u8], plugins: Vec<String>) -> PyResult<Self> {
        let bundle: ipgsim::eval::EvalBundle = serde_json::from_slice(data)
            .map_err(|e| errors::EvalError::new_err(format!("not an evaluation bundle: {e}")))?;
        let registry = crate::scene::registry(&plugins)?;
        let inner = py
            .detach(|| ipgsim::eval::Evaluation::from_bundle(&bundle, &registry))
            .map_err(eval_err)?;
        Ok(Self {
            inner: Arc::new(inner),
        })
    }

    /// The evaluation as bytes (JSON): the scene's, profiles' and recording's texts,
    /// plugin paths, options and fingerprint.
    fn bundle<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyBytes>> {
        let b = self.inner.bundle().map_err(eval_err)?;
        let bytes = serde_json::to_vec(&b).expect("bundles serialise");
        Ok(PyBytes::new(py, &bytes))
    }

    /// Identifies the evaluation in every record (`episodes.jsonl`'s `fingerprint`).
    #[getter]
    fn fingerprint(&self) -> String {
        self.inner.fingerprint.clone()
    }

    /// The variants' labels, in summary order.
    #[getter]
    fn labels(&self) -> Vec<String> {
        self.inner.labels()
    }

    /// The output folder.
    #[getter]
    fn out(&self) -> PathBuf {
        self.inner.opts.out.clone()
    }

    /// Every (variant index, seed) pair, in variant then seed order.
    fn pairs(&self) -> Vec<(usize, u64)> {
        self.inner.pairs()
    }

    /// The command line of `ipgsim eval` that gives the same results.
    fn command_line(&self) -> String {
        self.inner.opts.command_line()
    }

    /// Runs the (variant index, seed) pairs (GIL released; on `threads` threads, default
    /// all cores): their records as JSON lines (no newline), in the order given.
    #[pyo3(signature = (pairs, threads = None))]
    fn run(
        &self,
        py: Python<'_>,
        pairs: Vec<(usize, u64)>,
        threads: Option<usize>,
    ) -> PyResult<Vec<String>> {
        let pool = crate::evaluate::pool(threads)?;
        let inner = self.inner.clone();
        let records = py
            .detach(move || match &pool {
                Some(p) => p.install(|| inner.run_pairs(&pairs)),
                None => inner.run_pairs(&pairs),
            })
            .map_err(errors::scene)?;
        Ok(records
            .iter()
            .map(|r| serde_json::to_string(r).expect("records serialise"))
            .collect())
    }

    /// Opens the output folder: takes its lock (raises `EvalError` when another
    /// evaluation writes into it), reads `episodes.jsonl` to resume, refuses records of
    /// another evaluation.
    fn open(&self, py: Python<'_>) -> PyResult<RecordsFolder> {
        let inner = self.inner.clone();
        let folder = py
            .detach(|| ipgsim::eval::RecordsFolder::open(&inner.opts.out, &inner.fingerprint))
            .map_err(eval_err)?;
        Ok(RecordsFolder {
            folder: Some(folder),
            eval: inner,
        })
    }
}

/// An evaluation's open output folder (`Evaluation.open()`): locked until `finish` or
/// `close`.
#[pyclass(module = "ipgsim._ipgsim")]
pub struct RecordsFolder {
    folder: Option<ipgsim::eval::RecordsFolder>,
    eval: Arc<ipgsim::eval::Evaluation>,
}

impl RecordsFolder {
    fn open_folder(&mut self) -> PyResult<&mut ipgsim::eval::RecordsFolder> {
        self.folder
            .as_mut()
            .ok_or_else(|| errors::EvalError::new_err("the records folder is closed"))
    }
}

#[pymethods]
impl RecordsFolder {
    /// The (variant index, seed) pairs not recorded yet.
    fn pending(&mut self) -> PyResult<Vec<(usize, u64)>> {
        let eval = self.eval.clone();
        Ok(self.open_folder()?.pending(&eval))
    }

    /// Appends records (JSON lines as `Evaluation.run` returns them), each one line,
    /// flushed. A record of another evaluation raises `EvalError`; one of a pair
    /// already recorded is skipped. Returns how many were written.
    fn append(&mut self, lines: Vec<String>) -> PyResult<usize> {
        let fp = self.eval.fingerprint.clone();
        let folder = self.open_folder()?;
        let mut written = 0;
        for line in &lines {
            let r: ipgsim::eval::EpisodeRecord = serde_json::from_str(line)
                .map_err(|e| errors::EvalError::new_err(format!("not an episode record: {e}")))?;
            if r.fingerprint != fp {
                return Err(errors::EvalError::new_err(format!(
                    "episode `{}` seed {} comes from another evaluation (fingerprint {}, this one {fp})",
                    r.variant, r.seed, r.fingerprint
                )));
            }
            if folder.append(r).map_err(eval_err)? {
                written += 1;
            }
        }
        Ok(written)
    }

    /// Records appended since the folder was opened.
    #[getter]
    fn appended(&self) -> usize {
        self.folder
            .as_ref()
            .map_or(0, ipgsim::eval::RecordsFolder::appended)
    }

    /// Writes the summaries (as the CLI) and releases the folder; with `replays`
    /// (`"failures"` or `"all"`, as `--replays`) also a replay of each such episode in
    /// `OUT/replays/` (simulated again here). Returns the dict `ipgsim.evaluate` returns.
    #[pyo3(signature = (replays = None))]
    fn finish<'py>(
        &mut self,
        py: Python<'py>,
        replays: Option<String>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let keep = keep_replays(replays.as_deref())?;
        let folder = self
            .folder
            .take()
            .ok_or_else(|| errors::EvalError::new_err("the records folder is closed"))?;
        let eval = self.eval.clone();
        let (report, written) = py
            .detach(|| {
                let report = folder.finish(&eval)?;
                let written = write_eval_replays(&eval, &report.records, keep)?;
                Ok((report, written))
            })
            .map_err(eval_err)?;
        let d = report_dict(py, &report)?;
        if let Some(w) = written {
            d.set_item("replays", w.index)?;
        }
        Ok(d)
    }

    /// Releases the folder without writing summaries (what was appended stays).
    fn close(&mut self) {
        self.folder = None;
    }
}
