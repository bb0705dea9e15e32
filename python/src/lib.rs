//! `tandem._tandem`: the extension module under `import tandem`. A thin shell over
//! [`tandem_lab`], as the command line is: a scene, an episode of it, its report.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};

use pyo3::create_exception;
use pyo3::exceptions::PyException;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use tandem_cosim::{CalibrationSet, EpisodeConfig, EpisodeResult, SafetyMode, Setup};
use tandem_lab::merge::Sweep;
use tandem_lab::shard::Shard;
use tandem_lab::sweep::Row;
use tandem_lab::{EpisodeReport, Files, LabError};

mod session;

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

/// Asks a sweep to stop once Python has been interrupted (Ctrl-C).
#[derive(Default)]
struct Interrupt(AtomicBool);

impl tandem_lab::Watch for Interrupt {
    fn stop_asked(&self) -> bool {
        self.0.load(Ordering::Relaxed)
    }
}

/// Runs `sweep` on a thread of its own, without the GIL, while this thread looks for a
/// pending signal every 50 ms: on Ctrl-C the sweep is asked to stop (it ends after the
/// episodes under way) and Python's `KeyboardInterrupt` is raised.
fn interruptible<T: Send>(
    py: Python<'_>,
    sweep: impl FnOnce(&Interrupt) -> Result<T, LabError> + Send,
) -> PyResult<T> {
    let interrupt = Interrupt::default();
    std::thread::scope(|scope| {
        let worker = scope.spawn(|| sweep(&interrupt));
        while !worker.is_finished() {
            py.detach(|| std::thread::sleep(std::time::Duration::from_millis(50)));
            if let Err(signal) = py.check_signals() {
                interrupt.0.store(true, Ordering::Relaxed);
                let _ = py.detach(|| worker.join());
                return Err(signal);
            }
        }
        match py.detach(|| worker.join()) {
            Ok(result) => result.map_err(error),
            Err(_) => Err(TandemError::new_err("the sweep failed unexpectedly")),
        }
    })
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

    /// An episode's setup and configuration from the command line's names.
    fn configure(
        &self,
        worker_name: &str,
        planner_name: &str,
        seed: u64,
        safety: Option<&str>,
        warm_up: u64,
    ) -> Result<(Arc<Setup>, EpisodeConfig), LabError> {
        tandem_lab::check_seed(seed)?;
        let worker = tandem_lab::worker(&self.path, worker_name)?;
        let planner = tandem_lab::planner(planner_name)?;
        let mode = safety
            .map(tandem_lab::safety_mode)
            .transpose()?
            .unwrap_or(self.mode);
        let setup = self.setup(mode)?;
        let earlier = self.earlier(&setup, worker_name, mode, warm_up)?;
        Ok((
            setup,
            EpisodeConfig::new(worker, planner, seed).after(earlier),
        ))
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
            let (setup, cfg) = self.configure(worker, planner, seed, safety, warm_up)?;
            let r = tandem_lab::episode(&setup, &cfg, files)?;
            Episode::of(&r, &setup).map_err(|e| LabError::file(&self.path, e))
        })
        .map_err(error)
    }

    /// An episode stepped one decision point at a time: at each, the caller chooses what the
    /// idle robot starts (`Session.choose`); the planner still plans what the person is
    /// shown, and its own choice is in the point (`planned`).
    #[pyo3(signature = (worker = "efficient", planner = "robust", seed = 0, safety = None,
                        warm_up = tandem_lab::WARM_UP_CYCLES))]
    fn session(
        &self,
        py: Python<'_>,
        worker: &str,
        planner: &str,
        seed: u64,
        safety: Option<&str>,
        warm_up: u64,
    ) -> PyResult<session::Session> {
        let (setup, cfg) = py
            .detach(|| self.configure(worker, planner, seed, safety, warm_up))
            .map_err(error)?;
        session::Session::start(py, setup, cfg)
    }

    /// The task's actions' names, by index (the indices `Session` points use).
    #[getter]
    fn actions(&self) -> Vec<String> {
        let setup = self.setup(self.mode).ok();
        setup.map_or_else(Vec::new, |s| {
            s.tree
                .ids()
                .map(|a| s.tree.action(a).name.clone())
                .collect()
        })
    }

    /// How many robots the scene has.
    #[getter]
    fn robots(&self) -> usize {
        self.setup(self.mode).map_or(0, |s| s.robots.len())
    }

    fn __repr__(&self) -> String {
        format!("Scene.load({:?})", self.path.display().to_string())
    }
}

/// An episode's result: `to_dict()` is what `tandem run --json` prints.
#[pyclass(frozen, module = "tandem")]
#[derive(Clone)]
struct Episode {
    completed: bool,
    completion_s: f64,
    json: String,
}

impl Episode {
    fn of(r: &EpisodeResult, setup: &Setup) -> serde_json::Result<Episode> {
        Ok(Episode {
            completed: r.completed,
            completion_s: r.completion_s,
            json: serde_json::to_string(&EpisodeReport::new(r, setup, false))?,
        })
    }
}

#[pymethods]
impl Episode {
    /// Whether every action was done before the time limit.
    #[getter]
    fn completed(&self) -> bool {
        self.completed
    }

    /// When the last action ended, s (if incomplete: when the episode ended: the time limit,
    /// a stop, or the simulated person stuck).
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
    let count = tandem_lab::fit::stroke_count(strokes).map_err(|_| {
        TandemError::new_err(format!(
            "strokes={strokes:?}: expected \"auto\" or a number of strokes ≥ 1"
        ))
    })?;
    let extraction = py
        .detach(|| tandem_human::extract::extract(&t, &x, &y, count))
        .map_err(|e| TandemError::new_err(e.to_string()))?;
    let report = tandem_lab::fit::TrialReport::new(trial, &extraction);
    let text = serde_json::to_string(&report).map_err(|e| TandemError::new_err(e.to_string()))?;
    dict_of(py, &text)
}

/// A random assembly line on the desk, as `tandem scene generate` writes it: a self-contained
/// scene folder `out` (scene file, the UR5's description, demonstrations). Returns the scene
/// file's path.
#[pyfunction]
#[pyo3(signature = (actions, out, robots = 1, seed = 0))]
fn generate(
    py: Python<'_>,
    actions: usize,
    out: PathBuf,
    robots: usize,
    seed: u64,
) -> PyResult<PathBuf> {
    let request = tandem_lab::generate::Request {
        actions,
        robots,
        seed,
        out: &out,
    };
    py.detach(|| tandem_lab::generate::generate(request, &mut |_, _| {}))
        .map(|g| g.scene)
        .map_err(error)
}

/// `shard` ("I/N") as a shard, the whole sweep when None; a shard must write its rows.
fn shard_of(shard: Option<&str>, csv: Option<&Path>) -> Result<Shard, LabError> {
    let shard = shard.map_or(Ok(Shard::ALL), Shard::parse)?;
    if shard != Shard::ALL && csv.is_none() {
        return Err(LabError::Option(
            "shard= needs csv=: a shard writes its rows for tandem.merge".into(),
        ));
    }
    Ok(shard)
}

/// A compare sweep of the scene, as `tandem compare` runs it: every preset worker × planner
/// over seeds 0 to `seeds` − 1, each worker's episodes after `warm_up` earlier cycles.
/// `csv`: also write every episode as a CSV row; with `shard` ("I/N"), run only that shard's
/// episodes and write them as a shard file for `tandem.merge` (or `tandem merge`).
#[pyfunction]
#[pyo3(signature = (scene, seeds = 100, warm_up = tandem_lab::WARM_UP_CYCLES, safety = None,
                    shard = None, csv = None))]
fn compare(
    py: Python<'_>,
    scene: PyRef<'_, Scene>,
    seeds: u64,
    warm_up: u64,
    safety: Option<&str>,
    shard: Option<&str>,
    csv: Option<PathBuf>,
) -> PyResult<Comparison> {
    let scene: &Scene = &scene;
    interruptible(py, |interrupt| {
        use tandem_lab::compare::{check_seeds, identity, sweep};
        check_seeds(seeds)?;
        let shard = shard_of(shard, csv.as_deref())?;
        let mode = safety
            .map(tandem_lab::safety_mode)
            .transpose()?
            .unwrap_or(scene.mode);
        let setup = scene.setup(mode)?;
        let (_, rows) = sweep(&setup, seeds, warm_up, shard, interrupt)?;
        if let Some(path) = &csv {
            let id = identity(&scene.path, &setup, seeds, warm_up)?;
            let (kind, lines) = (tandem_lab::compare::SHARD_KIND, Row::shard_lines(&rows));
            tandem_lab::shard::write(path, kind, &id, shard, &Row::header(), &lines)?;
        }
        Comparison::of(&rows).map_err(|e| LabError::file(&scene.path, e))
    })
}

/// Shard files of one compare or tune sweep (written with `shard=` and `csv=`, here or by the
/// command line) put back together: the `Comparison` or the `Tuning` the whole sweep gives.
#[pyfunction]
fn merge(py: Python<'_>, files: Vec<PathBuf>) -> PyResult<Py<PyAny>> {
    let (_, sweep) = py
        .detach(|| tandem_lab::merge::merge(&files))
        .map_err(error)?;
    let written = |e: serde_json::Error| TandemError::new_err(format!("writing the results: {e}"));
    Ok(match sweep {
        Sweep::Compare { rows, .. } => {
            Py::new(py, Comparison::of(&rows).map_err(written)?)?.into_any()
        }
        Sweep::Tune { runs, .. } => Py::new(py, Tuning::of(&runs).map_err(written)?)?.into_any(),
    })
}

/// A tune sweep of the scene, as `tandem tune` runs it: the robot's actions alone at each of
/// `speed_scales` and, with `episodes` = N, N seeded episodes of `worker` and `planner` at each
/// scale (`safety` instead of the scene's mode, each scale's episodes after `warm_up` earlier
/// cycles at that speed). `csv`, `shard`: as `compare`'s (a shard runs every N-th scale).
#[pyfunction]
#[pyo3(signature = (scene, speed_scales, episodes = None, worker = "efficient",
                    planner = "robust", safety = None, warm_up = tandem_lab::WARM_UP_CYCLES,
                    shard = None, csv = None))]
#[allow(clippy::too_many_arguments)]
fn tune(
    py: Python<'_>,
    scene: PyRef<'_, Scene>,
    speed_scales: Vec<f64>,
    episodes: Option<u64>,
    worker: &str,
    planner: &str,
    safety: Option<&str>,
    warm_up: u64,
    shard: Option<&str>,
    csv: Option<PathBuf>,
) -> PyResult<Tuning> {
    let scene: &Scene = &scene;
    let path = scene.path.clone();
    interruptible(py, |interrupt| {
        let episodes = match episodes {
            Some(n) => Some(tandem_lab::tune::EpisodeRequest {
                n,
                worker: tandem_lab::worker(&path, worker)?,
                worker_name: worker.to_string(),
                planner: tandem_lab::planner(planner)?,
                safety: safety.map(tandem_lab::safety_mode).transpose()?,
                warm_up,
            }),
            None => None,
        };
        let request = tandem_lab::tune::Request {
            scales: &speed_scales,
            episodes,
            shard: shard_of(shard, csv.as_deref())?,
        };
        // The loaded scene's setup under the episodes' mode (what its runs use too).
        let setup = match &request.episodes {
            Some(e) => Some(scene.setup(e.safety.unwrap_or(scene.mode))?),
            None => None,
        };
        let jobs = tandem_lab::tune::tune(&path, &request, setup.as_deref(), interrupt)?;
        if let Some(out) = &csv {
            use tandem_lab::tune::{Run, ROW_HEADER, SHARD_KIND};
            let (id, rows) = (request.identity(&path)?, Run::shard_lines(&jobs)?);
            tandem_lab::shard::write(out, SHARD_KIND, &id, request.shard, ROW_HEADER, &rows)?;
        }
        let runs: Vec<tandem_lab::tune::Run> = jobs.into_iter().map(|(_, run)| run).collect();
        Tuning::of(&runs).map_err(|e| LabError::Option(format!("writing the results: {e}")))
    })
}

/// A tune sweep's result: `to_dict()` is what `tandem tune --json` prints.
#[pyclass(frozen, module = "tandem")]
struct Tuning {
    json: String,
    /// One row per speed scale and robot action, as JSON.
    rows: String,
}

impl Tuning {
    fn of(runs: &[tandem_lab::tune::Run]) -> serde_json::Result<Tuning> {
        use serde_json::{json, Map, Value};
        let mut rows = Vec::new();
        for run in runs {
            let episodes = match &run.episodes {
                Some(e) => serde_json::to_value(e)?,
                None => Value::Null,
            };
            let actions = run
                .actions
                .iter()
                .map(serde_json::to_value)
                .collect::<Result<Vec<Value>, _>>()?;
            // A scale whose robot has no actions is still a row: its episodes.
            let actions = if actions.is_empty() {
                vec![Value::Object(Map::new())]
            } else {
                actions
            };
            for action in actions {
                let mut row = Map::new();
                row.insert("speed_scale".into(), json!(run.speed_scale));
                if let Value::Object(a) = action {
                    row.extend(a);
                }
                if let Value::Object(e) = &episodes {
                    row.extend(e.iter().map(|(k, v)| (format!("episodes_{k}"), v.clone())));
                }
                rows.push(Value::Object(row));
            }
        }
        Ok(Tuning {
            json: serde_json::to_string(&tandem_lab::tune::Runs { runs })?,
            rows: serde_json::to_string(&rows)?,
        })
    }
}

#[pymethods]
impl Tuning {
    /// The sweep as a dict: `{"runs": [...]}`, one run per speed scale.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        dict_of(py, &self.json)
    }

    /// One row per speed scale and robot action (pandas must be installed): the scale, the
    /// action's figures and, when there were episodes, the scale's episode figures as
    /// `episodes_*` columns.
    fn to_dataframe<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        dataframe(py, &self.rows, "Tuning")
    }
}

/// A compare sweep's result: `rows` (one dict per episode: the CSV's columns but the job index,
/// which is the row's place) and `summary`
/// (what `tandem compare --json` prints).
#[pyclass(frozen, module = "tandem")]
struct Comparison {
    rows: String,
    summary: String,
}

impl Comparison {
    /// The rows and their statistics (a shard's: of its own rows).
    fn of(rows: &[Row]) -> serde_json::Result<Comparison> {
        Ok(Comparison {
            rows: serde_json::to_string(rows)?,
            summary: serde_json::to_string(&tandem_lab::stats::summarise(rows))?,
        })
    }
}

#[pymethods]
impl Comparison {
    /// One dict per episode, in the sweep's order (worker × planner × seed).
    #[getter]
    fn rows<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        loads(py, &self.rows)
    }

    /// The cells, the paired differences and the calibration: `tandem compare --json`.
    #[getter]
    fn summary<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        dict_of(py, &self.summary)
    }

    /// The rows as a pandas DataFrame (pandas must be installed).
    fn to_dataframe<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        dataframe(py, &self.rows, "Comparison")
    }
}

/// `json.loads(text)`.
fn loads<'py>(py: Python<'py>, text: &str) -> PyResult<Bound<'py, PyAny>> {
    py.import("json")?.call_method1("loads", (text,))
}

/// The rows (a JSON list of objects) as a pandas DataFrame; `class` names whose
/// `to_dataframe` asks, should pandas be missing.
fn dataframe<'py>(py: Python<'py>, rows: &str, class: &str) -> PyResult<Bound<'py, PyAny>> {
    let pandas = py.import("pandas").map_err(|_| {
        pyo3::exceptions::PyImportError::new_err(format!(
            "{class}.to_dataframe needs pandas: pip install pandas"
        ))
    })?;
    pandas.call_method1("DataFrame", (loads(py, rows)?,))
}

/// `json.loads(text)`, which is a dict.
fn dict_of<'py>(py: Python<'py>, text: &str) -> PyResult<Bound<'py, PyDict>> {
    loads(py, text)?.cast_into::<PyDict>().map_err(Into::into)
}

#[pymodule]
fn _tandem(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Scene>()?;
    m.add_class::<Episode>()?;
    m.add_class::<session::Session>()?;
    m.add_function(wrap_pyfunction!(fit, m)?)?;
    m.add_function(wrap_pyfunction!(compare, m)?)?;
    m.add_function(wrap_pyfunction!(generate, m)?)?;
    m.add_function(wrap_pyfunction!(tune, m)?)?;
    m.add_function(wrap_pyfunction!(merge, m)?)?;
    m.add_class::<Tuning>()?;
    m.add_class::<Comparison>()?;
    m.add("TandemError", m.py().get_type::<TandemError>())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("TIME_LIMIT_S", tandem_cosim::TIME_LIMIT_S)?;
    Ok(())
}
