//! What the decision side asks of the robots — their own motion planner and executor — and
//! why a robot may refuse a start. The simulated cell, a replayed log and the robot model all
//! answer through it.

use serde::{Deserialize, Serialize};
use tandem_task::ActionId;

/// Why a robot did not start an action.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Refusal {
    /// It cannot plan the motion (a waypoint out of reach).
    Unplannable,
    /// Its path would come closer than the arms' clearance to the path of arm `by` (what
    /// that arm has still to do, or where it stands if `idle`).
    PathConflict {
        by: usize,
        idle: bool,
        clearance_m: f64,
    },
}

/// What the decision side asks of the robots: their own motion planner and executor.
pub trait RobotIo {
    /// The planned length at full speed of action `a` for robot `r` from where it stands (or
    /// where its present motion ends), the objects where `seen` puts them; `None`: it cannot
    /// plan it.
    fn planned(&mut self, r: usize, a: ActionId, seen: &[[f64; 3]]) -> Option<f64>;
    /// Starts robot `r` on `a`: its motion's planned length, or why it did not start.
    fn dispatch(&mut self, r: usize, a: ActionId, seen: &[[f64; 3]]) -> Result<f64, Refusal>;
}
