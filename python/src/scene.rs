//! `ipgsim.Scene` and `ipgsim.sample`.

use std::path::PathBuf;
use std::sync::Arc;

use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use ipgsim::geometry::Shape;

use crate::errors;

/// A scene: map, zones, agents and settings, checked on loading.
#[pyclass(module = "ipgsim", frozen)]
pub struct Scene {
    pub(crate) inner: Arc<ipgsim::Scene>,
}

pub(crate) fn registry(plugins: &[String]) -> PyResult<ipgsim::Registry> {
    let mut r = ipgsim::Registry::from_env()
        .map_err(|e| errors::SceneError::new_err(format!("IPGSIM_PLUGIN_PATH: {e}")))?;
    for p in plugins {
        r.load_plugin(p)
            .map_err(|e| errors::SceneError::new_err(format!("{p}: {e}")))?;
    }
    Ok(r)
}

pub(crate) fn load(
    path_or_builtin: &str,
    plugins: &[String],
    steps: Option<u64>,
) -> PyResult<ipgsim::Scene> {
    let reg = registry(plugins)?;
    let mut s = ipgsim::Scene::load_with(path_or_builtin, &reg).map_err(errors::scene)?;
    if let Some(n) = steps {
        s.set_max_steps(n).map_err(errors::scene)?;
    }
    Ok(s)
}

fn shape_dict<'py>(py: Python<'py>, shape: &Shape) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    match shape {
        Shape::Circle { center, radius } => {
            d.set_item("shape", "circle")?;
            d.set_item("center", center.to_vec())?;
            d.set_item("radius", *radius)?;
        }
        Shape::Rectangle {
            center,
            size,
            angle,
        } => {
            d.set_item("shape", "rectangle")?;
            d.set_item("center", center.to_vec())?;
            d.set_item("size", size.to_vec())?;
            d.set_item("angle", *angle)?;
        }
        Shape::Polygon { vertices } => {
            d.set_item("shape", "polygon")?;
            d.set_item(
                "vertices",
                vertices.iter().map(|v| v.to_vec()).collect::<Vec<_>>(),
            )?;
        }
    }
    Ok(d)
}

#[pymethods]
impl Scene {
    /// Loads a scene file or a built-in scene by name. `plugins`: plugin libraries to
    /// load first; `steps`: override `max_steps`. Raises `SceneError` with
    /// file:line:column on any problem.
    #[staticmethod]
    #[pyo3(signature = (path_or_builtin, *, plugins = Vec::new(), steps = None))]
    fn load(path_or_builtin: &str, plugins: Vec<String>, steps: Option<u64>) -> PyResult<Self> {
        Ok(Self {
            inner: Arc::new(load(path_or_builtin, &plugins, steps)?),
        })
    }

    /// A scene from YAML text; `origin` names it in error messages, `dir` is where its
    /// relative paths (profiles, plugins) are looked up.
    #[staticmethod]
    #[pyo3(signature = (text, *, origin = "<string>", dir = None))]
    fn from_yaml(text: &str, origin: &str, dir: Option<PathBuf>) -> PyResult<Self> {
        let s = ipgsim::Scene::from_yaml(text, origin, dir.as_deref()).map_err(errors::scene)?;
        Ok(Self { inner: Arc::new(s) })
    }

    /// Its name.
    #[getter]
    fn name(&self) -> String {
        self.inner.name.clone()
    }
    /// Its description, if any.
    #[getter]
    fn description(&self) -> Option<String> {
        self.inner.description.clone()
    }
    /// Where it came from (a path or `builtin:NAME`).
    #[getter]
    fn source(&self) -> String {
        self.inner.source.clone()
    }
    /// Step length (s).
    #[getter]
    fn dt(&self) -> f64 {
        self.inner.settings.dt
    }
    /// Episode length (steps).
    #[getter]
    fn max_steps(&self) -> u64 {
        self.inner.settings.max_steps
    }
    /// The episode seed.
    #[getter]
    fn seed(&self) -> u64 {
        self.inner.seed
    }
    /// The boundary as `(x_min, y_min, x_max, y_max)` (m).
    #[getter]
    fn boundary(&self) -> (f64, f64, f64, f64) {
        let b = &self.inner.map.boundary;
        (b.min[0], b.min[1], b.max[0], b.max[1])
    }
    /// The obstacles, as dicts (`shape`, and `center`/`radius`, `center`/`size`/`angle`
    /// or `vertices`; `name` when named).
    #[getter]
    fn obstacles<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let l = PyList::empty(py);
        for o in self.inner.map.obstacles() {
            let d = shape_dict(py, o.shape())?;
            if let Some(n) = &o.name {
                d.set_item("name", n)?;
            }
            l.append(d)?;
        }
        Ok(l)
    }
    /// The zones: name -> `(x_min, y_min, x_max, y_max)`.
    #[getter]
    fn zones<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for (k, b) in &self.inner.zones {
            d.set_item(k, (b.min[0], b.min[1], b.max[0], b.max[1]))?;
        }
        Ok(d)
    }
    /// The agents, as dicts: `name`, `planner`, `profile`, `radius`, `dynamics`,
    /// `limits`, `start` `(x, y, theta, v)`, `goal` `(x, y)`, `goal_tolerance`.
    #[getter]
    fn agents<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let l = PyList::empty(py);
        for a in &self.inner.agents {
            let d = PyDict::new(py);
            let s = &a.spec;
            d.set_item("name", &s.name)?;
            d.set_item("planner", a.planner_type())?;
            d.set_item("profile", a.profile.clone())?;
            d.set_item("radius", s.radius)?;
            d.set_item("dynamics", s.dynamics.name())?;
            let lim = PyDict::new(py);
            lim.set_item("v_min", s.limits.v_min)?;
            lim.set_item("v_max", s.limits.v_max)?;
            lim.set_item("a_max", s.limits.a_max)?;
            lim.set_item("w_max", s.limits.w_max)?;
            d.set_item("limits", lim)?;
            d.set_item("start", (a.start.x, a.start.y, a.start.theta, a.start.v))?;
            d.set_item("goal", (s.goal.position[0], s.goal.position[1]))?;
            d.set_item("goal_tolerance", s.goal.tolerance)?;
            l.append(d)?;
        }
        Ok(l)
    }
    /// A random interactive configuration of this scene (see `ipgsim.sample`).
    #[pyo3(signature = (seed, *, mix = Vec::new(), agents = None, ablate = Vec::new()))]
    fn sample(
        &self,
        seed: u64,
        mix: Vec<String>,
        agents: Option<usize>,
        ablate: Vec<String>,
    ) -> PyResult<Self> {
        let spec = ipgsim::eval::SampleSpec {
            mix,
            agents,
            ablate,
        };
        let file = ipgsim::eval::sample(&self.inner, &spec, seed).map_err(errors::scene)?;
        let s = self
            .inner
            .variant(&file, &format!("{}#seed{seed}", self.inner.source))
            .map_err(errors::scene)?;
        Ok(Self { inner: Arc::new(s) })
    }
    /// The scene as YAML (what `ipgsim sample` writes).
    fn to_yaml(&self) -> PyResult<String> {
        self.inner.file.to_yaml().map_err(errors::scene)
    }
    /// Starts an episode.
    fn simulation(&self) -> PyResult<crate::simulation::Simulation> {
        crate::simulation::Simulation::of(&self.inner)
    }
    fn __repr__(&self) -> String {
        format!(
            "Scene({:?}, {} agents, {} obstacles)",
            self.inner.name,
            self.inner.agents.len(),
            self.inner.map.obstacles().len()
        )
    }
}

/// `ipgsim sample`: a random interactive configuration of `scene` (a built-in name or a
/// file) as scene YAML, written to `out` too when given. `mix`: agent profiles given to
/// the sampled agents in order, cycling; `agents`: how many; `ablate`: strategies switched
/// off; `steps`: override `max_steps`.
#[pyfunction]
#[pyo3(signature = (scene, seed, *, mix = Vec::new(), agents = None, ablate = Vec::new(), steps = None, out = None, plugins = Vec::new()))]
#[allow(clippy::too_many_arguments)]
pub fn sample(
    scene: &str,
    seed: u64,
    mix: Vec<String>,
    agents: Option<usize>,
    ablate: Vec<String>,
    steps: Option<u64>,
    out: Option<PathBuf>,
    plugins: Vec<String>,
) -> PyResult<String> {
    let s = load(scene, &plugins, steps)?;
    let spec = ipgsim::eval::SampleSpec {
        mix,
        agents,
        ablate,
    };
    let yaml = ipgsim::eval::sample::sampled_yaml(&s, scene, &spec, seed).map_err(errors::scene)?;
    if let Some(path) = out {
        ipgsim::fsio::write_atomic(&path, yaml.as_bytes()).map_err(|e| {
            pyo3::exceptions::PyOSError::new_err(format!("{}: {e}", path.display()))
        })?;
    }
    Ok(yaml)
}

/// The built-in scenes' names.
#[pyfunction]
pub fn builtin_scenes() -> Vec<&'static str> {
    ipgsim::builtin::SCENARIOS.iter().map(|(n, _)| *n).collect()
}

/// The built-in agent profiles' names.
#[pyfunction]
pub fn builtin_profiles() -> Vec<&'static str> {
    ipgsim::builtin::PROFILES.iter().map(|(n, _)| *n).collect()
}
