//! `BatchCore`: `ipgsim::learn::BatchEnv` for the Python environments. Steps with the GIL
//! released, reading actions from and writing results into caller-owned numpy arrays.

use std::sync::{Mutex, MutexGuard};

use numpy::{
    PyArray3, PyArrayMethods, PyReadonlyArrayDyn, PyReadwriteArrayDyn, PyUntypedArrayMethods,
};
use pyo3::exceptions::{PyIndexError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyList;

use ipgsim::learn::{Autoreset, BatchBuffers, BatchEnv, EnvConfig};

use crate::errors;
use crate::simulation::json_to_py;

/// `n` learning environments of one configuration (the Rust half of
/// `ipgsim.envs.NavigationVectorEnv`, `NavigationEnv` and `NavigationParallelEnv`).
#[pyclass(module = "ipgsim._ipgsim", frozen)]
pub struct BatchCore {
    inner: Mutex<BatchEnv>,
    config: EnvConfig,
}

fn slice_mut<'a, T: numpy::Element>(
    a: &'a mut PyReadwriteArrayDyn<'_, T>,
    name: &str,
    len: usize,
) -> PyResult<&'a mut [T]> {
    let n = a.len();
    let s = a
        .as_slice_mut()
        .map_err(|_| PyValueError::new_err(format!("{name}: the array must be C-contiguous")))?;
    if n != len {
        return Err(PyValueError::new_err(format!(
            "{name}: expected {len} entries, got {n}"
        )));
    }
    Ok(s)
}

impl BatchCore {
    fn lock(&self) -> MutexGuard<'_, BatchEnv> {
        self.inner.lock().unwrap_or_else(|p| p.into_inner())
    }
}

#[pymethods]
impl BatchCore {
    /// `config`: the environment configuration as JSON (fields of
    /// `ipgsim::learn::EnvConfig`; unknown fields are errors). `autoreset`:
    /// `next_step`, `same_step` or `disabled`.
    #[new]
    #[pyo3(signature = (config, num_envs, autoreset = "next_step", threads = None))]
    fn new(
        py: Python<'_>,
        config: &str,
        num_envs: usize,
        autoreset: &str,
        threads: Option<usize>,
    ) -> PyResult<Self> {
        let config: EnvConfig = serde_json::from_str(config)
            .map_err(|e| PyValueError::new_err(format!("environment configuration: {e}")))?;
        let autoreset = match autoreset {
            "next_step" => Autoreset::NextStep,
            "same_step" => Autoreset::SameStep,
            "disabled" => Autoreset::Disabled,
            other => {
                return Err(PyValueError::new_err(format!(
                    "autoreset: `{other}` is not one of next_step, same_step, disabled"
                )));
            }
        };
        let c = config.clone();
        let inner = py
            .detach(|| BatchEnv::new(c, num_envs, autoreset, threads))
            .map_err(errors::env)?;
        Ok(Self {
            inner: Mutex::new(inner),
            config,
        })
    }

    /// Number of environments.
    #[getter]
    fn num_envs(&self) -> usize {
        self.lock().len()
    }
    /// Learners per environment.
    #[getter]
    fn learners(&self) -> usize {
        self.lock().learners()
    }
    /// Length of one learner's observation row.
    #[getter]
    fn obs_dim(&self) -> usize {
        self.lock().dim()
    }
    /// The observation's parts: `(name, offset, shape)` in order.
    #[getter]
    fn layout(&self) -> Vec<(&'static str, usize, Vec<usize>)> {
        self.lock().envs()[0]
            .layout()
            .parts()
            .into_iter()
            .map(|p| (p.name, p.offset, p.shape))
            .collect()
    }
    /// `(low, high)` of one learner's action.
    #[getter]
    fn action_bounds(&self) -> ([f64; 2], [f64; 2]) {
        self.lock().envs()[0].action_bounds()
    }
    /// The learners' motion model: `unicycle` (actions `(a, w)`) or `holonomic`
    /// (`(vx, vy)`).
    #[getter]
    fn dynamics(&self) -> &'static str {
        self.lock().envs()[0].action_dynamics().name()
    }
    /// The names of the reward terms written by `step`.
    #[getter]
    fn terms(&self) -> Vec<&'static str> {
        ipgsim::learn::TERMS.to_vec()
    }
    /// The configuration, as JSON (every default filled in).
    #[getter]
    fn config_json(&self) -> String {
        serde_json::to_string(&self.config).unwrap_or_default()
    }
    /// Step length (s).
    #[getter]
    fn dt(&self) -> f64 {
        self.lock().envs()[0].base_scene().settings.dt
    }
    /// Episode length (steps).
    #[getter]
    fn max_steps(&self) -> u64 {
        self.lock().envs()[0].base_scene().settings.max_steps
    }

    /// Resets the environments where `mask` is true (all without a mask), environment
    /// `i` with seed `seed + i` when given; writes observations into `obs`. Returns each
    /// environment's sampling seed (None where not reset).
    #[pyo3(signature = (obs, seed = None, mask = None))]
    fn reset(
        &self,
        py: Python<'_>,
        mut obs: PyReadwriteArrayDyn<'_, f32>,
        seed: Option<u64>,
        mask: Option<PyReadonlyArrayDyn<'_, bool>>,
    ) -> PyResult<Vec<Option<u64>>> {
        let mut inner = self.lock();
        let (n, row) = (inner.len(), inner.learners() * inner.dim());
        let o = slice_mut(&mut obs, "obs", n * row)?;
        let m = match &mask {
            Some(m) => Some(
                m.as_slice()
                    .map_err(|_| PyValueError::new_err("mask: must be C-contiguous"))?,
            ),
            None => None,
        };
        let env: &mut BatchEnv = &mut inner;
        py.detach(|| env.reset(seed, m, o)).map_err(errors::env)
    }

    /// Steps every environment; see `ipgsim::learn::BatchEnv::step` for the buffers.
    #[allow(clippy::too_many_arguments)]
    fn step(
        &self,
        py: Python<'_>,
        actions: PyReadonlyArrayDyn<'_, f64>,
        mut obs: PyReadwriteArrayDyn<'_, f32>,
        mut reward: PyReadwriteArrayDyn<'_, f64>,
        mut terminated: PyReadwriteArrayDyn<'_, bool>,
        mut truncated: PyReadwriteArrayDyn<'_, bool>,
        mut terms: PyReadwriteArrayDyn<'_, f64>,
        mut final_obs: PyReadwriteArrayDyn<'_, f32>,
        mut ended: PyReadwriteArrayDyn<'_, bool>,
    ) -> PyResult<()> {
        let mut inner = self.lock();
        let (n, l, dim) = (inner.len(), inner.learners(), inner.dim());
        let a = actions
            .as_slice()
            .map_err(|_| PyValueError::new_err("actions: the array must be C-contiguous"))?;
        if a.len() != n * l * 2 {
            return Err(PyValueError::new_err(format!(
                "bad action: expected shape ({n}, {}2) ({} numbers), got shape {:?}",
                if l > 1 {
                    format!("{l}, ")
                } else {
                    String::new()
                },
                n * l * 2,
                actions.shape()
            )));
        }
        let buffers = BatchBuffers {
            obs: slice_mut(&mut obs, "obs", n * l * dim)?,
            reward: slice_mut(&mut reward, "reward", n * l)?,
            terminated: slice_mut(&mut terminated, "terminated", n * l)?,
            truncated: slice_mut(&mut truncated, "truncated", n * l)?,
            terms: slice_mut(&mut terms, "terms", n * l * ipgsim::learn::TERMS.len())?,
            final_obs: slice_mut(&mut final_obs, "final_obs", n * l * dim)?,
            ended: slice_mut(&mut ended, "ended", n)?,
        };
        let env: &mut BatchEnv = &mut inner;
        py.detach(|| env.step(a, buffers)).map_err(errors::env)
    }

    /// The summaries (outcomes, returns, every agent's `ipgsim eval` metrics) of the
    /// episodes that ended since the last call, by environment (None where none ended).
    fn take_summaries<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let s = self.lock().take_summaries();
        let l = PyList::empty(py);
        for x in s {
            match x {
                Some(x) => l.append(json_to_py(py, &x)?)?,
                None => l.append(py.None())?,
            }
        }
        Ok(l)
    }

    /// Environment `i`'s running episode: `seed`, `scene` (name), `names`, `planners`,
    /// `learners` (agent indices), `learners_done`, `states` `(n, 4)`, `radii`, `goals`,
    /// `steps`, `done`, `status`, `outcomes`.
    fn episode<'py>(&self, py: Python<'py>, i: usize) -> PyResult<Bound<'py, pyo3::types::PyDict>> {
        let inner = self.lock();
        let env = inner
            .env(i)
            .ok_or_else(|| PyIndexError::new_err(format!("no environment {i}")))?;
        let d = pyo3::types::PyDict::new(py);
        if let (Some(scene), Some(sim)) = (env.scene(), env.simulation()) {
            d.set_item("scene", &scene.name)?;
            d.set_item("seed", scene.seed)?;
            d.set_item(
                "names",
                scene
                    .agents
                    .iter()
                    .map(|a| a.spec.name.clone())
                    .collect::<Vec<_>>(),
            )?;
            d.set_item(
                "planners",
                scene
                    .agents
                    .iter()
                    .map(|a| a.planner_type())
                    .collect::<Vec<_>>(),
            )?;
            d.set_item("learners", env.learner_agents().to_vec())?;
            d.set_item("learners_done", env.learners_done().to_vec())?;
            d.set_item(
                "states",
                crate::simulation::states_array(py, &sim.world().states)?,
            )?;
            d.set_item(
                "radii",
                scene
                    .agents
                    .iter()
                    .map(|a| a.spec.radius)
                    .collect::<Vec<_>>(),
            )?;
            d.set_item(
                "goals",
                scene
                    .agents
                    .iter()
                    .map(|a| a.spec.goal.position.to_vec())
                    .collect::<Vec<_>>(),
            )?;
            d.set_item("steps", sim.world().step)?;
            d.set_item("done", env.is_done())?;
            d.set_item(
                "outcomes",
                (0..scene.agents.len())
                    .map(|k| crate::simulation::outcome_name(sim.outcome(ipgsim::AgentId(k))))
                    .collect::<Vec<_>>(),
            )?;
            d.set_item("status", json_to_py(py, &sim.world().status)?)?;
        }
        Ok(d)
    }

    /// Environment `i` drawn as an RGB image `(height, width, 3)` uint8.
    #[pyo3(signature = (i, width = 600, height = 400))]
    fn render<'py>(
        &self,
        py: Python<'py>,
        i: usize,
        width: u32,
        height: u32,
    ) -> PyResult<Bound<'py, PyArray3<u8>>> {
        let inner = self.lock();
        let env = inner
            .env(i)
            .ok_or_else(|| PyIndexError::new_err(format!("no environment {i}")))?;
        let (Some(scene), Some(sim)) = (env.scene(), env.simulation()) else {
            return Err(pyo3::exceptions::PyRuntimeError::new_err(
                "render before reset",
            ));
        };
        let pixels = crate::render::frame(scene, sim.world(), env.learner_agents(), width, height)
            .map_err(PyValueError::new_err)?;
        let arr = numpy::PyArray1::from_vec(py, pixels);
        arr.reshape([height as usize, width as usize, 3])
    }
}
