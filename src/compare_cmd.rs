//! `tandem compare`: Monte Carlo over seeded workers for every worker × planner.
//!
//! The design is paired: every planner meets the same worker with the same seed (common
//! random numbers: the same tempo draws, the same sensor noise), so planners are compared
//! seed by seed — mean difference with its t interval, wins, ties and losses — not as
//! independent samples.

use std::path::Path;
use std::time::Instant;

use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;
use serde::Serialize;
use statrs::distribution::{ContinuousCDF, StudentsT};
use tandem_cosim::{run_episode, EpisodeConfig, EpisodeResult, Planner};
use tandem_human::worker::WorkerProfile;

use crate::UsageError;

pub const WORKERS: [&str; 4] = WorkerProfile::PRESETS;
pub const PLANNERS: [Planner; 3] = Planner::ALL;
/// A paired difference smaller than this is a tie, seconds.
const TIE_S: f64 = 1e-3;

/// One finished episode of the sweep.
pub struct Episode {
    pub worker: &'static str,
    pub planner: Planner,
    pub seed: u64,
    pub result: EpisodeResult,
}

/// One worker × planner cell.
#[derive(Debug, Clone, Serialize)]
pub struct Cell {
    pub worker: String,
    pub planner: String,
    pub n: usize,
    /// Completion time statistics over the episodes, seconds (an incomplete episode counts
    /// with the time limit).
    pub mean_s: f64,
    pub std_s: f64,
    /// 95% confidence interval of the mean (Student's t).
    pub ci95_s: [f64; 2],
    pub incomplete: usize,
    pub failed_actions: usize,
    pub conflicts: usize,
}

/// Planner a against planner b on the same seeds: diff = a − b.
#[derive(Debug, Clone, Serialize)]
pub struct Paired {
    pub worker: String,
    pub a: String,
    pub b: String,
    pub n: usize,
    pub mean_diff_s: f64,
    pub ci95_s: [f64; 2],
    /// a faster by more than 1 ms; within 1 ms; slower by more.
    pub wins: usize,
    pub ties: usize,
    pub losses: usize,
}

/// How well the belief predicted what remained of the human's current action (over every
/// plan made while the human was busy, in the robust planner's episodes).
#[derive(Debug, Clone, Serialize)]
pub struct Calibration {
    pub worker: String,
    pub predictions: usize,
    /// Mean |predicted − true| remaining time, seconds.
    pub mean_abs_error_s: f64,
    /// Mean predicted − true (negative: the belief expects the human to finish too soon).
    pub mean_error_s: f64,
    /// Fraction of predictions whose truth lies within t̄ ± 3σ.
    pub within_3_sigma: f64,
    /// Fraction made while the belief named the human's action correctly.
    pub recognised: f64,
}

#[derive(Serialize)]
struct Output<'a> {
    cells: &'a [Cell],
    paired: &'a [Paired],
    calibration: &'a [Calibration],
    #[serde(skip_serializing_if = "Option::is_none")]
    wall_s: Option<f64>,
}

/// The mean of `x` and its 95% t interval.
fn mean_ci(x: &[f64]) -> (f64, f64, [f64; 2]) {
    let n = x.len();
    let mean = x.iter().sum::<f64>() / n.max(1) as f64;
    let var = if n > 1 {
        x.iter().map(|t| (t - mean).powi(2)).sum::<f64>() / (n - 1) as f64
    } else {
        0.0
    };
    let sd = var.sqrt();
    let half = if n > 1 {
        let t = StudentsT::new(0.0, 1.0, (n - 1) as f64).map_or(1.96, |d| d.inverse_cdf(0.975));
        t * sd / (n as f64).sqrt()
    } else {
        f64::INFINITY
    };
    (mean, sd, [mean - half, mean + half])
}

pub fn cell(worker: &str, planner: Planner, results: &[&EpisodeResult]) -> Cell {
    let times: Vec<f64> = results.iter().map(|r| r.completion_s).collect();
    let (mean, sd, ci) = mean_ci(&times);
    Cell {
        worker: worker.into(),
        planner: planner.to_string(),
        n: results.len(),
        mean_s: mean,
        std_s: sd,
        ci95_s: ci,
        incomplete: results.iter().filter(|r| !r.completed).count(),
        failed_actions: results.iter().map(|r| r.failures.failed_actions).sum(),
        conflicts: results.iter().map(|r| r.failures.conflicts).sum(),
    }
}

/// Runs every cell's episodes in parallel.
pub fn run_cells(scene: &Path, seeds: u64, bar: &ProgressBar) -> Result<Vec<Episode>, UsageError> {
    let setup = crate::run_cmd::setup(scene)?;
    let jobs: Vec<(&'static str, Planner, u64)> = WORKERS
        .iter()
        .flat_map(|w| {
            PLANNERS
                .iter()
                .flat_map(move |p| (0..seeds).map(move |s| (*w, *p, s)))
        })
        .collect();
    bar.set_length(jobs.len() as u64);
    let results: Result<Vec<Episode>, String> = jobs
        .par_iter()
        .map(|&(worker, planner, seed)| {
            let profile =
                WorkerProfile::named(worker).ok_or_else(|| format!("unknown worker {worker}"))?;
            let result = run_episode(&setup, &EpisodeConfig::new(profile, planner, seed))
                .map_err(|e| e.to_string())?;
            bar.inc(1);
            Ok(Episode {
                worker,
                planner,
                seed,
                result,
            })
        })
        .collect();
    bar.finish_and_clear();
    results.map_err(UsageError)
}

fn paired(episodes: &[Episode], worker: &str, a: Planner, b: Planner) -> Paired {
    let time = |p: Planner, seed: u64| {
        episodes
            .iter()
            .find(|e| e.worker == worker && e.planner == p && e.seed == seed)
            .map(|e| e.result.completion_s)
    };
    let diffs: Vec<f64> = episodes
        .iter()
        .filter(|e| e.worker == worker && e.planner == a)
        .filter_map(|e| Some(e.result.completion_s - time(b, e.seed)?))
        .collect();
    let (mean, _, ci) = mean_ci(&diffs);
    Paired {
        worker: worker.into(),
        a: a.to_string(),
        b: b.to_string(),
        n: diffs.len(),
        mean_diff_s: mean,
        ci95_s: ci,
        wins: diffs.iter().filter(|d| **d < -TIE_S).count(),
        ties: diffs.iter().filter(|d| d.abs() <= TIE_S).count(),
        losses: diffs.iter().filter(|d| **d > TIE_S).count(),
    }
}

fn calibration(episodes: &[Episode], worker: &str) -> Calibration {
    let p: Vec<_> = episodes
        .iter()
        .filter(|e| e.worker == worker && e.planner == Planner::Robust)
        .flat_map(|e| e.result.predictions.iter())
        .collect();
    let n = p.len().max(1) as f64;
    Calibration {
        worker: worker.into(),
        predictions: p.len(),
        mean_abs_error_s: p
            .iter()
            .map(|q| (q.predicted_s - q.true_s).abs())
            .sum::<f64>()
            / n,
        mean_error_s: p.iter().map(|q| q.predicted_s - q.true_s).sum::<f64>() / n,
        within_3_sigma: p.iter().filter(|q| q.within_3_sigma()).count() as f64 / n,
        recognised: p.iter().filter(|q| q.recognised_correctly).count() as f64 / n,
    }
}

/// The cells, the paired comparisons (robust vs baseline, robust vs adaptive) and the
/// calibration, per worker.
pub fn summarise(episodes: &[Episode]) -> (Vec<Cell>, Vec<Paired>, Vec<Calibration>) {
    let mut cells = Vec::new();
    let mut pairs = Vec::new();
    let mut calib = Vec::new();
    for w in WORKERS {
        for p in PLANNERS {
            let rs: Vec<&EpisodeResult> = episodes
                .iter()
                .filter(|e| e.worker == w && e.planner == p)
                .map(|e| &e.result)
                .collect();
            cells.push(cell(w, p, &rs));
        }
        pairs.push(paired(episodes, w, Planner::Robust, Planner::Baseline));
        pairs.push(paired(episodes, w, Planner::Robust, Planner::Adaptive));
        calib.push(calibration(episodes, w));
    }
    (cells, pairs, calib)
}

fn csv(episodes: &[Episode]) -> String {
    let mut text = String::from(
        "worker,planner,seed,completed,completion_s,replans,failed_actions,conflicts,revisions,min_hand_arm_distance_m\n",
    );
    for e in episodes {
        let r = &e.result;
        text += &format!(
            "{},{},{},{},{},{},{},{},{},{}\n",
            e.worker,
            e.planner,
            e.seed,
            r.completed,
            r.completion_s,
            r.replans,
            r.failures.failed_actions,
            r.failures.conflicts,
            r.failures.revisions,
            r.min_hand_arm_distance_m
        );
    }
    text
}

pub fn run(
    scene: &Path,
    seeds: u64,
    csv_path: Option<&Path>,
    json: bool,
    timing: bool,
) -> Result<(), UsageError> {
    if seeds < 2 {
        return Err(UsageError(format!(
            "--seeds must be at least 2 (a spread needs two episodes), got {seeds}"
        )));
    }
    let started = Instant::now();
    let bar = ProgressBar::new(0);
    bar.set_style(
        ProgressStyle::with_template("{bar:40} {pos}/{len} episodes, {eta} left")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let episodes = run_cells(scene, seeds, &bar)?;
    let wall = started.elapsed().as_secs_f64();
    if let Some(path) = csv_path {
        std::fs::write(path, csv(&episodes))
            .map_err(|e| UsageError(format!("{}: {e}", path.display())))?;
    }
    let (cells, pairs, calib) = summarise(&episodes);
    if json {
        let out = Output {
            cells: &cells,
            paired: &pairs,
            calibration: &calib,
            wall_s: timing.then_some(wall),
        };
        let text = serde_json::to_string(&out).map_err(|e| UsageError(e.to_string()))?;
        println!("{text}");
        return Ok(());
    }
    print_table(&cells, &pairs, &calib, seeds);
    if timing {
        println!("({wall:.1} s wall)");
    }
    Ok(())
}

/// The published completion times (s), Leu et al. 2022: (worker, robust, baseline).
pub const PAPER: [(&str, f64, f64); 3] = [
    ("efficient", 7.88, 7.94),
    ("lazy", 16.81, 21.52),
    ("slacking", 17.06, 19.52),
];

pub fn print_table(cells: &[Cell], pairs: &[Paired], calib: &[Calibration], seeds: u64) {
    println!("Completion time, {seeds} seeds per cell (the same seeds in every cell):");
    println!(
        "  {:<10} {:<9} {:>8} {:>7} {:>19} {:>5} {:>7} {:>9}  {:>6}",
        "worker", "planner", "mean s", "std s", "95% CI s", "incl.", "failed", "conflicts", "paper"
    );
    for c in cells {
        let paper = PAPER
            .iter()
            .find(|p| p.0 == c.worker)
            .and_then(|p| match c.planner.as_str() {
                "robust" => Some(p.1),
                "baseline" => Some(p.2),
                _ => None,
            })
            .map_or("—".to_string(), |x| format!("{x:.2}"));
        println!(
            "  {:<10} {:<9} {:>8.2} {:>7.2}     [{:>6.2}, {:>6.2}] {:>5} {:>7} {:>9}  {:>6}",
            c.worker,
            c.planner,
            c.mean_s,
            c.std_s,
            c.ci95_s[0],
            c.ci95_s[1],
            c.n - c.incomplete,
            c.failed_actions,
            c.conflicts,
            paper
        );
    }
    println!("Paired differences (a − b, same seed; a win: a faster by more than 1 ms):");
    for p in pairs {
        println!(
            "  {:<10} {} − {:<9} {:>+7.2} s  95% CI [{:>+6.2}, {:>+6.2}]  wins {:>3}  ties {:>3}  losses {:>3}",
            p.worker, p.a, p.b, p.mean_diff_s, p.ci95_s[0], p.ci95_s[1], p.wins, p.ties, p.losses
        );
    }
    println!("Prediction of the human's remaining time (robust planner's episodes):");
    for c in calib {
        println!(
            "  {:<10} {:>5} predictions  mean |error| {:.2} s  mean error {:+.2} s  truth within 3σ {:>5.1}%  action named right {:>5.1}%",
            c.worker,
            c.predictions,
            c.mean_abs_error_s,
            c.mean_error_s,
            100.0 * c.within_3_sigma,
            100.0 * c.recognised
        );
    }
}
