//! Rust errors as Python exceptions, with the same messages as the CLI.

use pyo3::create_exception;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;

create_exception!(
    ipgsim,
    SceneError,
    PyValueError,
    "A scene, profile or sampled configuration is wrong; the message gives file:line:column, the field and what is allowed."
);
create_exception!(
    ipgsim,
    EvalError,
    PyRuntimeError,
    "An evaluation could not run or write its results."
);

/// A scene error as `ipgsim.SceneError` (every located error, one per line).
pub fn scene(e: ipgsim::SceneError) -> PyErr {
    SceneError::new_err(e.to_string())
}

/// An environment error: bad arguments are `ValueError`, a scene problem `SceneError`,
/// stepping an ended episode `RuntimeError`.
pub fn env(e: ipgsim::learn::EnvError) -> PyErr {
    use ipgsim::learn::EnvError as E;
    match e {
        E::Scene(s) => scene(s),
        E::Config(c) => PyValueError::new_err(c.to_string()),
        E::Action(m) => PyValueError::new_err(format!("bad action: {m}")),
        E::Buffers(m) => PyValueError::new_err(m),
        E::NeedsReset(m) => PyRuntimeError::new_err(m),
    }
}
