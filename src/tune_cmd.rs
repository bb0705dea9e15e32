//! `tandem tune`: the robot's actions of a scene, in the physics world, at several speeds; with
//! `--episodes N`, N co-simulated episodes of a worker and a planner at each speed too (the
//! line engineer's question: is a faster robot worth it with a person at the bench?).
//!
//! Each speed scale is one job; `--shard I/N` runs every N-th and writes its rows for
//! `tandem merge`, which prints exactly what the unsharded run prints.

use std::path::Path;

use rayon::prelude::*;
use serde::Serialize;
use tandem_cosim::{
    run_episode, ActionRecord, Agent, EpisodeConfig, EpisodeResult, Planner, SafetyMode, Setup,
};
use tandem_human::worker::WorkerProfile;
use tandem_sim::pick::{estimate_and_execute, Report};
use tandem_sim::scene::{AreaSpec, Scene};
use tandem_sim::world::World;
use tandem_task::TaskTree;

use crate::progress::Progress;
use crate::shard::{self, Shard};
use crate::tune_runs::{Action, Episodes, Run};
use crate::UsageError;

#[derive(Serialize)]
struct Runs<'a> {
    runs: &'a [Run],
}

fn describe(r: &Report) -> String {
    r.outcome.to_string()
}

/// The robot's actions of the scene, in the task's order, with their objects and areas.
fn robot_work(path: &Path, scene: &Scene) -> Result<Vec<(String, usize, AreaSpec)>, UsageError> {
    let shown = path.display();
    let text = std::fs::read_to_string(path).map_err(|e| UsageError(format!("{shown}: {e}")))?;
    let tree = TaskTree::from_toml(&text).map_err(|e| UsageError(format!("{shown}: {e}")))?;
    let mut work = Vec::new();
    for a in tree.actions().iter().filter(|a| a.capability.robot) {
        let object = scene.object_index(&a.object).ok_or_else(|| {
            UsageError(format!(
                "{shown}: action `{}`: object `{}` has no physical description under [[objects]]",
                a.name, a.object
            ))
        })?;
        let area = scene.area(&a.area).ok_or_else(|| {
            UsageError(format!(
                "{shown}: action `{}`: area `{}` is not declared under [[areas]]",
                a.name, a.area
            ))
        })?;
        work.push((a.name.clone(), object, area.clone()));
    }
    Ok(work)
}

/// One speed scale: every robot action one after another from the home pose, by the scene's
/// first robot.
fn lone_robot(
    path: &Path,
    scene: &Scene,
    work: &[(String, usize, AreaSpec)],
    scale: f64,
) -> Result<Vec<Action>, UsageError> {
    let mut scene = scene.clone();
    for r in &mut scene.spec.robots {
        r.speed_scale = scale;
    }
    let mut world =
        World::new(&scene).map_err(|e| UsageError(format!("{}: {e}", path.display())))?;
    Ok(work
        .iter()
        .map(|(name, object, area)| {
            let r = estimate_and_execute(&mut world, 0, *object, area);
            Action {
                name: name.clone(),
                estimated_s: r.executed.planned_s,
                dry_run_s: r.estimate.duration_s,
                executed_s: r.executed.duration_s,
                tracking_error_rad: r.executed.tracking_error as f64,
                placed: r.executed.placed(),
                outcome: describe(&r.executed),
            }
        })
        .collect())
}

/// `e.n` seeded episodes of the worker and planner with the robot at `scale`.
fn episodes(
    setup: &Setup,
    e: &EpisodeOptions,
    scale: f64,
    progress: &Progress,
) -> Result<Episodes, UsageError> {
    let mut setup = setup.clone();
    for r in &mut setup.scene.spec.robots {
        r.speed_scale = scale;
    }
    // A faster arm is slowed differently beside the person: forecast it at this speed.
    setup
        .refresh_forecast()
        .map_err(|e| UsageError(e.to_string()))?;
    // The line's earlier cycles at this speed: the robot's errors depend on it.
    let earlier = tandem_lab::earlier_cycles(&setup, &e.worker, e.warm_up)?;
    let results: Vec<EpisodeResult> = (0..e.n)
        .into_par_iter()
        .map(|seed| {
            let cfg = EpisodeConfig::new(e.worker.clone(), e.planner, seed).after(earlier.clone());
            let r = run_episode(&setup, &cfg).map_err(|err| UsageError(err.to_string()));
            progress.inc();
            r
        })
        .collect::<Result<_, _>>()?;
    let times: Vec<f64> = results.iter().map(|r| r.completion_s).collect();
    let (mean_s, _, ci95_s) = tandem_lab::stats::mean_ci(&times);
    let robot: Vec<&ActionRecord> = results
        .iter()
        .flat_map(|r| r.actions.iter().filter(|a| a.agent != Agent::Human))
        .collect();
    let errors: Vec<f64> = robot
        .iter()
        .filter_map(|a| Some(a.end_s - a.start_s - a.estimated_s?))
        .collect();
    let sum = |f: fn(&EpisodeResult) -> usize| results.iter().map(f).sum::<usize>();
    Ok(Episodes {
        n: results.len(),
        mean_s,
        ci95_s,
        incomplete: results.iter().filter(|r| !r.completed).count(),
        ssm_slowdown_s: results.iter().map(|r| r.safety.slowdown_s).sum::<f64>()
            / results.len().max(1) as f64,
        protective_stops: sum(|r| r.safety.separation_stops + r.safety.contact_stops),
        drops: sum(|r| r.failures.drops),
        contacts_while_moving: sum(|r| r.safety.contacts_while_moving()),
        min_separation_m: results
            .iter()
            .map(|r| r.safety.min_separation_m)
            .fold(f64::INFINITY, f64::min),
        estimate_error_s: errors.iter().sum::<f64>() / errors.len().max(1) as f64,
        tracking_error_rad: robot
            .iter()
            .filter_map(|a| a.tracking_error_rad)
            .fold(0.0, f64::max),
    })
}

/// A run as one shard row: its JSON, CSV-quoted (serde_json writes floats in their shortest
/// round-trip form, so the merge reads back the same numbers).
fn to_row(run: &Run) -> Result<String, UsageError> {
    let json = serde_json::to_string(run).map_err(|e| UsageError(format!("writing a row: {e}")))?;
    Ok(format!("\"{}\"", json.replace('"', "\"\"")))
}

fn from_row(job: usize, text: &str) -> Result<Run, String> {
    let bad = |why: &str| format!("job {job}: {why}");
    let mut r = csv::ReaderBuilder::new()
        .has_headers(false)
        .from_reader(text.as_bytes());
    let rec = r
        .records()
        .next()
        .ok_or_else(|| bad("empty row"))?
        .map_err(|e| bad(&e.to_string()))?;
    let field = rec.get(0).ok_or_else(|| bad("empty row"))?;
    serde_json::from_str(field).map_err(|e| bad(&e.to_string()))
}

/// The parameters that make a tune sweep, as its shard files record them.
fn run_identity(path: &Path, o: &Options) -> Result<String, UsageError> {
    let episodes = o.episodes.as_ref().map(|e| {
        serde_json::json!({
            "n": e.n,
            "worker": e.worker_name,
            "planner": e.planner.name(),
            "safety": e.safety.map(|m| m.name()),
            "warm_up": e.warm_up,
        })
    });
    Ok(serde_json::json!({
        "scene": path.display().to_string(),
        "scene_fnv64": tandem_lab::identity::scene_digest(path)?,
        "speed_scales": o.scales,
        "episodes": episodes,
        "version": env!("CARGO_PKG_VERSION"),
    })
    .to_string())
}

/// Co-simulated episodes at each speed scale: how many, with whom.
pub struct EpisodeOptions {
    pub n: u64,
    pub worker: WorkerProfile,
    pub worker_name: String,
    pub planner: Planner,
    /// The safety mode instead of the scene's.
    pub safety: Option<SafetyMode>,
    /// The earlier cycles the calibration starts from (at each speed).
    pub warm_up: u64,
}

/// What `tandem tune` is asked for.
pub struct Options<'a> {
    pub scales: &'a [f64],
    pub json: bool,
    pub csv: Option<&'a Path>,
    pub shard: Shard,
    pub episodes: Option<EpisodeOptions>,
    /// Plot completion time and the safety figures against the speed scale (needs episodes).
    pub svg: Option<&'a Path>,
}

pub fn run(path: &Path, o: Options) -> Result<(), UsageError> {
    if let Some(bad) = o.scales.iter().find(|s| !(s.is_finite() && **s > 0.0)) {
        return Err(UsageError(format!(
            "--speed-scale values must be > 0, got {bad}"
        )));
    }
    shard::needs_csv(o.shard, o.csv)?;
    if o.svg.is_some() && o.episodes.is_none() {
        return Err(UsageError(
            "--svg plots the episodes: give --episodes N".into(),
        ));
    }
    if let Some(e) = &o.episodes {
        tandem_lab::check_seed(e.n.saturating_sub(1))?;
    }
    if o.episodes.as_ref().is_some_and(|e| e.n < 2) {
        return Err(UsageError(
            "--episodes must be at least 2 (an interval needs two episodes)".into(),
        ));
    }
    let identity = run_identity(path, &o)?;
    let scene = Scene::load(path).map_err(|e| UsageError(e.to_string()))?;
    let work = robot_work(path, &scene)?;
    let setup = match &o.episodes {
        Some(e) => Some(tandem_lab::setup(path, e.safety)?),
        None => None,
    };
    let mine: Vec<(usize, f64)> = o
        .scales
        .iter()
        .copied()
        .enumerate()
        .filter(|(i, _)| o.shard.takes(*i))
        .collect();
    let per_scale = o.episodes.as_ref().map_or(1, |e| e.n as usize);
    let unit = if o.episodes.is_some() {
        "episodes"
    } else {
        "speed scales"
    };
    let progress = Progress::new(unit, o.shard);
    progress.start(mine.len() * per_scale);
    let runs: Vec<(usize, Run)> = mine
        .par_iter()
        .map(|&(i, scale)| {
            let actions = lone_robot(path, &scene, &work, scale)?;
            let episodes = match (&setup, &o.episodes) {
                (Some(s), Some(e)) => Some(episodes(s, e, scale, &progress)?),
                _ => {
                    progress.inc();
                    None
                }
            };
            let run = Run {
                speed_scale: scale,
                actions,
                episodes,
            };
            Ok((i, run))
        })
        .collect::<Result<_, UsageError>>()?;
    progress.finish();
    if let Some(csv_path) = o.csv {
        let rows = runs
            .iter()
            .map(|(i, r)| Ok((*i, to_row(r)?)))
            .collect::<Result<Vec<_>, UsageError>>()?;
        if shard::write_rows(csv_path, "tune", &identity, o.shard, ROW_HEADER, &rows)? {
            return Ok(());
        }
    }
    let runs: Vec<Run> = runs.into_iter().map(|r| r.1).collect();
    if let Some(svg) = o.svg {
        crate::tune_plot::write(svg, &runs)?;
    }
    report(path, &runs, o.json)
}

const ROW_HEADER: &str = "run";

/// The runs of a whole tune sweep, from shard rows in job order.
pub fn runs_from_rows(rows: &[(usize, String)]) -> Result<Vec<Run>, UsageError> {
    rows.iter()
        .map(|(job, text)| from_row(*job, text).map_err(UsageError))
        .collect()
}

/// Prints the runs: the table, or the JSON.
pub fn report(path: &Path, runs: &[Run], json: bool) -> Result<(), UsageError> {
    if json {
        let text = serde_json::to_string(&Runs { runs })
            .map_err(|e| UsageError(format!("writing the results: {e}")))?;
        println!("{text}");
        return Ok(());
    }
    println!(
        "Robot actions of {}, one after another from the home pose (durations in simulated seconds):",
        path.display()
    );
    for r in runs {
        println!("  speed scale {}:", r.speed_scale);
        for a in &r.actions {
            println!(
                "    {:<8} planned {:>5.2} s  dry run {:>5.2} s  executed {:>5.2} s  tracking {:>5.1} mrad  {}",
                a.name,
                a.estimated_s,
                a.dry_run_s,
                a.executed_s,
                1e3 * a.tracking_error_rad,
                a.outcome
            );
        }
        let total: f64 = r.actions.iter().map(|a| a.executed_s).sum();
        println!("    {:<8} {:>57.2} s", "total", total);
        if let Some(e) = &r.episodes {
            println!(
                "    {} episodes: {:.2} s [{:.2}, {:.2}], {} incomplete; slowed {:.2} s/episode, \
                 {} protective stops, {} drops, {} contacts while moving, closest {:.3} m; \
                 robot executed − estimated {:+.2} s, tracking error up to {:.1} mrad",
                e.n,
                e.mean_s,
                e.ci95_s[0],
                e.ci95_s[1],
                e.incomplete,
                e.ssm_slowdown_s,
                e.protective_stops,
                e.drops,
                e.contacts_while_moving,
                e.min_separation_m,
                e.estimate_error_s,
                1e3 * e.tracking_error_rad
            );
        }
    }
    Ok(())
}
