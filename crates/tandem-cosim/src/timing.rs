//! The robot's timing model: how long each action would take it from its present state, and
//! how sure it is.
//!
//! The estimate is the planned motion (IK to the waypoints and the time law, from the arm as
//! it stands and the objects where the camera last saw them — no physics is stepped) times a
//! correction learned online from the robot's own executed actions: the ratio r = executed /
//! planned, which takes in what the plan leaves out (settling, tracking, slow-downs and stops
//! for the hand). Its prior is r = 1 with a spread of 0.1, worth two actions; the predictive
//! spread of the next ratio is s √(1 + 1/n) with n the actions seen (prior included), and σ
//! (the planner's 3σ half-width) is 3 s √(1 + 1/n) × planned.
//!
//! The correction is one factor for every action, so its error is shared: the worst case of
//! a shared error is every action at the top of its interval together. The robust planner
//! therefore takes the robot's durations at mean + σ — a box on the robot's side, beside the
//! budget set on the human's independent deviations.

use std::collections::HashMap;

use tandem_task::ActionId;

/// A robot duration and the half-width of its uncertainty interval (3σ), seconds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RobotDuration {
    pub mean_s: f64,
    pub sigma_s: f64,
}

/// The prior on the ratio executed / planned: its mean, its spread and its weight (actions).
const PRIOR_RATIO: f64 = 1.0;
const PRIOR_SPREAD: f64 = 0.1;
const PRIOR_WEIGHT: f64 = 2.0;

#[derive(Debug, Clone)]
pub struct RobotTiming {
    /// Planned motion lengths from the arm's present state (`None`: it cannot).
    planned: HashMap<ActionId, Option<f64>>,
    /// Executed / planned ratios of the actions placed so far.
    ratios: Vec<f64>,
}

impl Default for RobotTiming {
    fn default() -> Self {
        RobotTiming::new()
    }
}

impl RobotTiming {
    pub fn new() -> RobotTiming {
        RobotTiming {
            planned: HashMap::new(),
            ratios: Vec::new(),
        }
    }

    /// The arm moved (an action ended): every motion must be planned again.
    pub fn arm_moved(&mut self) {
        self.planned.clear();
    }

    /// An action was placed: `executed_s` against its planned motion `planned_s`.
    pub fn learn(&mut self, planned_s: f64, executed_s: f64) {
        if planned_s > 0.0 && executed_s.is_finite() {
            self.ratios.push(executed_s / planned_s);
        }
    }

    /// The correction now: (mean ratio, predictive spread of the next one).
    pub fn correction(&self) -> (f64, f64) {
        let n = self.ratios.len() as f64 + PRIOR_WEIGHT;
        let mean = (PRIOR_WEIGHT * PRIOR_RATIO + self.ratios.iter().sum::<f64>()) / n;
        let squares: f64 = self.ratios.iter().map(|r| (r - mean).powi(2)).sum::<f64>()
            + PRIOR_WEIGHT * (PRIOR_SPREAD.powi(2) + (PRIOR_RATIO - mean).powi(2));
        let spread = (squares / n).sqrt() * (1.0 + 1.0 / n).sqrt();
        (mean, spread)
    }

    /// The duration of `a`, its motion planned by `plan` if not known yet; `None` if the
    /// robot cannot do it from here.
    pub fn duration(
        &mut self,
        a: ActionId,
        plan: impl FnOnce() -> Option<f64>,
    ) -> Option<RobotDuration> {
        let planned = (*self.planned.entry(a).or_insert_with(plan))?;
        let (ratio, spread) = self.correction();
        Some(RobotDuration {
            mean_s: planned * ratio,
            sigma_s: 3.0 * spread * planned,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_correction_learns_the_ratio_and_its_spread_shrinks() {
        let mut t = RobotTiming::new();
        let a = ActionId(0);
        let first = t.duration(a, || Some(2.0)).unwrap();
        assert!((first.mean_s - 2.0).abs() < 1e-12);
        // Every execution 1.5× its plan: the mean moves there; the spread first widens (the
        // evidence disagrees with the prior), then narrows as the evidence outweighs it.
        let mut sigmas = Vec::new();
        for _ in 0..60 {
            t.learn(2.0, 3.0);
            sigmas.push(t.duration(a, || unreachable!("cached")).unwrap().sigma_s);
        }
        let d = t.duration(a, || None).unwrap();
        assert!(
            (d.mean_s - 2.0 * (2.0 + 60.0 * 1.5) / 62.0).abs() < 1e-9,
            "{d:?}"
        );
        assert!(sigmas[0] > first.sigma_s, "{sigmas:?}");
        assert!(
            sigmas[59] < sigmas[9] && sigmas[59] < first.sigma_s,
            "{sigmas:?}"
        );
        // Planned again after the arm moves.
        t.arm_moved();
        assert_eq!(t.duration(a, || None), None);
    }
}
