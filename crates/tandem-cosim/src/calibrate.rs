//! Calibrating the robust planner's intervals from the belief's own record (split conformal
//! prediction, online): four times a second the belief predicts what remains of the human's
//! current action; when it then sees the action finished, each of those predictions gets a
//! score, its error in units of its spread, `|seen end − t − t̄| / (σ + FLOOR_S)`. The interval
//! the planner guards against is `t̄ ± q·(σ + FLOOR_S)` with `q` the scores' conformal
//! `1 − ALPHA` quantile. Everything here is observed: the predictions are the belief's, the
//! ends are when the belief saw the person free again (the part set down, the hand back up).

use tandem_task::ActionId;

/// The share of predictions the interval may miss.
pub const ALPHA: f64 = 0.05;
/// Before any score, the paper's interval: 3σ.
pub const PRIOR: f64 = 3.0;
/// The spread no prediction is sharper than, seconds: the belief sees a set-down only when the
/// camera has confirmed it over three of its frames at 30 Hz, so an action's end is known to
/// about a tenth of a second, however sure the model is.
pub const FLOOR_S: f64 = 0.1;

/// The record the calibration learns from.
#[derive(Debug, Clone, Default)]
pub struct Calibrator {
    /// Predictions of actions not yet seen finished: action, time, t̄, σ.
    open: Vec<(ActionId, f64, f64, f64)>,
    /// The scores of the predictions whose action the belief saw finished, kept sorted (the
    /// planner asks for their quantile at every plan).
    scores: Vec<f64>,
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
                let error = (t - at - remaining).abs();
                self.scores.push(error / (sigma + FLOOR_S));
            }
        }
        self.scores.sort_by(f64::total_cmp);
        self.forget(action);
    }

    /// The action was left unfinished (or was another): its predictions cannot be scored.
    pub fn forget(&mut self, action: ActionId) {
        self.open.retain(|(a, ..)| *a != action);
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
        assert_eq!(c.multiplier(), PRIOR);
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
        let q = c.multiplier();
        assert!(q < 1.0 && q > 0.5, "{q}");
    }
}
