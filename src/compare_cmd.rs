//! `tandem compare`: Monte Carlo over seeded workers for every worker × planner.
//!
//! The design is paired: every planner meets the same worker with the same seed (common
//! random numbers: the same tempo draws, the same sensor noise), so planners are compared
//! seed by seed ([`crate::stats`]). A sweep is a fixed list of jobs (worker × planner × seed);
//! `--shard I/N` runs every N-th of them and writes their rows for `tandem merge`.

use std::path::Path;
use std::time::Instant;

use rayon::prelude::*;
use tandem_cosim::{run_episode, EpisodeConfig, EpisodeResult, Planner, SafetyMode, Setup};
use tandem_human::worker::WorkerProfile;

use crate::progress::Progress;
use crate::shard::{self, Shard};
use crate::UsageError;

pub const WORKERS: [&str; 5] = WorkerProfile::PRESETS;
pub const PLANNERS: [Planner; 4] = Planner::ALL;

/// One job of the sweep, in the sweep's fixed order.
#[derive(Debug, Clone, Copy)]
pub struct Job {
    pub index: usize,
    pub worker: &'static str,
    pub planner: Planner,
    pub seed: u64,
}

/// Every job of a sweep over `seeds` seeds: worker × planner × seed.
pub fn jobs(seeds: u64) -> Vec<Job> {
    let mut out = Vec::new();
    for worker in WORKERS {
        for planner in PLANNERS {
            for seed in 0..seeds {
                out.push(Job {
                    index: out.len(),
                    worker,
                    planner,
                    seed,
                });
            }
        }
    }
    out
}

/// What the statistics need of one episode: one CSV row (after its job index, which the
/// shard file writes itself).
#[derive(Debug, Clone, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct Row {
    #[serde(skip)]
    pub job: usize,
    pub worker: String,
    pub planner: String,
    pub seed: u64,
    pub completed: bool,
    pub completion_s: f64,
    pub replans: usize,
    pub failed_actions: usize,
    pub conflicts: usize,
    pub revisions: usize,
    pub min_hand_arm_distance_m: f64,
    /// The safety figures (see `tandem run --json`).
    pub protective_stops: usize,
    pub ssm_slowdown_s: f64,
    pub below_protective_s: f64,
    pub contacts_while_moving: usize,
    pub contacts_by_person: usize,
    /// Contacts with a moving arm over their region's limit, and the largest force of one as
    /// a fraction of its limit.
    pub exceedances: usize,
    pub max_force_fraction: f64,
    /// The episode's predictions of the human's remaining time: how many, Σ|error|, Σ error,
    /// how many within the robust planner's interval then (the column keeps its old name),
    /// Σ of that interval's half-width, how many made while the action was named right.
    pub predictions: usize,
    pub abs_error_sum_s: f64,
    pub error_sum_s: f64,
    pub within_3_sigma: usize,
    pub half_width_sum_s: f64,
    pub recognised: usize,
    /// With several robots: the closest two arms came (m; empty with one), and the starts
    /// held back because two arms' paths would meet.
    pub min_arm_separation_m: Option<f64>,
    pub arm_path_waits: usize,
}

impl Row {
    fn new(job: &Job, r: &EpisodeResult) -> Row {
        let p = &r.predictions;
        Row {
            job: job.index,
            worker: job.worker.to_string(),
            planner: job.planner.to_string(),
            seed: job.seed,
            completed: r.completed,
            completion_s: r.completion_s,
            replans: r.replans,
            failed_actions: r.failures.failed_actions,
            conflicts: r.failures.conflicts,
            revisions: r.failures.revisions,
            min_hand_arm_distance_m: r.safety.min_separation_m,
            protective_stops: r.safety.separation_stops + r.safety.contact_stops,
            ssm_slowdown_s: r.safety.slowdown_s,
            below_protective_s: r.safety.below_protective_s,
            contacts_while_moving: r.safety.contacts_while_moving(),
            contacts_by_person: r.safety.contacts_by_person(),
            exceedances: r.safety.exceedances(),
            max_force_fraction: r.safety.worst_force_fraction(),
            predictions: p.len(),
            abs_error_sum_s: p.iter().map(|q| (q.predicted_s - q.true_s).abs()).sum(),
            error_sum_s: p.iter().map(|q| q.predicted_s - q.true_s).sum(),
            within_3_sigma: p.iter().filter(|q| q.within_interval()).count(),
            half_width_sum_s: p.iter().map(|q| q.half_width_s).sum(),
            recognised: p.iter().filter(|q| q.recognised_correctly).count(),
            min_arm_separation_m: r.safety.min_arm_separation_m,
            arm_path_waits: r.safety.arm_path_waits,
        }
    }

    /// The column names, as `to_csv` writes the fields.
    pub fn header() -> String {
        let mut w = csv::Writer::from_writer(Vec::new());
        let _ = w.serialize(Row::default());
        let text = String::from_utf8(w.into_inner().unwrap_or_default()).unwrap_or_default();
        text.lines().next().unwrap_or_default().to_string()
    }

    /// The row's fields (floats in their shortest round-trip form, so reading them back
    /// gives the same numbers).
    pub fn to_csv(&self) -> String {
        let mut w = csv::WriterBuilder::new()
            .has_headers(false)
            .from_writer(Vec::new());
        let _ = w.serialize(self);
        let text = String::from_utf8(w.into_inner().unwrap_or_default()).unwrap_or_default();
        text.trim_end().to_string()
    }

    pub fn from_csv(job: usize, text: &str) -> Result<Row, String> {
        let mut r = csv::ReaderBuilder::new()
            .has_headers(false)
            .from_reader(text.as_bytes());
        let row: Row = r
            .deserialize()
            .next()
            .ok_or_else(|| format!("job {job}: empty row"))?
            .map_err(|e| format!("job {job}: {e}"))?;
        Ok(Row { job, ..row })
    }
}

/// Runs this shard's episodes in parallel; rows in job order.
pub fn run_cells(
    setup: &Setup,
    seeds: u64,
    shard: Shard,
    progress: &Progress,
) -> Result<Vec<Row>, UsageError> {
    let mine: Vec<Job> = jobs(seeds)
        .into_iter()
        .filter(|j| shard.takes(j.index))
        .collect();
    progress.start(mine.len());
    let rows: Result<Vec<Row>, String> = mine
        .par_iter()
        .map(|job| {
            let profile = WorkerProfile::named(job.worker)
                .ok_or_else(|| format!("unknown worker {}", job.worker))?;
            let r = run_episode(setup, &EpisodeConfig::new(profile, job.planner, job.seed))
                .map_err(|e| e.to_string())?;
            progress.inc();
            Ok(Row::new(job, &r))
        })
        .collect();
    progress.finish();
    rows.map_err(UsageError)
}

/// The parameters that make a compare sweep, as its shard files record them.
pub fn run_identity(scene: &Path, setup: &Setup, seeds: u64) -> Result<String, UsageError> {
    Ok(serde_json::json!({
        "scene": scene.display().to_string(),
        "scene_fnv64": shard::scene_digest(scene)?,
        "safety": setup.safety.mode.name(),
        "seeds": seeds,
        "workers": WORKERS,
        "planners": PLANNERS.map(|p| p.name()),
        "version": env!("CARGO_PKG_VERSION"),
    })
    .to_string())
}

/// What `tandem compare` is asked for.
pub struct Options<'a> {
    pub seeds: u64,
    pub csv: Option<&'a Path>,
    pub json: bool,
    pub timing: bool,
    pub shard: Shard,
    /// Record the best and the worst episode of each cell into this folder.
    pub record_dir: Option<&'a Path>,
    /// The safety mode instead of the scene's.
    pub safety: Option<SafetyMode>,
}

/// Records the best and the worst episode (by completion time; the lower seed on a tie) of
/// every cell again, into `dir` as `WORKER_PLANNER_best_seedS.rrd` and `..._worst_...`: the
/// same seed gives the same episode, so these are the episodes the table counted.
fn record_extremes(setup: &Setup, rows: &[Row], dir: &Path) -> Result<(), UsageError> {
    std::fs::create_dir_all(dir).map_err(|e| UsageError(format!("{}: {e}", dir.display())))?;
    let mut wanted = Vec::new();
    for worker in WORKERS {
        for planner in PLANNERS {
            let cell: Vec<&Row> = rows
                .iter()
                .filter(|r| r.worker == worker && r.planner == planner.name())
                .collect();
            let by_time = |a: &&&Row, b: &&&Row| {
                a.completion_s
                    .total_cmp(&b.completion_s)
                    .then(a.seed.cmp(&b.seed))
            };
            let best = cell.iter().min_by(by_time);
            let worst = cell
                .iter()
                .max_by(|a, b| by_time(a, b).then(b.seed.cmp(&a.seed)));
            for (which, row) in [("best", best), ("worst", worst)] {
                if let Some(r) = row {
                    wanted.push((worker, planner, which, r.seed));
                }
            }
        }
    }
    wanted
        .par_iter()
        .map(|&(worker, planner, which, seed)| {
            let profile = WorkerProfile::named(worker)
                .ok_or_else(|| UsageError(format!("unknown worker {worker}")))?;
            let path = dir.join(format!("{worker}_{planner}_{which}_seed{seed}.rrd"));
            crate::run_cmd::episode(
                setup,
                &EpisodeConfig::new(profile, planner, seed),
                Some(&path),
                None,
                None,
            )?;
            eprintln!("recorded {}", path.display());
            Ok(())
        })
        .collect::<Result<Vec<()>, UsageError>>()?;
    Ok(())
}

pub fn run(scene: &Path, o: Options) -> Result<(), UsageError> {
    if o.seeds < 2 {
        return Err(UsageError(format!(
            "--seeds must be at least 2 (a spread needs two episodes), got {}",
            o.seeds
        )));
    }
    if o.shard != Shard::ALL && o.record_dir.is_some() {
        return Err(UsageError(
            "--record-dir needs the whole sweep (a shard does not know each cell's best and worst)"
                .into(),
        ));
    }
    shard::needs_csv(o.shard, o.csv)?;
    let setup = crate::run_cmd::setup(scene, o.safety)?;
    let identity = run_identity(scene, &setup, o.seeds)?;
    let started = Instant::now();
    let progress = Progress::new("episodes", o.shard);
    let rows = run_cells(&setup, o.seeds, o.shard, &progress)?;
    let wall = started.elapsed().as_secs_f64();
    if let Some(path) = o.csv {
        let lines: Vec<(usize, String)> = rows.iter().map(|r| (r.job, r.to_csv())).collect();
        if shard::write_rows(path, "compare", &identity, o.shard, &Row::header(), &lines)? {
            return Ok(());
        }
    }
    if let Some(dir) = o.record_dir {
        record_extremes(&setup, &rows, dir)?;
    }
    crate::stats::report(&rows, o.seeds, o.json, o.timing.then_some(wall))
}
