//! One episode from what a user names: a scene, a worker, a planner, a seed, a safety mode
//! and the line's earlier cycles; and what it writes besides its result.

use std::path::Path;
use std::sync::Arc;

use tandem_cosim::replay::PerceptLog;
use tandem_cosim::{
    run_logged, run_recorded, CalibrationSet, EpisodeConfig, EpisodeResult, NoRecorder, Planner,
    Recorder, SafetyMode, Setup, Tee, WARM_UP_SEEDS,
};
use tandem_human::worker::{workers_from_toml, WorkerProfile};
use tandem_rerun::RerunRecorder;

use crate::trace::Trace;
use crate::LabError;

/// A worker by name: a preset, or one the scene describes under `[workers.NAME]`.
pub fn worker(scene: &Path, name: &str) -> Result<WorkerProfile, LabError> {
    if let Some(w) = WorkerProfile::named(name) {
        return Ok(w);
    }
    let text = std::fs::read_to_string(scene).map_err(|e| LabError::file(scene, e))?;
    let custom = workers_from_toml(&text).map_err(|e| LabError::file(scene, e))?;
    custom.get(name).cloned().ok_or_else(|| {
        let mut known: Vec<String> = WorkerProfile::PRESETS.map(String::from).to_vec();
        known.extend(custom.keys().cloned());
        LabError::UnknownWorker {
            name: name.to_string(),
            known: known.join(", "),
        }
    })
}

/// A planner by name.
pub fn planner(name: &str) -> Result<Planner, LabError> {
    Planner::named(name).ok_or_else(|| LabError::UnknownPlanner(name.to_string()))
}

/// A safety mode by name.
pub fn safety_mode(name: &str) -> Result<SafetyMode, LabError> {
    SafetyMode::named(name).ok_or_else(|| LabError::UnknownSafetyMode(name.to_string()))
}

/// The scene's setup, with `safety` instead of its safety mode when given.
pub fn setup(scene: &Path, safety: Option<SafetyMode>) -> Result<Setup, LabError> {
    let mut setup = Setup::load(scene)?;
    if let Some(mode) = safety {
        setup.set_safety_mode(mode)?;
    }
    Ok(setup)
}

/// How many earlier cycles of the line each episode's calibration starts from, unless asked
/// otherwise.
pub const WARM_UP_CYCLES: u64 = 10;

/// The calibration scores of `cycles` earlier cycles of `worker` at this line
/// ([`tandem_cosim::warm_up`]), run by the robust planner, the one that reads them; every
/// planner's episodes of the worker start from the same scores.
pub fn earlier_cycles(
    setup: &Setup,
    worker: &WorkerProfile,
    cycles: u64,
) -> Result<Arc<CalibrationSet>, LabError> {
    let cfg = EpisodeConfig::new(worker.clone(), Planner::Robust, 0);
    tandem_cosim::warm_up(setup, &cfg, cycles)
        .map_err(|source| LabError::EarlierCycles { cycles, source })
}

/// An episode's seed: below [`WARM_UP_SEEDS`], where the earlier cycles' begin (an episode
/// on one of theirs would be calibrated on itself).
pub fn check_seed(seed: u64) -> Result<(), LabError> {
    if seed >= WARM_UP_SEEDS {
        return Err(LabError::SeedTaken(seed));
    }
    Ok(())
}

/// What an episode writes besides its result.
#[derive(Debug, Clone, Copy, Default)]
pub struct Files<'a> {
    /// A recording for the rerun viewer (`.rrd`).
    pub record: Option<&'a Path>,
    /// One CSV row per physics step of what safety saw and did.
    pub trace: Option<&'a Path>,
    /// The percept log, and the scene it names in its header.
    pub percepts: Option<(&'a Path, &'a Path)>,
}

/// Runs one episode, writing `files`.
pub fn episode(
    setup: &Setup,
    cfg: &EpisodeConfig,
    files: Files,
) -> Result<EpisodeResult, LabError> {
    let mut recording = match files.record {
        Some(path) => Some(RerunRecorder::to_file(path).map_err(|e| LabError::file(path, e))?),
        None => None,
    };
    let mut tracing = match files.trace {
        Some(path) => {
            let file = std::fs::File::create(path).map_err(|e| LabError::file(path, e))?;
            Some(Trace::new(std::io::BufWriter::new(file)))
        }
        None => None,
    };
    let (mut none_a, mut none_b) = (NoRecorder, NoRecorder);
    let a: &mut dyn Recorder = match recording.as_mut() {
        Some(r) => r,
        None => &mut none_a,
    };
    let b: &mut dyn Recorder = match tracing.as_mut() {
        Some(t) => t,
        None => &mut none_b,
    };
    let mut tee = Tee(a, b);
    let r = match files.percepts {
        None => run_recorded(setup, cfg, &mut tee)?,
        Some((path, scene)) => {
            let (r, log) = run_logged(setup, cfg, &mut tee)?;
            write_log(log, path, scene)?;
            r
        }
    };
    if let (Some(rec), Some(path)) = (recording, files.record) {
        rec.finish().map_err(|e| LabError::file(path, e))?;
    }
    if let (Some(t), Some(path)) = (tracing, files.trace) {
        t.finish().map_err(|e| LabError::file(path, e))?;
    }
    Ok(r)
}

/// Writes a percept log, naming its scene by its absolute path.
fn write_log(mut log: PerceptLog, path: &Path, scene: &Path) -> Result<(), LabError> {
    log.header.scene_fnv64 = Some(crate::identity::scene_digest(scene)?);
    let scene = std::fs::canonicalize(scene).unwrap_or_else(|_| scene.to_path_buf());
    log.header.scene = Some(scene.display().to_string());
    std::fs::write(path, log.to_json_lines()).map_err(|e| LabError::file(path, e))
}
