//! `tandem compare`'s and `tandem merge`'s report of a sweep's statistics
//! ([`tandem_lab::stats`]): the tables, or the JSON.

use serde::Serialize;
use tandem_lab::stats::{summarise, Summary, BOOTSTRAP};
use tandem_lab::sweep::Row;

use crate::UsageError;

/// `compare --json`: the summary, and the wall-clock time when asked for.
#[derive(Serialize)]
struct Output<'a> {
    #[serde(flatten)]
    summary: &'a Summary,
    #[serde(skip_serializing_if = "Option::is_none")]
    wall_s: Option<f64>,
}

/// Prints the summary of a whole sweep's rows: the table, or the JSON (`wall_s` only when
/// given).
pub fn report(rows: &[Row], seeds: u64, json: bool, wall_s: Option<f64>) -> Result<(), UsageError> {
    let summary = summarise(rows);
    if json {
        let out = Output {
            summary: &summary,
            wall_s,
        };
        let text = serde_json::to_string(&out).map_err(|e| UsageError(e.to_string()))?;
        println!("{text}");
        return Ok(());
    }
    print_table(&summary, seeds);
    if let Some(wall) = wall_s {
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

pub fn print_table(summary: &Summary, seeds: u64) {
    let (cells, pairs, calib) = (&summary.cells, &summary.paired, &summary.calibration);
    println!("Completion time, {seeds} seeds per cell (the same seeds in every cell):");
    println!(
        "  {:<10} {:<9} {:>8} {:>7} {:>19} {:>7} {:>7} {:>7} {:>5} {:>7} {:>9}  {:>6}",
        "worker",
        "planner",
        "mean s",
        "std s",
        "95% CI s",
        "P90 s",
        "P95 s",
        "max s",
        "compl",
        "failed",
        "conflicts",
        "paper"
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
            "  {:<10} {:<9} {:>8.2} {:>7.2}     [{:>6.2}, {:>6.2}] {:>7.2} {:>7.2} {:>7.2} {:>5} {:>7} {:>9}  {:>6}",
            c.worker,
            c.planner,
            c.mean_s,
            c.std_s,
            c.ci95_s[0],
            c.ci95_s[1],
            c.p90_s,
            c.p95_s,
            c.max_s,
            c.n - c.incomplete,
            c.failed_actions,
            c.conflicts,
            paper
        );
    }
    println!(
        "Safety (every body region against every arm; forces from each contact's dynamics, as a \
         fraction of the region's limit):"
    );
    println!(
        "  {:<10} {:<9} {:>9} {:>6} {:>11} {:>10} {:>15} {:>16} {:>10} {:>11}",
        "worker",
        "planner",
        "min sep m",
        "stops",
        "slowed s/ep",
        "below S_p s",
        "robot contacts",
        "person contacts",
        "max F/limit",
        "exceedances"
    );
    for c in cells {
        let s = &c.safety;
        println!(
            "  {:<10} {:<9} {:>9.3} {:>6} {:>11.2} {:>10.3} {:>15} {:>16} {:>10.2} {:>11}",
            c.worker,
            c.planner,
            s.min_separation_m,
            s.protective_stops,
            s.mean_slowdown_s,
            s.below_protective_s,
            s.contacts_while_moving,
            s.contacts_by_person,
            s.max_force_fraction,
            s.exceedances
        );
    }
    if cells
        .iter()
        .any(|c| c.safety.min_arm_separation_m.is_some())
    {
        println!("Arms (several robots; starts held back because two arms' paths would meet):");
        println!(
            "  {:<10} {:<9} {:>13} {:>14}",
            "worker", "planner", "min arm sep m", "held back /ep"
        );
        for c in cells {
            let s = &c.safety;
            println!(
                "  {:<10} {:<9} {:>13.3} {:>14.1}",
                c.worker,
                c.planner,
                s.min_arm_separation_m.unwrap_or(f64::INFINITY),
                s.mean_arm_path_waits.unwrap_or(0.0)
            );
        }
    }
    println!("Paired differences (a − b, same seed; a win: a faster by more than 1 ms):");
    for p in pairs {
        println!(
            "  {:<10} {} − {:<9} {:>+7.2} s  95% CI [{:>+6.2}, {:>+6.2}]  wins {:>3}  ties {:>3}  losses {:>3}",
            p.worker, p.a, p.b, p.mean_diff_s, p.ci95_s[0], p.ci95_s[1], p.wins, p.ties, p.losses
        );
    }
    println!("Paired tails (P95 of a − P95 of b, same seeds; 95% interval from {BOOTSTRAP} resamples of the seeds):");
    for p in &summary.paired_p95 {
        println!(
            "  {:<10} {} − {:<9} {:>+7.2} s  95% CI [{:>+6.2}, {:>+6.2}]",
            p.worker, p.a, p.b, p.p95_diff_s, p.ci95_s[0], p.ci95_s[1]
        );
    }
    println!("Prediction of the human's remaining time (robust planner's episodes):");
    for c in calib {
        println!(
            "  {:<10} {:>5} predictions  mean |error| {:.2} s  mean error {:+.2} s  truth at most the planner's top {:>5.1}% (top: mean + {:.2} s on average)  action named right {:>5.1}%",
            c.worker,
            c.predictions,
            c.mean_abs_error_s,
            c.mean_error_s,
            100.0 * c.within_3_sigma,
            c.mean_half_width_s,
            100.0 * c.recognised
        );
    }
    println!("Prediction of the robots' durations (robust planner's episodes, placed actions):");
    for c in calib {
        println!(
            "  {:<10} {:>5} actions  duration at most the planner's top {:>5.1}% (top: mean + {:.2} s on average)",
            c.worker,
            c.robot_actions,
            100.0 * c.robot_within,
            c.robot_mean_half_width_s
        );
    }
    println!("The plans' durations of the person's actions ahead (robust planner's episodes, actions the person then did):");
    for c in calib {
        println!(
            "  {:<10} {:>5} predictions  truth at most the planner's top {:>5.1}% (top: mean + {:.2} s on average)",
            c.worker,
            c.ahead_predictions,
            100.0 * c.ahead_within,
            c.ahead_mean_half_width_s
        );
    }
}
