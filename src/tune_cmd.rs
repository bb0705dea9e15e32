//! `tandem tune`: the robot's actions of a scene, in the physics world, at several speeds.
//!
//! Each speed scale is one job; `--shard I/N` runs every N-th and writes its rows for
//! `tandem merge`, which prints exactly what the unsharded run prints.

use std::path::Path;

use rayon::prelude::*;
use serde::Serialize;
use tandem_sim::pick::{estimate_and_execute, Outcome, Report};
use tandem_sim::scene::{AreaSpec, Scene};
use tandem_sim::world::World;
use tandem_task::TaskTree;

use crate::progress::Progress;
use crate::shard::{self, Shard};
use crate::UsageError;

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Action {
    name: String,
    estimated_s: f64,
    executed_s: f64,
    placed: bool,
    /// What happened, in words.
    outcome: String,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Run {
    speed_scale: f64,
    actions: Vec<Action>,
}

#[derive(Serialize)]
struct Runs<'a> {
    runs: &'a [Run],
}

fn describe(r: &Report) -> String {
    match &r.outcome {
        Outcome::Placed => "placed".into(),
        Outcome::Missed { center } => format!(
            "not resting in its area (ended at x {:.3}, y {:.3}, z {:.3})",
            center[0], center[1], center[2]
        ),
        Outcome::Conflict { moved_m } => {
            format!("stopped: the object was seen {moved_m:.3} m from where it was planned")
        }
        Outcome::Unreachable { waypoint, error } => {
            format!(
                "{waypoint} unreachable ({:.3} m off, tilted {:.2} rad)",
                error.position_error, error.tilt_error
            )
        }
        Outcome::GraspFailed { distance } => {
            format!("grasp failed (tool {distance:.3} m from the object)")
        }
        Outcome::Dropped { load_n } => format!("dropped: a {load_n:.1} N load on the cup"),
        Outcome::EffortLimited { joint, ratio } => {
            format!("{joint} cannot carry its gravity torque ({ratio:.2} x its effort limit)")
        }
        Outcome::TimedOut => "timed out".into(),
    }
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

/// One speed scale: every robot action one after another from the home pose.
fn run_scale(
    path: &Path,
    scene: &Scene,
    work: &[(String, usize, AreaSpec)],
    scale: f64,
) -> Result<Run, UsageError> {
    let mut scene = scene.clone();
    scene.spec.robot.speed_scale = scale;
    let mut world =
        World::new(&scene).map_err(|e| UsageError(format!("{}: {e}", path.display())))?;
    let actions = work
        .iter()
        .map(|(name, object, area)| {
            let r = estimate_and_execute(&mut world, *object, area);
            Action {
                name: name.clone(),
                estimated_s: r.estimate.duration_s,
                executed_s: r.executed.duration_s,
                placed: r.executed.placed(),
                outcome: describe(&r.executed),
            }
        })
        .collect();
    Ok(Run {
        speed_scale: scale,
        actions,
    })
}

/// A run as one shard row: the speed scale, then name, estimated, executed, placed, outcome
/// for each action (CSV-quoted; floats in shortest round-trip form).
fn to_row(run: &Run) -> Result<String, UsageError> {
    let mut w = csv::WriterBuilder::new()
        .has_headers(false)
        .terminator(csv::Terminator::Any(b'\n'))
        .from_writer(Vec::new());
    let mut fields = vec![run.speed_scale.to_string()];
    for a in &run.actions {
        fields.extend([
            a.name.clone(),
            a.estimated_s.to_string(),
            a.executed_s.to_string(),
            a.placed.to_string(),
            a.outcome.clone(),
        ]);
    }
    let err = |e: &dyn std::fmt::Display| UsageError(format!("writing a row: {e}"));
    w.write_record(&fields).map_err(|e| err(&e))?;
    let bytes = w.into_inner().map_err(|e| err(&e))?;
    let text = String::from_utf8(bytes).map_err(|e| err(&e))?;
    Ok(text.trim_end_matches('\n').to_string())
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
    let f: Vec<&str> = rec.iter().collect();
    if f.is_empty() || !(f.len() - 1).is_multiple_of(5) {
        return Err(bad("expected a speed scale and five fields per action"));
    }
    let num = |v: &str| {
        v.parse::<f64>()
            .map_err(|_| bad(&format!("`{v}` is not a number")))
    };
    let actions = f[1..]
        .chunks(5)
        .map(|a| {
            Ok(Action {
                name: a[0].to_string(),
                estimated_s: num(a[1])?,
                executed_s: num(a[2])?,
                placed: a[3]
                    .parse()
                    .map_err(|_| bad(&format!("`{}` is not true or false", a[3])))?,
                outcome: a[4].to_string(),
            })
        })
        .collect::<Result<Vec<_>, String>>()?;
    Ok(Run {
        speed_scale: num(f[0])?,
        actions,
    })
}

/// The parameters that make a tune sweep, as its shard files record them.
fn run_identity(path: &Path, scales: &[f64]) -> Result<String, UsageError> {
    Ok(serde_json::json!({
        "scene": path.display().to_string(),
        "scene_fnv64": shard::scene_digest(path)?,
        "speed_scales": scales,
        "version": env!("CARGO_PKG_VERSION"),
    })
    .to_string())
}

/// What `tandem tune` is asked for.
pub struct Options<'a> {
    pub scales: &'a [f64],
    pub json: bool,
    pub csv: Option<&'a Path>,
    pub shard: Shard,
}

pub fn run(path: &Path, o: Options) -> Result<(), UsageError> {
    if let Some(bad) = o.scales.iter().find(|s| !(s.is_finite() && **s > 0.0)) {
        return Err(UsageError(format!(
            "--speed-scale values must be > 0, got {bad}"
        )));
    }
    shard::needs_csv(o.shard, o.csv)?;
    let identity = run_identity(path, o.scales)?;
    let scene = Scene::load(path).map_err(|e| UsageError(e.to_string()))?;
    let work = robot_work(path, &scene)?;
    let mine: Vec<(usize, f64)> = o
        .scales
        .iter()
        .copied()
        .enumerate()
        .filter(|(i, _)| o.shard.takes(*i))
        .collect();
    let progress = Progress::new("speed scales", o.shard);
    progress.start(mine.len());
    let runs: Vec<(usize, Run)> = mine
        .par_iter()
        .map(|&(i, scale)| {
            let r = run_scale(path, &scene, &work, scale);
            progress.inc();
            r.map(|r| (i, r))
        })
        .collect::<Result<_, _>>()?;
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
    report(path, &runs, o.json)
}

const ROW_HEADER: &str = "speed_scale,[name,estimated_s,executed_s,placed,outcome]...";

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
                "    {:<8} estimated {:>6.2} s  executed {:>6.2} s  {}",
                a.name, a.estimated_s, a.executed_s, a.outcome
            );
        }
        let total: f64 = r.actions.iter().map(|a| a.executed_s).sum();
        println!("    {:<8} {:>39.2} s", "total", total);
    }
    Ok(())
}
