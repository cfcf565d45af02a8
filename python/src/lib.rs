//! The `ipgsim._ipgsim` extension module: the Rust side of the Python package.
//!
//! Thin wrappers: scenes, simulations, sampling and evaluation as in the CLI, and the
//! batched learning environments of `ipgsim::learn`, stepping with the GIL released and
//! writing into numpy arrays. The Python package (`python/ipgsim`) builds the Gymnasium
//! and PettingZoo environments on top.

mod batch;
mod errors;
mod evaluate;
mod evaluation;
mod render;
mod scene;
mod simulation;

use pyo3::prelude::*;

#[pymodule]
fn _ipgsim(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("SceneError", py.get_type::<errors::SceneError>())?;
    m.add("EvalError", py.get_type::<errors::EvalError>())?;
    m.add_class::<scene::Scene>()?;
    m.add_class::<simulation::Simulation>()?;
    m.add_class::<batch::BatchCore>()?;
    m.add_class::<evaluation::Evaluation>()?;
    m.add_class::<evaluation::RecordsFolder>()?;
    m.add_function(wrap_pyfunction!(scene::sample, m)?)?;
    m.add_function(wrap_pyfunction!(scene::builtin_scenes, m)?)?;
    m.add_function(wrap_pyfunction!(scene::builtin_profiles, m)?)?;
    m.add_function(wrap_pyfunction!(evaluate::evaluate, m)?)?;
    Ok(())
}
