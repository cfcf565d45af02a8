//! `ipgsim.Simulation`: one episode stepped from Python.

use std::sync::{Arc, Mutex, MutexGuard};

use numpy::{PyArray1, PyArray2};
use pyo3::exceptions::{PyIndexError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyList;

use ipgsim::{AgentId, Control, Dynamics};

use crate::errors;

/// A running episode of a scene. States and velocities come out as numpy arrays; the
/// GIL is released while it steps.
#[pyclass(module = "ipgsim", frozen)]
pub struct Simulation {
    scene: Arc<ipgsim::Scene>,
    // A Mutex because planners are `Send` but not `Sync`.
    sim: Mutex<ipgsim::Simulation>,
}

pub(crate) fn json_to_py<'py>(
    py: Python<'py>,
    value: &(impl ipgsim::serde::Serialize + ?Sized),
) -> PyResult<Bound<'py, PyAny>> {
    let text = serde_json::to_string(value).map_err(|e| PyValueError::new_err(e.to_string()))?;
    py.import("json")?.call_method1("loads", (text,))
}

/// States as an `(n, 4)` float64 array (`x, y, theta, v`), `(0, 4)` when there are none.
pub(crate) fn states_array<'py, 'a>(
    py: Python<'py>,
    states: impl IntoIterator<Item = &'a ipgsim::State>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let rows: Vec<Vec<f64>> = states
        .into_iter()
        .map(|s| vec![s.x, s.y, s.theta, s.v])
        .collect();
    if rows.is_empty() {
        Ok(PyArray2::zeros(py, [0, 4], false))
    } else {
        Ok(PyArray2::from_vec2(py, &rows)?)
    }
}

impl Simulation {
    pub(crate) fn of(scene: &Arc<ipgsim::Scene>) -> PyResult<Self> {
        let sim = scene.simulation().map_err(errors::scene)?;
        Ok(Self {
            scene: scene.clone(),
            sim: Mutex::new(sim),
        })
    }
    fn lock(&self) -> MutexGuard<'_, ipgsim::Simulation> {
        self.sim.lock().unwrap_or_else(|p| p.into_inner())
    }
    fn agent(&self, i: usize) -> PyResult<AgentId> {
        if i < self.scene.agents.len() {
            Ok(AgentId(i))
        } else {
            Err(PyIndexError::new_err(format!(
                "no agent {i}: the scene has {} agents (0..{})",
                self.scene.agents.len(),
                self.scene.agents.len()
            )))
        }
    }
}

pub(crate) fn outcome_name(o: ipgsim::sim::Outcome) -> &'static str {
    match o {
        ipgsim::sim::Outcome::Reached => "reached",
        ipgsim::sim::Outcome::Collided => "collided",
        ipgsim::sim::Outcome::Timeout => "timeout",
    }
}

#[pymethods]
impl Simulation {
    /// Starts an episode of `scene` (an `ipgsim.Scene`).
    #[new]
    fn new(scene: PyRef<'_, crate::scene::Scene>) -> PyResult<Self> {
        Self::of(&scene.inner)
    }

    /// Advances `n` steps (fewer if the episode ends). Returns how many were taken.
    #[pyo3(signature = (n = 1))]
    fn step(&self, py: Python<'_>, n: u64) -> u64 {
        let mut guard = self.lock();
        let sim: &mut ipgsim::Simulation = &mut guard;
        py.detach(|| (0..n).take_while(|_| sim.step()).count() as u64)
    }

    /// Steps until the episode ends; returns why it ended (`all_done`, `collision`,
    /// `planner_error`, `max_steps`).
    fn run(&self, py: Python<'_>) -> &'static str {
        let mut guard = self.lock();
        let sim: &mut ipgsim::Simulation = &mut guard;
        py.detach(|| sim.run(|_| {}).name())
    }

    /// Number of agents.
    fn __len__(&self) -> usize {
        self.scene.agents.len()
    }
    /// The agents' names, by index.
    #[getter]
    fn names(&self) -> Vec<String> {
        self.scene
            .agents
            .iter()
            .map(|a| a.spec.name.clone())
            .collect()
    }
    /// The agents' planner types, by index.
    #[getter]
    fn planners(&self) -> Vec<&'static str> {
        self.scene.agents.iter().map(|a| a.planner_type()).collect()
    }
    /// Steps taken.
    #[getter]
    fn steps(&self) -> u64 {
        self.lock().world().step
    }
    /// Simulated time (s).
    #[getter]
    fn time(&self) -> f64 {
        self.lock().time()
    }
    /// Whether the episode has ended.
    #[getter]
    fn done(&self) -> bool {
        self.lock().is_done()
    }
    /// Why the episode ended, or None while it runs.
    #[getter]
    fn end_reason(&self) -> Option<&'static str> {
        self.lock().end_reason().map(|r| r.name())
    }
    /// States, `(n, 4)` float64: `x, y` (m), `theta` (rad), `v` (m/s).
    #[getter]
    fn states<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        states_array(py, &self.lock().world().states)
    }
    /// Velocities, `(n, 2)` float64 (m/s).
    #[getter]
    fn velocities<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let sim = self.lock();
        let rows: Vec<Vec<f64>> = sim
            .world()
            .states
            .iter()
            .map(|s| {
                let v = s.velocity();
                vec![v.x, v.y]
            })
            .collect();
        Ok(PyArray2::from_vec2(py, &rows)?)
    }
    /// Radii, `(n,)` float64 (m).
    #[getter]
    fn radii<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_vec(
            py,
            self.scene.agents.iter().map(|a| a.spec.radius).collect(),
        )
    }
    /// Goals, `(n, 2)` float64 (m).
    #[getter]
    fn goals<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let rows: Vec<Vec<f64>> = self
            .scene
            .agents
            .iter()
            .map(|a| a.spec.goal.position.to_vec())
            .collect();
        Ok(PyArray2::from_vec2(py, &rows)?)
    }
    /// Each agent's status: `active`, `reached`, `frozen`, `removed` or `waiting` (to enter).
    #[getter]
    fn status<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        json_to_py(py, &self.lock().world().status)
    }
    /// Each agent's outcome so far: `reached`, `collided` or `timeout`.
    fn outcomes(&self) -> Vec<&'static str> {
        let sim = self.lock();
        (0..self.scene.agents.len())
            .map(|i| outcome_name(sim.outcome(AgentId(i))))
            .collect()
    }
    /// Agent `i`'s outcome so far.
    fn outcome(&self, i: usize) -> PyResult<&'static str> {
        let id = self.agent(i)?;
        Ok(outcome_name(self.lock().outcome(id)))
    }
    /// Every event so far, as dicts (`step`, `kind`, `agents`, `position`, ...).
    #[getter]
    fn events<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        json_to_py(py, self.lock().events())
    }
    /// Each agent's measurements so far (path length, clearances, steps of arrival and
    /// collision, planner errors), as dicts.
    #[getter]
    fn metrics<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let sim = self.lock();
        let l = PyList::empty(py);
        for m in sim.metrics() {
            let d = pyo3::types::PyDict::new(py);
            d.set_item("path_length", m.path_length)?;
            d.set_item("min_agent_clearance", m.min_agent_clearance)?;
            d.set_item("min_obstacle_clearance", m.min_obstacle_clearance)?;
            d.set_item("reached_step", m.reached_step)?;
            d.set_item("collided_step", m.collided_step)?;
            d.set_item("planner_errors", m.planner_errors)?;
            l.append(d)?;
        }
        Ok(l)
    }
    /// Sets the control an `external` agent applies in the next step: `(a, w)` for a
    /// unicycle (m/s^2, rad/s), `(vx, vy)` for a holonomic agent (m/s). Refuses NaN.
    fn set_control(&self, i: usize, u0: f64, u1: f64) -> PyResult<()> {
        let id = self.agent(i)?;
        if !(u0.is_finite() && u1.is_finite()) {
            return Err(PyValueError::new_err(format!(
                "control ({u0}, {u1}) of agent {i} is not finite"
            )));
        }
        let c = match self.scene.agents[i].spec.dynamics {
            Dynamics::Unicycle => Control::Unicycle { a: u0, w: u1 },
            Dynamics::Holonomic => Control::Velocity { vx: u0, vy: u1 },
        };
        self.lock()
            .set_control(id, c)
            .map_err(|e| PyValueError::new_err(e.to_string()))
    }
    /// What agent `i` perceives of the others now (its range, line of sight and rear
    /// occlusion), nearest first: `(ids, states)` with `states` `(m, 4)` as `states`.
    fn observed<'py>(
        &self,
        py: Python<'py>,
        i: usize,
    ) -> PyResult<(Vec<usize>, Bound<'py, PyArray2<f64>>)> {
        let id = self.agent(i)?;
        let seen = self
            .lock()
            .observed_agents(id)
            .map_err(|e| PyValueError::new_err(e.to_string()))?;
        let ids = seen.iter().map(|o| o.id.0).collect();
        Ok((ids, states_array(py, seen.iter().map(|o| &o.state))?))
    }
    /// Agent `i`'s observation as the learning environments encode it (the paper's
    /// Appendix C; `docs/learning.md`): a flat float32 row of `ego`, `agents` (`max_agents`
    /// slots, default every other agent), `agents_mask`, `boundary` and `obstacles`.
    /// `frame`: `world` or `ego`.
    #[pyo3(signature = (i, *, max_agents = None, frame = "world", boundary = true, obstacles = true))]
    fn observation<'py>(
        &self,
        py: Python<'py>,
        i: usize,
        max_agents: Option<usize>,
        frame: &str,
        boundary: bool,
        obstacles: bool,
    ) -> PyResult<Bound<'py, PyArray1<f32>>> {
        let id = self.agent(i)?;
        let frame = match frame {
            "world" => ipgsim::learn::Frame::World,
            "ego" => ipgsim::learn::Frame::Ego,
            other => {
                return Err(PyValueError::new_err(format!(
                    "frame: `{other}` is not one of world, ego"
                )));
            }
        };
        let config = ipgsim::learn::ObservationConfig {
            max_agents,
            frame,
            boundary,
            obstacles,
        };
        let sim = self.lock();
        let w = sim.world();
        let layout = ipgsim::learn::ObservationLayout::new(
            &config,
            w.agents.len() - 1,
            w.map.obstacles().len(),
        );
        let others = sim
            .observed_agents(id)
            .map_err(|e| PyValueError::new_err(e.to_string()))?;
        let mut row = vec![0.0f32; layout.dim()];
        ipgsim::learn::encode(
            &ipgsim::learn::Observed {
                state: &w.states[i],
                goal: &w.agents[i].goal,
                others: &others,
                map: &w.map,
            },
            &layout,
            frame,
            &mut row,
        );
        Ok(PyArray1::from_vec(py, row))
    }
    /// Agent `i`'s last plan: `control`, planned `trajectory` `(T, 4)`, `predictions`
    /// (agent id -> `(T, 4)`), `diagnostics` and `status`; None before the first step.
    fn last_plan<'py>(
        &self,
        py: Python<'py>,
        i: usize,
    ) -> PyResult<Option<Bound<'py, pyo3::types::PyDict>>> {
        let id = self.agent(i)?;
        let sim = self.lock();
        let Some(p) = sim.last_plan(id) else {
            return Ok(None);
        };
        let d = pyo3::types::PyDict::new(py);
        d.set_item("control", json_to_py(py, &p.control)?)?;
        d.set_item("trajectory", states_array(py, &p.trajectory)?)?;
        let preds = pyo3::types::PyDict::new(py);
        for pr in &p.predictions {
            preds.set_item(pr.agent.0, states_array(py, &pr.states)?)?;
        }
        d.set_item("predictions", preds)?;
        let diag = pyo3::types::PyDict::new(py);
        for (k, v) in &p.diagnostics {
            diag.set_item(*k, *v)?;
        }
        d.set_item("diagnostics", diag)?;
        d.set_item("status", p.status.as_deref())?;
        Ok(Some(d))
    }
    fn __repr__(&self) -> String {
        let sim = self.lock();
        format!(
            "Simulation({:?}, {} agents, step {}{})",
            self.scene.name,
            self.scene.agents.len(),
            sim.world().step,
            sim.end_reason()
                .map(|r| format!(", ended: {}", r.name()))
                .unwrap_or_default()
        )
    }
}
