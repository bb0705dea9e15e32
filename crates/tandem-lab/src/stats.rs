//! The statistics of a compare sweep, from its per-episode rows in job order: cells, paired
//! differences, calibration. The same rows give the same bytes, whether they were computed in
//! this process or read back from shard files.

use rand::rngs::ChaCha8Rng;
use rand::{RngExt, SeedableRng};
use serde::Serialize;
use statrs::distribution::{ContinuousCDF, StudentsT};
use statrs::statistics::{Data, OrderStatistics};
use tandem_cosim::Planner;

use crate::sweep::{Row, PLANNERS, WORKERS};

/// A paired difference smaller than this is a tie, seconds.
const TIE_S: f64 = 1e-3;
/// Resamples of the seeds for a bootstrap interval.
pub const BOOTSTRAP: usize = 2_000;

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
    /// The tail: the 90th and 95th percentiles (Hyndman and Fan's type 8, median-unbiased)
    /// and the worst episode.
    pub p90_s: f64,
    pub p95_s: f64,
    pub max_s: f64,
    pub incomplete: usize,
    pub failed_actions: usize,
    pub conflicts: usize,
    pub safety: CellSafety,
}

/// What safety did over a cell's episodes.
#[derive(Debug, Clone, Serialize)]
pub struct CellSafety {
    /// The smallest hand–arm separation of any episode, m.
    pub min_separation_m: f64,
    /// Sums over the episodes.
    pub protective_stops: usize,
    pub contacts_while_moving: usize,
    pub contacts_by_person: usize,
    pub exceedances: usize,
    /// Mean time lost to the speed override per episode, s; the time an arm moved closer to a
    /// region than its S_p, summed.
    pub mean_slowdown_s: f64,
    pub below_protective_s: f64,
    /// The largest force of a contact with a moving arm, as a fraction of its limit.
    pub max_force_fraction: f64,
    /// With several robots: the closest two arms came in any episode (m), and the starts held
    /// back because their paths would meet, per episode.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub min_arm_separation_m: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mean_arm_path_waits: Option<f64>,
}

fn cell_safety(rows: &[&Row]) -> CellSafety {
    let sum = |f: fn(&Row) -> usize| rows.iter().map(|r| f(r)).sum();
    let fold = |f: fn(&Row) -> f64, init: f64, g: fn(f64, f64) -> f64| {
        rows.iter().map(|r| f(r)).fold(init, g)
    };
    CellSafety {
        min_separation_m: fold(|r| r.min_hand_arm_distance_m, f64::INFINITY, f64::min),
        protective_stops: sum(|r| r.protective_stops),
        contacts_while_moving: sum(|r| r.contacts_while_moving),
        contacts_by_person: sum(|r| r.contacts_by_person),
        exceedances: sum(|r| r.exceedances),
        mean_slowdown_s: fold(|r| r.ssm_slowdown_s, 0.0, |a, b| a + b) / rows.len().max(1) as f64,
        below_protective_s: fold(|r| r.below_protective_s, 0.0, |a, b| a + b),
        max_force_fraction: fold(|r| r.max_force_fraction, 0.0, f64::max),
        min_arm_separation_m: rows
            .iter()
            .filter_map(|r| r.min_arm_separation_m)
            .reduce(f64::min),
        mean_arm_path_waits: rows
            .iter()
            .any(|r| r.min_arm_separation_m.is_some())
            .then(|| {
                rows.iter().map(|r| r.arm_path_waits as f64).sum::<f64>() / rows.len().max(1) as f64
            }),
    }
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

/// The tail of planner a against planner b on the same seeds: P95(a) − P95(b), with a 95%
/// percentile interval from resampling the seeds (pairs kept together).
#[derive(Debug, Clone, Serialize)]
pub struct PairedTail {
    pub worker: String,
    pub a: String,
    pub b: String,
    pub n: usize,
    pub p95_diff_s: f64,
    pub ci95_s: [f64; 2],
    pub resamples: usize,
}

/// How well the belief predicted what remained of the human's current action (four times a
/// second while the human was busy), and the robots' timing their placed actions' durations, in
/// the robust planner's episodes.
#[derive(Debug, Clone, Serialize)]
pub struct Calibration {
    pub worker: String,
    pub predictions: usize,
    /// Mean |predicted − true| remaining time, seconds.
    pub mean_abs_error_s: f64,
    /// Mean predicted − true (negative: the belief expects the human to finish too soon).
    pub mean_error_s: f64,
    /// Fraction of predictions whose truth was at most the top of the robust planner's
    /// interval then, t̄ + its half-width (calibrated on that top, all its worst case uses; the
    /// name is kept from when it was t̄ ± 3σ), and that half-width's mean, seconds.
    pub within_3_sigma: f64,
    pub mean_half_width_s: f64,
    /// The same of the robots' placed actions (a stopped or failed action is not counted): how
    /// many, the fraction whose execution took at most the top of the interval the planner
    /// guarded against, and its mean half-width, seconds.
    pub robot_actions: usize,
    pub robot_within: f64,
    pub robot_mean_half_width_s: f64,
    /// The same of the durations the plans gave the person for actions ahead (the person's
    /// actions not begun; each scored against how long the person then took for it).
    pub ahead_predictions: usize,
    pub ahead_within: f64,
    pub ahead_mean_half_width_s: f64,
    /// Fraction made while the belief named the human's action correctly.
    pub recognised: f64,
}

/// The mean of `x` and its 95% t interval.
pub fn mean_ci(x: &[f64]) -> (f64, f64, [f64; 2]) {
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

/// The `tau` quantile of `x` (type 8; NaN for no data).
pub fn quantile(x: &[f64], tau: f64) -> f64 {
    Data::new(x.to_vec()).quantile(tau)
}

pub fn cell(worker: &str, planner: Planner, rows: &[&Row]) -> Cell {
    let times: Vec<f64> = rows.iter().map(|r| r.completion_s).collect();
    let (mean, sd, ci) = mean_ci(&times);
    Cell {
        worker: worker.into(),
        planner: planner.to_string(),
        n: rows.len(),
        mean_s: mean,
        std_s: sd,
        ci95_s: ci,
        p90_s: quantile(&times, 0.90),
        p95_s: quantile(&times, 0.95),
        max_s: times.iter().copied().fold(f64::NAN, f64::max),
        incomplete: rows.iter().filter(|r| !r.completed).count(),
        failed_actions: rows.iter().map(|r| r.failed_actions).sum(),
        conflicts: rows.iter().map(|r| r.conflicts).sum(),
        safety: cell_safety(rows),
    }
}

/// The completion times of planners a and b on the seeds both ran, in a's row order.
fn pairs(rows: &[Row], worker: &str, a: Planner, b: Planner) -> Vec<(f64, f64)> {
    let of = |p: Planner| {
        rows.iter()
            .filter(move |r| r.worker == worker && r.planner == p.name())
    };
    let b_time: std::collections::HashMap<u64, f64> =
        of(b).map(|r| (r.seed, r.completion_s)).collect();
    of(a)
        .filter_map(|r| Some((r.completion_s, *b_time.get(&r.seed)?)))
        .collect()
}

fn paired_tail(rows: &[Row], worker: &str, a: Planner, b: Planner) -> PairedTail {
    let pairs = pairs(rows, worker, a, b);
    let p95 = |picked: &[usize]| {
        let (x, y): (Vec<f64>, Vec<f64>) = picked.iter().map(|i| pairs[*i]).unzip();
        quantile(&x, 0.95) - quantile(&y, 0.95)
    };
    // The resamples' generator is fixed by the worker: every comparison of a worker resamples
    // the same seeds (common resamples), so the same rows give the same interval, in one
    // process or merged from shards, whichever planners they are of.
    let stream = worker.bytes().fold(0xcbf2_9ce4_8422_2325_u64, |h, c| {
        (h ^ c as u64).wrapping_mul(0x100_0000_01b3)
    });
    let mut rng = ChaCha8Rng::seed_from_u64(stream);
    let n = pairs.len();
    let mut boot: Vec<f64> = (0..if n > 1 { BOOTSTRAP } else { 0 })
        .map(|_| {
            let picked: Vec<usize> = (0..n).map(|_| rng.random_range(0..n)).collect();
            p95(&picked)
        })
        .collect();
    boot.sort_by(f64::total_cmp);
    PairedTail {
        worker: worker.into(),
        a: a.to_string(),
        b: b.to_string(),
        n,
        p95_diff_s: p95(&(0..n).collect::<Vec<_>>()),
        ci95_s: [quantile(&boot, 0.025), quantile(&boot, 0.975)],
        resamples: boot.len(),
    }
}

fn paired(rows: &[Row], worker: &str, a: Planner, b: Planner) -> Paired {
    let diffs: Vec<f64> = pairs(rows, worker, a, b)
        .iter()
        .map(|(x, y)| x - y)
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

fn calibration(rows: &[Row], worker: &str) -> Calibration {
    let robust: Vec<&Row> = rows
        .iter()
        .filter(|r| r.worker == worker && r.planner == Planner::Robust.name())
        .collect();
    let count: usize = robust.iter().map(|r| r.predictions).sum();
    let n = count.max(1) as f64;
    let mean = |f: fn(&Row) -> f64| robust.iter().map(|r| f(r)).sum::<f64>() / n;
    let robot_actions: usize = robust.iter().map(|r| r.robot_estimates).sum();
    let robot_n = robot_actions.max(1) as f64;
    let robot_mean = |f: fn(&Row) -> f64| robust.iter().map(|r| f(r)).sum::<f64>() / robot_n;
    let ahead: usize = robust.iter().map(|r| r.ahead_predictions).sum();
    let ahead_mean =
        |f: fn(&Row) -> f64| robust.iter().map(|r| f(r)).sum::<f64>() / ahead.max(1) as f64;
    Calibration {
        worker: worker.into(),
        predictions: count,
        mean_abs_error_s: mean(|r| r.abs_error_sum_s),
        mean_error_s: mean(|r| r.error_sum_s),
        within_3_sigma: mean(|r| r.within_3_sigma as f64),
        mean_half_width_s: mean(|r| r.half_width_sum_s),
        robot_actions,
        robot_within: robot_mean(|r| r.robot_within as f64),
        robot_mean_half_width_s: robot_mean(|r| r.robot_half_width_sum_s),
        ahead_predictions: ahead,
        ahead_within: ahead_mean(|r| r.ahead_within as f64),
        ahead_mean_half_width_s: ahead_mean(|r| r.ahead_half_width_sum_s),
        recognised: mean(|r| r.recognised as f64),
    }
}

/// A sweep's statistics: `tandem compare --json` (with `wall_s` under `--timing`).
#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    pub cells: Vec<Cell>,
    pub paired: Vec<Paired>,
    pub paired_p95: Vec<PairedTail>,
    pub calibration: Vec<Calibration>,
}

/// The cells, the paired comparisons of means and of P95 (robust vs baseline, vs adaptive and
/// vs the human alone) and the calibration, per worker.
pub fn summarise(rows: &[Row]) -> Summary {
    let mut cells = Vec::new();
    let mut pairs = Vec::new();
    let mut tails = Vec::new();
    let mut calib = Vec::new();
    for w in WORKERS {
        for p in PLANNERS {
            let rs: Vec<&Row> = rows
                .iter()
                .filter(|r| r.worker == w && r.planner == p.name())
                .collect();
            cells.push(cell(w, p, &rs));
        }
        for b in [Planner::Baseline, Planner::Adaptive, Planner::Human] {
            pairs.push(paired(rows, w, Planner::Robust, b));
            tails.push(paired_tail(rows, w, Planner::Robust, b));
        }
        calib.push(calibration(rows, w));
    }
    Summary {
        cells,
        paired: pairs,
        paired_p95: tails,
        calibration: calib,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(planner: Planner, seed: u64, completion_s: f64) -> Row {
        Row {
            worker: "lazy".into(),
            planner: planner.to_string(),
            seed,
            completed: true,
            completion_s,
            ..Row::default()
        }
    }

    /// The tail's paired difference: robust one second slower on every seed makes P95 one
    /// second higher, and every resample says so; with only its worst seed slower (by 5 s),
    /// P95 of 40 does not move, but the resamples that draw that seed often reach it.
    #[test]
    fn the_p95_difference_and_its_interval_follow_the_pairs() {
        let seeds = 0..40u64;
        let mut rows: Vec<Row> = seeds
            .clone()
            .flat_map(|s| {
                let base = 10.0 + s as f64 * 0.1;
                [
                    row(Planner::Robust, s, base + 1.0),
                    row(Planner::Baseline, s, base),
                ]
            })
            .collect();
        let t = paired_tail(&rows, "lazy", Planner::Robust, Planner::Baseline);
        assert_eq!(t.n, 40);
        assert!((t.p95_diff_s - 1.0).abs() < 1e-9, "{t:?}");
        assert!(
            (t.ci95_s[0] - 1.0).abs() < 1e-9 && (t.ci95_s[1] - 1.0).abs() < 1e-9,
            "{t:?}"
        );
        // Only the slowest seed differs, by 5 s.
        for r in rows.iter_mut().filter(|r| r.planner == "robust") {
            r.completion_s -= if r.seed == 39 { -4.0 } else { 1.0 };
        }
        let t = paired_tail(&rows, "lazy", Planner::Robust, Planner::Baseline);
        assert!(t.p95_diff_s.abs() < 1e-9, "{t:?}");
        assert!(t.ci95_s[0].abs() < 1e-9 && t.ci95_s[1] > 1.0, "{t:?}");
        // The same rows, the same interval; and so for another planner with the same times
        // (the human alone tying the baseline): every comparison resamples the same seeds.
        let again = paired_tail(&rows, "lazy", Planner::Robust, Planner::Baseline);
        assert_eq!(again.ci95_s, t.ci95_s);
        let twins: Vec<Row> = rows
            .iter()
            .filter(|r| r.planner == "baseline")
            .map(|r| row(Planner::Human, r.seed, r.completion_s))
            .collect();
        rows.extend(twins);
        let human = paired_tail(&rows, "lazy", Planner::Robust, Planner::Human);
        assert_eq!(human.ci95_s, t.ci95_s);
    }
}
