//! `tandem compare`: Monte Carlo over seeded workers for every worker × planner.

use std::path::Path;
use std::time::Instant;

use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;
use serde::Serialize;
use statrs::distribution::{ContinuousCDF, StudentsT};
use tandem_cosim::{run_episode, EpisodeConfig, EpisodeResult, Planner};
use tandem_human::worker::WorkerProfile;

use crate::UsageError;

pub const WORKERS: [&str; 3] = ["efficient", "lazy", "slacking"];
pub const PLANNERS: [(&str, Planner); 2] =
    [("robust", Planner::Robust), ("baseline", Planner::Baseline)];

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
}

#[derive(Serialize)]
struct Output<'a> {
    cells: &'a [Cell],
    ratios: Vec<Ratio>,
    wall_s: f64,
}

#[derive(Serialize)]
struct Ratio {
    worker: String,
    robust_over_baseline: f64,
    /// Whether the two 95% intervals are apart.
    intervals_apart: bool,
}

pub fn cell(worker: &str, planner: &str, results: &[&EpisodeResult]) -> Cell {
    let n = results.len();
    let times: Vec<f64> = results.iter().map(|r| r.completion_s).collect();
    let mean = times.iter().sum::<f64>() / n.max(1) as f64;
    let var = if n > 1 {
        times.iter().map(|t| (t - mean).powi(2)).sum::<f64>() / (n - 1) as f64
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
    Cell {
        worker: worker.into(),
        planner: planner.into(),
        n,
        mean_s: mean,
        std_s: sd,
        ci95_s: [mean - half, mean + half],
        incomplete: results.iter().filter(|r| !r.completed).count(),
    }
}

/// Runs every cell's episodes in parallel. `record` is called with each finished episode.
pub fn run_cells(
    scene: &Path,
    seeds: u64,
    bar: &ProgressBar,
) -> Result<Vec<(String, String, u64, EpisodeResult)>, UsageError> {
    let setup = crate::run_cmd::setup(scene)?;
    let jobs: Vec<(&str, &str, Planner, u64)> = WORKERS
        .iter()
        .flat_map(|w| {
            PLANNERS
                .iter()
                .flat_map(move |(p, planner)| (0..seeds).map(move |s| (*w, *p, *planner, s)))
        })
        .collect();
    bar.set_length(jobs.len() as u64);
    let results: Result<Vec<_>, String> = jobs
        .par_iter()
        .map(|&(w, p, planner, seed)| {
            let profile = WorkerProfile::named(w).ok_or_else(|| format!("unknown worker {w}"))?;
            let r = run_episode(&setup, &EpisodeConfig::new(profile, planner, seed))
                .map_err(|e| e.to_string())?;
            bar.inc(1);
            Ok((w.to_string(), p.to_string(), seed, r))
        })
        .collect();
    bar.finish_and_clear();
    results.map_err(UsageError)
}

pub fn summarise(
    results: &[(String, String, u64, EpisodeResult)],
) -> (Vec<Cell>, Vec<(String, f64, bool)>) {
    let mut cells = Vec::new();
    for w in WORKERS {
        for (p, _) in PLANNERS {
            let rs: Vec<&EpisodeResult> = results
                .iter()
                .filter(|r| r.0 == w && r.1 == p)
                .map(|r| &r.3)
                .collect();
            cells.push(cell(w, p, &rs));
        }
    }
    let ratios = WORKERS
        .iter()
        .map(|w| {
            let find = |p: &str| {
                cells
                    .iter()
                    .find(|c| c.worker == *w && c.planner == p)
                    .expect("every cell is there")
            };
            let (r, b) = (find("robust"), find("baseline"));
            let apart = r.ci95_s[1] < b.ci95_s[0] || b.ci95_s[1] < r.ci95_s[0];
            (w.to_string(), r.mean_s / b.mean_s, apart)
        })
        .collect();
    (cells, ratios)
}

pub fn run(scene: &Path, seeds: u64, csv: Option<&Path>, json: bool) -> Result<(), UsageError> {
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
    let results = run_cells(scene, seeds, &bar)?;
    let wall = started.elapsed().as_secs_f64();
    if let Some(path) = csv {
        let mut text = String::from("worker,planner,seed,completed,completion_s,replans,planner_time_s,min_hand_arm_distance_m\n");
        for (w, p, seed, r) in &results {
            text += &format!(
                "{w},{p},{seed},{},{},{},{},{}\n",
                r.completed, r.completion_s, r.replans, r.planner_time_s, r.min_hand_arm_distance_m
            );
        }
        std::fs::write(path, text).map_err(|e| UsageError(format!("{}: {e}", path.display())))?;
    }
    let (cells, ratios) = summarise(&results);
    if json {
        let ratios = ratios
            .into_iter()
            .map(|(worker, r, apart)| Ratio {
                worker,
                robust_over_baseline: r,
                intervals_apart: apart,
            })
            .collect();
        println!(
            "{}",
            serde_json::to_string(&Output {
                cells: &cells,
                ratios,
                wall_s: wall
            })
            .map_err(|e| UsageError(e.to_string()))?
        );
        return Ok(());
    }
    print_table(&cells, &ratios, seeds, wall);
    Ok(())
}

/// The published completion times (s), Leu et al. 2022: (worker, robust, baseline).
pub const PAPER: [(&str, f64, f64); 3] = [
    ("efficient", 7.88, 7.94),
    ("lazy", 16.81, 21.52),
    ("slacking", 17.06, 19.52),
];

pub fn print_table(cells: &[Cell], ratios: &[(String, f64, bool)], seeds: u64, wall: f64) {
    println!("Completion time, {seeds} seeds per cell ({wall:.1} s wall):");
    println!(
        "  {:<10} {:<9} {:>8} {:>7} {:>19} {:>11}  {:>6}",
        "worker", "planner", "mean s", "std s", "95% CI s", "incomplete", "paper"
    );
    for c in cells {
        let paper = PAPER
            .iter()
            .find(|p| p.0 == c.worker)
            .map(|p| if c.planner == "robust" { p.1 } else { p.2 })
            .unwrap_or(f64::NAN);
        println!(
            "  {:<10} {:<9} {:>8.2} {:>7.2}     [{:>6.2}, {:>6.2}] {:>11}  {:>6.2}",
            c.worker, c.planner, c.mean_s, c.std_s, c.ci95_s[0], c.ci95_s[1], c.incomplete, paper
        );
    }
    for (w, r, apart) in ratios {
        let paper = PAPER
            .iter()
            .find(|p| p.0 == w)
            .map_or(f64::NAN, |p| p.1 / p.2);
        println!(
            "  {w}: robust / baseline = {r:.3} (paper {paper:.3}); intervals {}",
            if *apart { "apart" } else { "overlap" }
        );
    }
}
