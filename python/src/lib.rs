//! `tandem._tandem`: the extension module under `import tandem`. A thin shell over
//! [`tandem_lab`], as the command line is: a scene, an episode of it, its report.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

use pyo3::create_exception;
use pyo3::exceptions::PyException;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use tandem_cosim::{CalibrationSet, EpisodeConfig, SafetyMode, Setup};
use tandem_lab::{EpisodeReport, Files, LabError};

create_exception!(
    _tandem,
    TandemError,
    PyException,
    "What Tandem cannot use (a scene, a name, a seed, a file): the message names what and where, \
     as the command line's one-line errors do."
);

fn error(e: LabError) -> PyErr {
    TandemError::new_err(e.to_string())
}

/// The earlier cycles' scores, by worker, safety mode and number of cycles.
type EarlierKey = (String, SafetyMode, u64);

/// A scene file, loaded: its task, its physical scene and its human model.
///
/// Loading does the work every episode of the scene shares (the fit of the nominal human
/// model, the robots' stopping tests, the safety forecast); `run` reuses it, and the line's
/// earlier cycles per worker and safety mode.
#[pyclass(frozen, module = "tandem")]
struct Scene {
    path: PathBuf,
    /// The scene's own safety mode, and a setup per mode asked for.
    mode: SafetyMode,
    setups: Mutex<HashMap<SafetyMode, Arc<Setup>>>,
    earlier: Mutex<HashMap<EarlierKey, Arc<CalibrationSet>>>,
}

impl Scene {
    fn setup(&self, mode: SafetyMode) -> Result<Arc<Setup>, LabError> {
        let mut setups = self.setups.lock().unwrap_or_else(|p| p.into_inner());
        if let Some(s) = setups.get(&mode) {
            return Ok(s.clone());
        }
        let s = Arc::new(tandem_lab::setup(&self.path, Some(mode))?);
        setups.insert(mode, s.clone());
        Ok(s)
    }

    fn earlier(
        &self,
        setup: &Setup,
        worker_name: &str,
        mode: SafetyMode,
        cycles: u64,
    ) -> Result<Arc<CalibrationSet>, LabError> {
        let key = (worker_name.to_string(), mode, cycles);
        if let Some(e) = self
            .earlier
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .get(&key)
        {
            return Ok(e.clone());
        }
        let worker = tandem_lab::worker(&self.path, worker_name)?;
        let e = tandem_lab::earlier_cycles(setup, &worker, cycles)?;
        self.earlier
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .insert(key, e.clone());
        Ok(e)
    }

    /// One episode, as `tandem run --json` reports it.
    #[allow(clippy::too_many_arguments)]
    fn episode(
        &self,
        worker_name: &str,
        planner_name: &str,
        seed: u64,
        safety: Option<&str>,
        warm_up: u64,
        files: Files,
    ) -> Result<Episode, LabError> {
        tandem_lab::check_seed(seed)?;
        let worker = tandem_lab::worker(&self.path, worker_name)?;
        let planner = tandem_lab::planner(planner_name)?;
        let mode = safety
            .map(tandem_lab::safety_mode)
            .transpose()?
            .unwrap_or(self.mode);
        let setup = self.setup(mode)?;
        let earlier = self.earlier(&setup, worker_name, mode, warm_up)?;
        let cfg = EpisodeConfig::new(worker, planner, seed).after(earlier);
        let r = tandem_lab::episode(&setup, &cfg, files)?;
        let report = EpisodeReport::new(&r, &setup, false);
        Ok(Episode {
            completed: r.completed,
            completion_s: r.completion_s,
            json: serde_json::to_string(&report).map_err(|e| LabError::file(&self.path, e))?,
        })
    }
}

#[pymethods]
impl Scene {
    /// Loads the scene file at `path` (a clear `TandemError` if it cannot).
    #[staticmethod]
    fn load(py: Python<'_>, path: PathBuf) -> PyResult<Scene> {
        let setup = py
            .detach(|| tandem_lab::setup(&path, None))
            .map_err(error)?;
        let mode = setup.safety.mode;
        Ok(Scene {
            path,
            mode,
            setups: Mutex::new(HashMap::from([(mode, Arc::new(setup))])),
            earlier: Mutex::new(HashMap::new()),
        })
    }

    /// The scene file's path.
    #[getter]
    fn path(&self) -> &Path {
        &self.path
    }

    /// One episode: `worker` (a preset or one of the scene's), `planner`, `seed`, `safety`
    /// (`"ssm"`, `"pfl"` or `"off"`; the scene's mode when None), `warm_up` (the line's
    /// earlier cycles the calibration starts from), and files to write: `record` (rerun
    /// `.rrd`), `trace` (CSV), `percepts` (the percept log for `tandem replay`).
    #[pyo3(signature = (worker = "efficient", planner = "robust", seed = 0, safety = None,
                        warm_up = tandem_lab::WARM_UP_CYCLES, record = None, trace = None,
                        percepts = None))]
    #[allow(clippy::too_many_arguments)]
    fn run(
        &self,
        py: Python<'_>,
        worker: &str,
        planner: &str,
        seed: u64,
        safety: Option<&str>,
        warm_up: u64,
        record: Option<PathBuf>,
        trace: Option<PathBuf>,
        percepts: Option<PathBuf>,
    ) -> PyResult<Episode> {
        py.detach(|| {
            let files = Files {
                record: record.as_deref(),
                trace: trace.as_deref(),
                percepts: percepts.as_deref().map(|p| (p, self.path.as_path())),
            };
            self.episode(worker, planner, seed, safety, warm_up, files)
        })
        .map_err(error)
    }

    fn __repr__(&self) -> String {
        format!("Scene.load({:?})", self.path.display().to_string())
    }
}

/// An episode's result: `to_dict()` is what `tandem run --json` prints.
#[pyclass(frozen, module = "tandem")]
struct Episode {
    completed: bool,
    completion_s: f64,
    json: String,
}

#[pymethods]
impl Episode {
    /// Whether every action was done before the time limit.
    #[getter]
    fn completed(&self) -> bool {
        self.completed
    }

    /// When the last action ended, s (the time limit if incomplete).
    #[getter]
    fn completion_s(&self) -> f64 {
        self.completion_s
    }

    /// The episode as `tandem run --json` prints it.
    fn to_json(&self) -> &str {
        &self.json
    }

    /// The episode as a dict: `json.loads` of [`Episode::to_json`].
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        dict_of(py, &self.json)
    }

    fn __repr__(&self) -> String {
        let state = if self.completed {
            "completed"
        } else {
            "incomplete"
        };
        format!("<tandem.Episode {state} in {:.2} s>", self.completion_s)
    }
}

/// The planar strokes of the kinematic theory extracted from one recorded movement: times `t`
/// (s, increasing) and positions `x`, `y` (m), any sequences of numbers (numpy arrays too);
/// `strokes`: `"auto"` or how many. The dict is one trial of `tandem fit --per-trial --json`.
#[pyfunction]
#[pyo3(signature = (t, x, y, strokes = "auto", trial = "0"))]
fn fit<'py>(
    py: Python<'py>,
    t: Vec<f64>,
    x: Vec<f64>,
    y: Vec<f64>,
    strokes: &str,
    trial: &str,
) -> PyResult<Bound<'py, PyDict>> {
    let count = tandem_lab::fit::stroke_count(strokes).map_err(error)?;
    let extraction = py
        .detach(|| tandem_human::extract::extract(&t, &x, &y, count))
        .map_err(|e| TandemError::new_err(e.to_string()))?;
    let report = tandem_lab::fit::TrialReport::new(trial, &extraction);
    let text = serde_json::to_string(&report).map_err(|e| TandemError::new_err(e.to_string()))?;
    dict_of(py, &text)
}

/// `json.loads(text)`, which is a dict.
fn dict_of<'py>(py: Python<'py>, text: &str) -> PyResult<Bound<'py, PyDict>> {
    let json = py.import("json")?;
    json.call_method1("loads", (text,))?
        .cast_into::<PyDict>()
        .map_err(Into::into)
}

#[pymodule]
fn _tandem(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Scene>()?;
    m.add_class::<Episode>()?;
    m.add_function(wrap_pyfunction!(fit, m)?)?;
    m.add("TandemError", m.py().get_type::<TandemError>())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
