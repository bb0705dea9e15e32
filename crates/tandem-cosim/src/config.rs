//! One episode's settings, which the loop, the truth and paired episodes all read.

use std::sync::Arc;

use tandem_human::worker::WorkerProfile;

use crate::calibrate::CalibrationSet;
use crate::plan::Planner;

/// One episode's settings.
#[derive(Debug, Clone, PartialEq)]
pub struct EpisodeConfig {
    pub worker: WorkerProfile,
    pub planner: Planner,
    pub seed: u64,
    /// The episode ends, incomplete, at this simulated time.
    pub time_limit_s: f64,
    /// While the robot waits, plan again this often.
    pub replan_period_s: f64,
    /// The calibration scores of the line's earlier cycles ([`warm_up`]); none: the first.
    pub earlier: Arc<CalibrationSet>,
}

/// Where an episode ends, incomplete, unless told otherwise (simulated seconds).
pub const TIME_LIMIT_S: f64 = 120.0;

impl EpisodeConfig {
    pub fn new(worker: WorkerProfile, planner: Planner, seed: u64) -> EpisodeConfig {
        EpisodeConfig {
            worker,
            planner,
            seed,
            time_limit_s: TIME_LIMIT_S,
            replan_period_s: 0.5,
            earlier: Arc::default(),
        }
    }

    /// The same episode after the line's earlier cycles that gave `earlier`.
    pub fn after(self, earlier: Arc<CalibrationSet>) -> EpisodeConfig {
        EpisodeConfig { earlier, ..self }
    }
}
