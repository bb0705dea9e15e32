//! What a comparison crosses and what it keeps of each episode: the workers and planners, the
//! jobs (worker × planner × seed, in a fixed order) and one row per episode, which
//! `tandem compare` writes, `tandem merge` reads and the statistics summarise.

use tandem_cosim::{EpisodeResult, Planner};
use tandem_human::worker::WorkerProfile;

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

/// The rows' format, in a sweep's identity: raised when a column keeps its name but changes its
/// meaning, so that shards written before do not merge with shards written after. 2: the
/// coverage columns (`within_3_sigma`, `robot_within`, `ahead_within`) count the truth at most
/// the top of the interval, no longer inside a two-sided one.
pub const ROW_FORMAT: u32 = 2;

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
    /// how many at most the top of the robust planner's interval then (the column keeps its old
    /// name),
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
    /// The robots' placed actions with an estimate: how many, how many took no longer than the
    /// top of the interval the planner guarded against, and Σ of its half-width (the last columns: the
    /// older columns keep their places).
    pub robot_estimates: usize,
    pub robot_within: usize,
    pub robot_half_width_sum_s: f64,
    /// The plans' durations of the person's actions ahead (for actions the person then did):
    /// how many at most the top of the interval the plan guarded against, and Σ its half-width.
    pub ahead_predictions: usize,
    pub ahead_within: usize,
    pub ahead_half_width_sum_s: f64,
}

impl Row {
    pub fn new(job: &Job, r: &EpisodeResult) -> Row {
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
            within_3_sigma: p.iter().filter(|q| q.within_top()).count(),
            half_width_sum_s: p.iter().map(|q| q.half_width_s).sum(),
            recognised: p.iter().filter(|q| q.recognised_correctly).count(),
            min_arm_separation_m: r.safety.min_arm_separation_m,
            arm_path_waits: r.safety.arm_path_waits,
            robot_estimates: r.actions.iter().filter_map(|a| a.within_top()).count(),
            robot_within: r
                .actions
                .iter()
                .filter(|a| a.within_top() == Some(true))
                .count(),
            robot_half_width_sum_s: r.actions.iter().filter_map(|a| a.half_width_s).sum(),
            ahead_predictions: r.ahead.len(),
            ahead_within: r.ahead.iter().filter(|q| q.within_top()).count(),
            ahead_half_width_sum_s: r.ahead.iter().map(|q| q.half_width_s).sum(),
        }
    }

    /// The column names, as `to_csv` writes the fields.
    /// Rows as a shard file holds them: (job index, the CSV fields after it).
    pub fn shard_lines(rows: &[Row]) -> Vec<(usize, String)> {
        rows.iter().map(|r| (r.job, r.to_csv())).collect()
    }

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
