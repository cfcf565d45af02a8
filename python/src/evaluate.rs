//! `ipgsim.evaluate`: the CLI's `ipgsim eval`, with the same files and summaries.

use std::path::PathBuf;

use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

pub(crate) fn pool(threads: Option<usize>) -> PyResult<Option<rayon::ThreadPool>> {
    threads
        .map(|t| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(t)
                .build()
                .map_err(|e| pyo3::exceptions::PyValueError::new_err(format!("threads: {e}")))
        })
        .transpose()
}

/// `ipgsim eval`: runs every mix (and each ablation) on every seed of `seeds` (a range
/// or `(start, stop)`), appending to `out/episodes.jsonl` (episodes already there are
/// skipped, as the CLI resumes) and writing `summary.md`, `summary.csv` and
/// `summary.svg`. `mixes`: one entry per variant, each a comma-separated string or a
/// list of profiles (empty: the scene's own agents); `progress`: called as
/// `progress(done, total)` after each episode; `recording`: replay this recording instead
/// of sampling (as `--recording`); `replays`: `"failures"` or `"all"` keeps replays of
/// those episodes in `out/replays/` (as `--replays`). Returns `ran`, `resumed`, `summary`
/// (one dict per variant), `markdown` and, with replays, `replays` (the index page).
#[pyfunction]
#[pyo3(signature = (scene, out, *, mixes = Vec::new(), agents = None, seeds = None, ablate = Vec::new(), steps = None, solo = true, threads = None, plugins = Vec::new(), progress = None, recording = None, replays = None))]
#[allow(clippy::too_many_arguments)]
pub fn evaluate<'py>(
    py: Python<'py>,
    scene: String,
    out: PathBuf,
    mixes: Vec<Bound<'py, PyAny>>,
    agents: Option<usize>,
    seeds: Option<Bound<'py, PyAny>>,
    ablate: Vec<String>,
    steps: Option<u64>,
    solo: bool,
    threads: Option<usize>,
    plugins: Vec<String>,
    progress: Option<Py<PyAny>>,
    recording: Option<PathBuf>,
    replays: Option<String>,
) -> PyResult<Bound<'py, PyDict>> {
    let keep = crate::evaluation::keep_replays(replays.as_deref())?;
    let mut opts = EvalArgs {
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
    opts.progress = progress.map(|cb| {
        ipgsim::eval::ProgressObserver::new(move |p| {
            Python::attach(|py| {
                if let Err(e) = cb.call1(py, (p.done, p.total)) {
                    e.print(py);
                }
            });
        })
    });
    let pool = pool(threads)?;
    let run = || {
        let report = ipgsim::eval::evaluate(&opts)?;
        let written = match keep {
            ipgsim::output::eval_replays::KeepReplays::None => None,
            _ => {
                let eval = ipgsim::eval::Evaluation::prepare(&opts)?;
                ipgsim::output::eval_replays::write_eval_replays(&eval, &report.records, keep)?
            }
        };
        Ok::<_, ipgsim::eval::EvalError>((report, written))
    };
    let (report, written) = py
        .detach(|| match &pool {
            Some(p) => p.install(run),
            None => run(),
        })
        .map_err(crate::evaluation::eval_err)?;
    let d = report_dict(py, &report)?;
    if let Some(w) = written {
        d.set_item("replays", w.index)?;
    }
    Ok(d)
}

/// The arguments `evaluate` and `Evaluation` share, as Python gives them.
pub(crate) struct EvalArgs<'a, 'py> {
    pub scene: String,
    pub out: PathBuf,
    pub mixes: &'a [Bound<'py, PyAny>],
    pub agents: Option<usize>,
    pub seeds: Option<Bound<'py, PyAny>>,
    pub ablate: Vec<String>,
    pub steps: Option<u64>,
    pub solo: bool,
    pub plugins: &'a [String],
    pub recording: Option<PathBuf>,
}

impl EvalArgs<'_, '_> {
    /// The CLI's options for these arguments (the plugins loaded into a registry).
    pub(crate) fn options(self) -> PyResult<ipgsim::eval::EvalOptions> {
        let seeds = parse_seeds(self.seeds)?;
        Ok(ipgsim::eval::EvalOptions {
            scene: self.scene,
            mixes: parse_mixes(self.mixes)?,
            agents: self.agents,
            seeds: seeds.0..seeds.1,
            out: self.out,
            ablate: self.ablate,
            steps: self.steps,
            solo: self.solo,
            registry: Some(crate::scene::registry(self.plugins)?),
            recording: self.recording,
            ..Default::default()
        })
    }
}

/// `mixes` as the CLI reads `--mix`: each a comma-separated string or a list of names.
fn parse_mixes(mixes: &[Bound<'_, PyAny>]) -> PyResult<Vec<Vec<String>>> {
    let mut parsed = Vec::new();
    for m in mixes {
        let profiles: Vec<String> = match m.extract::<String>() {
            Ok(s) => s
                .split(',')
                .map(|p| p.trim().to_string())
                .filter(|p| !p.is_empty())
                .collect(),
            Err(_) => m.extract::<Vec<String>>().map_err(|_| {
                pyo3::exceptions::PyTypeError::new_err(
                    "mixes: each entry is a comma-separated string or a list of profile names",
                )
            })?,
        };
        parsed.push(profiles);
    }
    Ok(parsed)
}

/// `seeds` as a range of step 1 or a `(start, stop)` pair (default `0..20`), not empty.
fn parse_seeds(seeds: Option<Bound<'_, PyAny>>) -> PyResult<(u64, u64)> {
    let seeds: (u64, u64) = match seeds {
        None => (0, 20),
        Some(s) => match s.extract::<(u64, u64)>() {
            Ok(t) => t,
            Err(_) => {
                let bad = || {
                    pyo3::exceptions::PyTypeError::new_err(
                        "seeds: a range of step 1 (range(0, 20)) or a (start, stop) pair of non-negative ints",
                    )
                };
                if s.getattr("step")
                    .and_then(|x| x.extract::<i64>())
                    .map_err(|_| bad())?
                    != 1
                {
                    return Err(bad());
                }
                (
                    s.getattr("start")
                        .and_then(|x| x.extract())
                        .map_err(|_| bad())?,
                    s.getattr("stop")
                        .and_then(|x| x.extract())
                        .map_err(|_| bad())?,
                )
            }
        },
    };
    if seeds.0 >= seeds.1 {
        return Err(pyo3::exceptions::PyValueError::new_err(format!(
            "seeds: the range {}..{} is empty",
            seeds.0, seeds.1
        )));
    }
    Ok(seeds)
}

/// An evaluation's report as the dict `evaluate` returns.
pub(crate) fn report_dict<'py>(
    py: Python<'py>,
    report: &ipgsim::eval::EvalReport,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("ran", report.ran)?;
    d.set_item("resumed", report.resumed)?;
    let rows = PyList::empty(py);
    for v in &report.summary {
        let r = PyDict::new(py);
        r.set_item("variant", &v.variant)?;
        r.set_item("episodes", v.episodes)?;
        r.set_item("success", v.success)?;
        r.set_item("collision", v.collision)?;
        r.set_item("timeout", v.timeout)?;
        r.set_item("agents", v.agents)?;
        r.set_item("agents_reached", v.agents_reached)?;
        r.set_item("success_rate", v.rate(v.success))?;
        r.set_item("success_interval", v.interval(v.success))?;
        let m = PyDict::new(py);
        for ((name, unit, _), s) in ipgsim::eval::summary::METRICS.iter().zip(&v.metrics) {
            let e = PyDict::new(py);
            e.set_item("n", s.n)?;
            e.set_item("mean", s.mean)?;
            e.set_item("std", s.std)?;
            e.set_item("unit", *unit)?;
            m.set_item(*name, e)?;
        }
        r.set_item("metrics", m)?;
        rows.append(r)?;
    }
    d.set_item("summary", rows)?;
    d.set_item("markdown", &report.markdown)?;
    Ok(d)
}
