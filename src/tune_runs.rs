//! What `tandem tune` measured at one speed scale: the lone robot's actions and, with
//! `--episodes`, the co-simulated episodes (printed, plotted, written to and merged from
//! shard rows).

use serde::{Deserialize, Serialize};

/// One robot action of the lone-robot run: the estimate the planner starts from (the planned
/// motion), the full-physics dry run, the execution.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Action {
    pub(crate) name: String,
    /// The planned motion at this speed (IK and the time law): the timing model's prior.
    pub(crate) estimated_s: f64,
    /// A dry run of the action in a copy of the world: with nobody near, the execution.
    pub(crate) dry_run_s: f64,
    pub(crate) executed_s: f64,
    /// The largest joint tracking error while it moved, rad.
    pub(crate) tracking_error_rad: f64,
    pub(crate) placed: bool,
    /// What happened, in words.
    pub(crate) outcome: String,
}

/// Co-simulated episodes at one speed scale.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Episodes {
    pub n: usize,
    /// Completion time: mean and 95% interval (an incomplete episode counts with its limit).
    pub mean_s: f64,
    pub ci95_s: [f64; 2],
    pub incomplete: usize,
    /// Mean time per episode the safety override cost the robot, s.
    pub ssm_slowdown_s: f64,
    /// Over all episodes: protective stops, parts the cup dropped, contacts while the arm moved.
    pub protective_stops: usize,
    pub drops: usize,
    pub contacts_while_moving: usize,
    /// The smallest hand–arm separation of any episode, m.
    pub min_separation_m: f64,
    /// Robot actions placed: mean of executed − estimated (s), and the largest tracking error.
    pub estimate_error_s: f64,
    pub tracking_error_rad: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Run {
    pub speed_scale: f64,
    pub(crate) actions: Vec<Action>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub episodes: Option<Episodes>,
}
