//! `tandem run`: one episode of the co-simulation.

use std::path::Path;

use serde::Serialize;
use tandem_cosim::{run_episode, run_recorded, EpisodeConfig, EpisodeResult, Planner, Setup};
use tandem_human::worker::{workers_from_toml, WorkerProfile};
use tandem_rerun::RerunRecorder;

use crate::UsageError;

#[derive(Serialize)]
struct Action<'a> {
    name: &'a str,
    agent: &'a str,
    start_s: f64,
    end_s: f64,
}

#[derive(Serialize)]
struct Output<'a> {
    completed: bool,
    completion_s: f64,
    actions: Vec<Action<'a>>,
    replans: usize,
    planner_time_s: f64,
    min_hand_arm_distance_m: f64,
    recognized: usize,
    recognized_correctly: usize,
}

/// The worker named on the command line: a preset, or one the scene describes.
pub fn worker(scene: &Path, name: &str) -> Result<WorkerProfile, UsageError> {
    if let Some(w) = WorkerProfile::named(name) {
        return Ok(w);
    }
    let text = std::fs::read_to_string(scene)
        .map_err(|e| UsageError(format!("{}: {e}", scene.display())))?;
    let custom =
        workers_from_toml(&text).map_err(|e| UsageError(format!("{}: {e}", scene.display())))?;
    custom.get(name).cloned().ok_or_else(|| {
        let mut known: Vec<String> = ["efficient", "lazy", "slacking"].map(String::from).to_vec();
        known.extend(custom.keys().cloned());
        UsageError(format!(
            "unknown worker `{name}` (known: {})",
            known.join(", ")
        ))
    })
}

pub fn planner(name: &str) -> Result<Planner, UsageError> {
    match name {
        "robust" => Ok(Planner::Robust),
        "baseline" => Ok(Planner::Baseline),
        other => Err(UsageError(format!(
            "unknown planner `{other}` (robust or baseline)"
        ))),
    }
}

pub fn setup(scene: &Path) -> Result<Setup, UsageError> {
    Setup::load(scene).map_err(|e| UsageError(e.to_string()))
}

/// Runs one episode, recording it to `record` when given.
pub fn episode(
    setup: &Setup,
    cfg: &EpisodeConfig,
    record: Option<&Path>,
) -> Result<EpisodeResult, UsageError> {
    match record {
        None => run_episode(setup, cfg).map_err(|e| UsageError(e.to_string())),
        Some(path) => {
            let mut recorder =
                RerunRecorder::to_file(path).map_err(|e| UsageError(e.to_string()))?;
            let r =
                run_recorded(setup, cfg, &mut recorder).map_err(|e| UsageError(e.to_string()))?;
            recorder.finish().map_err(|e| UsageError(e.to_string()))?;
            Ok(r)
        }
    }
}

pub fn run(
    scene: &Path,
    worker_name: &str,
    planner_name: &str,
    seed: u64,
    gantt: Option<&Path>,
    record: Option<&Path>,
    json: bool,
) -> Result<(), UsageError> {
    let cfg = EpisodeConfig::new(worker(scene, worker_name)?, planner(planner_name)?, seed);
    let setup = setup(scene)?;
    let r = episode(&setup, &cfg, record)?;
    if let Some(path) = gantt {
        let title = format!("{worker_name} worker, {planner_name} planner, seed {seed}");
        std::fs::write(path, crate::gantt::svg(&r, &title))
            .map_err(|e| UsageError(format!("{}: {e}", path.display())))?;
    }
    if json {
        println!(
            "{}",
            serde_json::to_string(&output(&r)).map_err(|e| UsageError(e.to_string()))?
        );
        return Ok(());
    }
    let state = if r.completed {
        "completed"
    } else {
        "INCOMPLETE (time limit)"
    };
    println!(
        "{worker_name} worker, {planner_name} planner, seed {seed}: {state} in {:.2} s, {} plans",
        r.completion_s, r.replans
    );
    for a in &r.actions {
        println!(
            "  {:<8} {:<7} {:>6.2} – {:>6.2} s",
            a.name, a.agent, a.start_s, a.end_s
        );
    }
    println!(
        "  closest hand–arm distance {:.3} m; recognised {} of {} human actions correctly; planner time {:.2} ms",
        r.min_hand_arm_distance_m,
        r.recognized_correctly,
        r.recognized,
        1e3 * r.planner_time_s
    );
    Ok(())
}

fn output(r: &EpisodeResult) -> Output<'_> {
    Output {
        completed: r.completed,
        completion_s: r.completion_s,
        actions: r
            .actions
            .iter()
            .map(|a| Action {
                name: &a.name,
                agent: &a.agent,
                start_s: a.start_s,
                end_s: a.end_s,
            })
            .collect(),
        replans: r.replans,
        planner_time_s: r.planner_time_s,
        min_hand_arm_distance_m: r.min_hand_arm_distance_m,
        recognized: r.recognized,
        recognized_correctly: r.recognized_correctly,
    }
}
