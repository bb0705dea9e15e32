//! A trial's planar strokes as `tandem fit --per-trial --json` prints them.

use serde::Serialize;
use tandem_human::extract::{Extraction, StrokeCount};

use crate::LabError;

/// Below this trajectory SNR extracted strokes explain a trial poorly. (Not an axis's R²: on an
/// axis that hardly moves, the tracker's noise alone holds R² below any fixed bar.)
pub const POOR_TRAJECTORY_DB: f64 = 20.0;

/// A `--strokes` count: `auto`, or a number ≥ 1.
pub fn stroke_count(s: &str) -> Result<StrokeCount, LabError> {
    match s {
        "auto" => Ok(StrokeCount::Auto),
        n => match n.parse::<usize>() {
            Ok(n) if n >= 1 => Ok(StrokeCount::Exactly(n)),
            _ => Err(LabError::StrokeCount(s.to_string())),
        },
    }
}

/// One stroke of the kinematic theory's planar model.
#[derive(Debug, Clone, Serialize)]
pub struct StrokeReport {
    #[serde(rename = "D")]
    pub d: f64,
    pub t0: f64,
    pub mu: f64,
    pub sigma: f64,
    pub theta_s: f64,
    pub theta_e: f64,
}

/// A trial's extraction: its strokes and how well they explain it.
#[derive(Debug, Clone, Serialize)]
pub struct TrialReport {
    pub trial: String,
    pub strokes: Vec<StrokeReport>,
    pub snr_velocity_db: f64,
    pub snr_trajectory_db: f64,
    /// Position R² per axis against the samples as given (none for an axis that never moves).
    pub r2: [Option<f64>; 2],
}

impl TrialReport {
    pub fn new(trial: &str, e: &Extraction) -> TrialReport {
        TrialReport {
            trial: trial.to_string(),
            strokes: e
                .movement
                .strokes
                .iter()
                .map(|s| StrokeReport {
                    d: s.d,
                    t0: s.t0,
                    mu: s.mu,
                    sigma: s.sigma,
                    theta_s: s.theta_s,
                    theta_e: s.theta_e,
                })
                .collect(),
            snr_velocity_db: e.snr_velocity_db,
            snr_trajectory_db: e.snr_trajectory_db,
            r2: e.r2,
        }
    }

    /// Whether the strokes explain the trial poorly.
    pub fn poor(&self) -> bool {
        self.snr_trajectory_db < POOR_TRAJECTORY_DB
    }
}
