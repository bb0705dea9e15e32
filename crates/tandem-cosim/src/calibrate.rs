//! Calibrating the robust planner's intervals from the decision side's own record (split
//! conformal prediction, online), for the person and for each robot.
//!
//! The person: four times a second the belief predicts what remains of the human's current
//! action; when it then sees the action finished, each of those predictions gets a score, its
//! error in units of its spread, `|seen end − t − t̄| / (σ + FLOOR_S)`. A robot: when its own
//! controller reports an action placed, the duration the plan gave it is scored the same way
//! against the duration the robot measured ([`crate::timing`]). The interval the planner guards
//! against is `t̄ ± q·(σ + FLOOR_S)` with `q` the scores' conformal `1 − ALPHA` quantile.
//! Everything here is observed: the predictions are the decision side's, the ends are when the
//! belief saw the person free again (the part set down, the hand back up) or the robot's own
//! report.

use tandem_task::ActionId;

/// The share of predictions the interval may miss.
pub const ALPHA: f64 = 0.05;
/// Before any score, the paper's interval: 3σ.
pub const PRIOR: f64 = 3.0;
/// The spread no prediction is sharper than, seconds: the belief sees a set-down only when the
/// camera has confirmed it over three of its frames at 30 Hz, so an action's end is known to
/// about a tenth of a second, however sure the model is. A robot knows its own end better; the
/// same floor keeps a duration its model is sure of calibratable, on the same scale.
pub const FLOOR_S: f64 = 0.1;

/// Scores of past predictions and the multiplier they give the next interval.
#[derive(Debug, Clone, Default)]
pub struct Conformal {
    /// Kept sorted: the planner asks for their quantile at every plan.
    scores: Vec<f64>,
}

impl Conformal {
    /// A prediction `predicted_s` of spread `sigma_s` turned out to be `seen_s`: its error
    /// in units of its spread (plus the floor). The interval is `predicted ± q·(σ + floor)`.
    pub fn score_scaled(&mut self, predicted_s: f64, sigma_s: f64, seen_s: f64) {
        self.push((seen_s - predicted_s).abs() / (sigma_s + FLOOR_S));
    }

    /// A prediction `predicted_s` whose model already spans `± spread_s` turned out to be
    /// `seen_s`: its error beyond that span, in units of the floor. The interval is
    /// `predicted ± (spread + q·floor)`.
    pub fn score_beyond(&mut self, predicted_s: f64, spread_s: f64, seen_s: f64) {
        self.push(((seen_s - predicted_s).abs() - spread_s) / FLOOR_S);
    }

    fn push(&mut self, score: f64) {
        let at = self.scores.partition_point(|s| *s < score);
        self.scores.insert(at, score);
    }

    /// The multiplier q: the conformal quantile of the scores (the ⌈(n + 1)(1 − α)⌉-th
    /// smallest; the largest while there are too few for it), [`PRIOR`] before any.
    pub fn multiplier(&self) -> f64 {
        let n = self.scores.len();
        if n == 0 {
            return PRIOR;
        }
        let rank = ((n + 1) as f64 * (1.0 - ALPHA)).ceil() as usize;
        self.scores[rank.clamp(1, n) - 1]
    }

    /// The half-width of the interval around a prediction of spread `sigma_s`, seconds.
    pub fn half_width(&self, sigma_s: f64) -> f64 {
        self.multiplier() * (sigma_s + FLOOR_S)
    }

    /// What the interval adds to a model's own span (`score_beyond`): q·floor, seconds; below
    /// 0 when the errors stayed inside the spans.
    pub fn margin_s(&self) -> f64 {
        self.multiplier() * FLOOR_S
    }

    /// How many predictions have been scored.
    #[cfg(test)]
    pub fn len(&self) -> usize {
        self.scores.len()
    }
}

/// The person's record: the belief's predictions of the current action, scored when it sees
/// the action end.
#[derive(Debug, Clone, Default)]
pub struct Calibrator {
    /// Predictions of actions not yet seen finished: action, time, t̄, σ.
    open: Vec<(ActionId, f64, f64, f64)>,
    scores: Conformal,
}

impl Calibrator {
    /// The belief predicted at `t` that `remaining_s` (spread `sigma_s`) remains of `action`.
    pub fn predicted(&mut self, action: ActionId, t: f64, remaining_s: f64, sigma_s: f64) {
        self.open.push((action, t, remaining_s, sigma_s));
    }

    /// The belief saw `action` finished at `t`: its predictions are scored.
    pub fn finished(&mut self, action: ActionId, t: f64) {
        if !t.is_finite() {
            self.forget(action);
            return;
        }
        for (a, at, remaining, sigma) in &self.open {
            if *a == action {
                self.scores.score_scaled(at + remaining, *sigma, t);
            }
        }
        self.forget(action);
    }

    /// The action was left unfinished (or was another): its predictions cannot be scored.
    pub fn forget(&mut self, action: ActionId) {
        self.open.retain(|(a, ..)| *a != action);
    }

    /// The half-width of the interval around a prediction of spread `sigma_s`, seconds.
    pub fn half_width(&self, sigma_s: f64) -> f64 {
        self.scores.half_width(sigma_s)
    }

    /// How many predictions have been scored.
    #[cfg(test)]
    pub fn scored(&self) -> usize {
        self.scores.len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A worker the model expects to take 1 s per action, who takes 2 s: the first action's
    /// predictions miss, and from then on the interval is wide enough for an error that size.
    #[test]
    fn the_interval_grows_to_cover_the_errors_it_has_seen() {
        let mut c = Calibrator::default();
        assert_eq!(c.scores.multiplier(), PRIOR);
        let a = ActionId(0);
        for k in 0..8 {
            let t = 0.25 * k as f64;
            // Predicted: the action ends at 1 s; it ends at 2 s.
            c.predicted(a, t, (1.0 - t).max(0.0), 0.02);
        }
        c.finished(a, 2.0);
        assert_eq!(c.scored(), 8);
        // The largest error, 1 s at a spread of 0.12 s: covered by the next interval.
        assert!(c.half_width(0.02) >= 1.0 - 1e-9, "{}", c.half_width(0.02));
        // Another action's predictions are not scored by this end, and forgetting drops them.
        c.predicted(ActionId(1), 2.0, 1.0, 0.02);
        c.finished(a, 3.0);
        assert_eq!(c.scored(), 8);
        c.forget(ActionId(1));
        c.finished(ActionId(1), 3.0);
        assert_eq!(c.scored(), 8);
    }

    /// With many scores the quantile, not the largest: one outlier in a hundred does not set
    /// the interval.
    #[test]
    fn with_enough_scores_one_outlier_does_not_set_the_width() {
        let mut c = Calibrator::default();
        for k in 0..100 {
            let a = ActionId(k);
            let error = if k == 0 {
                10.0
            } else {
                0.1 * (k % 10) as f64 / 10.0
            };
            c.predicted(a, 0.0, 1.0, 0.0);
            c.finished(a, 1.0 + error);
        }
        let q = c.scores.multiplier();
        assert!(q < 1.0 && q > 0.5, "{q}");
    }
}
