//! The robot's timing model: how long each action would take it from its present state, and
//! how sure it is.
//!
//! The estimate is the planned motion (IK and the time law, from the arm as it stands and the
//! objects where the camera last saw them — no physics is stepped) times a correction learned
//! online from the robot's own executed actions: the ratio r = executed / forecast (the planned
//! motion times the safety forecast's factor), which takes in what the plan and the forecast
//! leave out (settling, tracking, slow-downs the forecast did not see). Its prior is r = 1,
//! worth two actions.
//!
//! How sure: the plan gives an action a spread, what the safety forecast makes of the person
//! working at either end of their own calibrated intervals, as far as it lengthens the
//! action ([`crate::plan`]), and the robust planner guards against mean + spread + margin. The
//! margin is calibrated on the robot's own record like the person's intervals
//! ([`crate::calibrate`], one-sided): each placed action's duration as the robot measured it,
//! how far it went beyond the top it was given. The record is
//! the robot's, one margin for all its actions, so the robust planner takes every robot
//! duration at the top of its interval together — a box on the robot's side, beside the
//! budget set on the human's independent deviations.

use std::collections::HashMap;

use tandem_task::ActionId;

use crate::calibrate::Conformal;

/// What the robot's timing says of an action before the plan sets it beside the person: its
/// planned motion with the learned correction, and the margin its calibration adds to the
/// spread the plan gives it ([`Conformal::margin_s`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RobotEstimate {
    pub motion_s: f64,
    pub margin_s: f64,
}

/// A robot duration as a plan gives it: the mean, its spread σ and the half-width of the
/// calibrated interval around the mean (0 for the planners that trust the mean), seconds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RobotDuration {
    pub mean_s: f64,
    pub sigma_s: f64,
    pub half_width_s: f64,
}

impl RobotDuration {
    /// A mean whose model reaches `spread_s` above it, with the calibrated `margin_s` beyond that
    /// (below 0 when the robot's errors stayed inside its spreads: the interval narrows, never
    /// below nothing).
    pub fn interval(mean_s: f64, spread_s: f64, margin_s: f64) -> RobotDuration {
        RobotDuration {
            mean_s,
            sigma_s: spread_s,
            half_width_s: (spread_s + margin_s).max(0.0),
        }
    }

    /// The duration the plan works with: the top of the interval.
    pub fn guarded_s(&self) -> f64 {
        self.mean_s + self.half_width_s
    }
}

/// The prior on the ratio executed / forecast: its mean and its weight (actions).
const PRIOR_RATIO: f64 = 1.0;
const PRIOR_WEIGHT: f64 = 2.0;

#[derive(Debug, Clone, Default)]
pub struct RobotTiming {
    /// Planned motion lengths from the arm's present state (`None`: it cannot).
    planned: HashMap<ActionId, Option<f64>>,
    /// Executed / forecast ratios of the actions placed so far.
    ratios: Vec<f64>,
    /// The placed actions' durations against what the plans gave them, earlier cycles'
    /// included; and this episode's own, for the next cycle.
    scores: Conformal,
    own: Vec<f64>,
}

impl RobotTiming {
    pub fn new() -> RobotTiming {
        RobotTiming::default()
    }

    /// Starts the calibration from earlier cycles' scores of this robot.
    pub fn with_prior(scores: &[f64]) -> RobotTiming {
        RobotTiming {
            scores: Conformal::with_prior(scores),
            ..RobotTiming::default()
        }
    }

    /// This episode's own scores.
    pub fn own_scores(&self) -> &[f64] {
        &self.own
    }

    /// The arm moved (an action ended): every motion must be planned again.
    pub fn arm_moved(&mut self) {
        self.planned.clear();
    }

    /// An action was placed in `executed_s` (as the robot measured it): against its forecast
    /// `forecast_s` for the correction, and against what the plan gave it, `given`, for the
    /// calibration.
    pub fn learn(&mut self, forecast_s: f64, given: Option<RobotDuration>, executed_s: f64) {
        if !executed_s.is_finite() {
            return;
        }
        if forecast_s > 0.0 {
            self.ratios.push(executed_s / forecast_s);
        }
        if let Some(g) = given {
            let score = self.scores.score_beyond(g.mean_s, g.sigma_s, executed_s);
            if score.is_finite() {
                self.own.push(score);
            }
        }
    }

    /// The correction now: the mean ratio executed / forecast.
    pub fn correction(&self) -> f64 {
        let n = self.ratios.len() as f64 + PRIOR_WEIGHT;
        (PRIOR_WEIGHT * PRIOR_RATIO + self.ratios.iter().sum::<f64>()) / n
    }

    /// The estimate of `a`, its motion planned by `plan` if not known yet; `None` if the
    /// robot cannot do it from here.
    pub fn estimate(
        &mut self,
        a: ActionId,
        plan: impl FnOnce() -> Option<f64>,
    ) -> Option<RobotEstimate> {
        let planned = (*self.planned.entry(a).or_insert_with(plan))?;
        Some(RobotEstimate {
            motion_s: planned * self.correction(),
            margin_s: self.scores.margin_s(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::calibrate::{FLOOR_S, PRIOR};

    /// Every execution 1.5× its forecast: the correction moves there; an interval that missed
    /// widens until it covers an error that size, and narrows again as the errors shrink.
    #[test]
    fn the_correction_learns_the_ratio_and_the_interval_its_errors() {
        let mut t = RobotTiming::new();
        let a = ActionId(0);
        let first = t.estimate(a, || Some(2.0)).unwrap();
        let prior = RobotEstimate {
            motion_s: 2.0,
            margin_s: PRIOR * FLOOR_S,
        };
        assert_eq!(first, prior);
        let spread_s = 0.05;
        let given = |e: RobotEstimate| RobotDuration::interval(e.motion_s, spread_s, e.margin_s);
        let mut missed = Vec::new();
        let mut halves = Vec::new();
        for _ in 0..60 {
            let g = given(t.estimate(a, || unreachable!("cached")).unwrap());
            if (3.0 - g.mean_s).abs() > g.half_width_s {
                missed.push(halves.len());
            }
            halves.push(g.half_width_s);
            t.learn(2.0, Some(g), 3.0);
        }
        let e = t.estimate(a, || None).unwrap();
        assert!(
            (e.motion_s - 2.0 * (2.0 + 60.0 * 1.5) / 62.0).abs() < 1e-9,
            "{e:?}"
        );
        // The prior's 0.05 + 3 × 0.1 s misses the first 1 s error; the next interval covers an
        // error that size, and with enough scores the quantile lets the first go.
        assert_eq!(missed, [0]);
        assert!(halves[1] >= 1.0 - 1e-9, "{halves:?}");
        assert!(halves[59] < 0.6 * halves[1], "{halves:?}");
        // Planned again after the arm moves.
        t.arm_moved();
        assert_eq!(t.estimate(a, || None), None);
    }

    /// A robot whose durations fall inside the spreads it was given: the margin turns
    /// negative and narrows the interval, never below nothing.
    #[test]
    fn errors_inside_the_spread_narrow_the_interval() {
        let mut t = RobotTiming::new();
        let a = ActionId(0);
        for _ in 0..5 {
            let e = t.estimate(a, || Some(2.0)).unwrap();
            t.learn(
                2.0,
                Some(RobotDuration::interval(e.motion_s, 0.5, e.margin_s)),
                2.05,
            );
        }
        let e = t.estimate(a, || None).unwrap();
        // The largest score: (0.05 − 0.5) / 0.1 = −4.5 … margin −0.45 s (the mean has moved a
        // little toward 2.05, so slightly less negative).
        assert!(e.margin_s < -0.4 && e.margin_s > -0.5, "{e:?}");
        assert!(
            (RobotDuration::interval(2.0, 0.5, e.margin_s).half_width_s - 0.5 - e.margin_s).abs()
                < 1e-12
        );
        assert_eq!(
            RobotDuration::interval(2.0, 0.2, e.margin_s).half_width_s,
            0.0
        );
    }
}
