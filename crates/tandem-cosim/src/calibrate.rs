//! Calibrating the robust planner's intervals from the decision side's own record (split
//! conformal prediction, online), for the person and for each robot.
//!
//! The person: four times a second the belief predicts what remains of the human's current
//! action; when it then sees the action finished, each of those predictions gets a score, how
//! much longer it took than predicted in units of its spread, `(seen end − t − t̄) / (σ +
//! FLOOR_S)` (negative when it took less). A robot: when its own controller reports an action
//! placed, the duration the plan gave it is scored the same way against the duration the robot
//! measured ([`crate::timing`]). The top of the interval the planner guards against is
//! `t̄ + max(q, 0)·(σ + FLOOR_S)` with `q` the scores' conformal `1 − ALPHA` quantile; its
//! bottom, `t̄ − max(q', 0)·(σ + FLOOR_S)` with `q'` that of the scores with their signs turned.
//!
//! **One-sided.** The robust planner's worst case over its budget set takes every duration at
//! or above its mean (a makespan never shrinks when a duration grows), so the interval's top is
//! what it guards against, and it is calibrated on its own: the truth exceeds it in at most
//! `ALPHA` of predictions. A score that says the action took less than predicted never widens
//! the top. The bottom is calibrated the same way on the other side; only the robot's interval
//! reads it (the person at the fast end of theirs). (Two-sided scores `|seen − t̄|` had widened the top for errors of the other
//! sign: beside the natural worker, whom the model predicts too slow, the robot's interval
//! was ±7 s where its top needed 0.3 s.)
//! Everything here is observed: the predictions are the decision side's, the ends are when the
//! belief saw the person free again (the part set down, the hand back up) or the robot's own
//! report.
//!
//! An episode is one cycle of a line, a handful of actions: too few scores to calibrate on
//! alone. A line runs the same cycle again and again with the same person, so the calibration
//! starts from the scores of earlier cycles ([`CalibrationSet`], [`crate::warm_up`]), and
//! tells the person's predictions apart by the [`Situation`] they were made in: a prediction
//! before the adapter has seen the person finish anything, or during a pause, is calibrated on
//! earlier predictions made in the same situation.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};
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

/// How much longer than `predicted_s` (of spread `sigma_s`) it took, `seen_s`, in units of its
/// spread (plus the floor); negative when it took less.
fn score_scaled(predicted_s: f64, sigma_s: f64, seen_s: f64) -> f64 {
    (seen_s - predicted_s) / (sigma_s + FLOOR_S)
}

/// Scores of past predictions and the multiplier they give the next interval.
#[derive(Debug, Clone, Default)]
pub struct Conformal {
    /// Kept sorted: the planner asks for their quantile at every plan.
    scores: Vec<f64>,
}

impl Conformal {
    /// A prediction `predicted_s` whose model already reaches `spread_s` above it turned out
    /// to be `seen_s`: how far it went beyond that top, in units of the floor (negative when
    /// it stayed under). The interval's top is `predicted + spread + q·floor`.
    pub fn score_beyond(&mut self, predicted_s: f64, spread_s: f64, seen_s: f64) -> f64 {
        let score = (seen_s - predicted_s - spread_s) / FLOOR_S;
        self.push(score);
        score
    }

    /// Starts from earlier scores (of the same kind), sorted once.
    pub fn with_prior(scores: &[f64]) -> Conformal {
        let mut scores: Vec<f64> = scores.iter().copied().filter(|s| s.is_finite()).collect();
        scores.sort_by(f64::total_cmp);
        Conformal { scores }
    }

    /// A score that is not a number (a prediction that was not one) is not kept.
    fn push(&mut self, score: f64) {
        if !score.is_finite() {
            return;
        }
        let at = self.scores.partition_point(|s| *s < score);
        self.scores.insert(at, score);
    }

    /// The multiplier q: the conformal quantile of the scores (the ⌈(n + 1)(1 − α)⌉-th
    /// smallest; the largest while there are too few for it), [`PRIOR`] before any.
    pub fn multiplier(&self) -> f64 {
        self.rank().map_or(PRIOR, |k| self.scores[k - 1])
    }

    /// ⌈(n + 1)(1 − α)⌉, no more than n; `None` before any score.
    fn rank(&self) -> Option<usize> {
        let n = self.scores.len();
        let rank = ((n + 1) as f64 * (1.0 - ALPHA)).ceil() as usize;
        (n > 0).then(|| rank.clamp(1, n))
    }

    /// The multiplier of the interval's bottom: the conformal quantile of the scores with
    /// their signs turned (how much shorter than predicted), [`PRIOR`] before any.
    pub fn lower_multiplier(&self) -> f64 {
        let n = self.scores.len();
        self.rank().map_or(PRIOR, |k| -self.scores[n - k])
    }

    /// What the interval adds to a model's own span (`score_beyond`): q·floor, seconds; below
    /// 0 when the durations stayed under the spans' tops.
    pub fn margin_s(&self) -> f64 {
        self.multiplier() * FLOOR_S
    }

    /// How many predictions have been scored.
    #[cfg(test)]
    pub fn len(&self) -> usize {
        self.scores.len()
    }
}

/// What the belief knew when it made a prediction, as far as the calibration tells
/// predictions apart (Mondrian conformal prediction): how many of the person's actions it had
/// seen finished (the adapter's evidence grows with each) and whether the hand was paused
/// short of its goal (what remains of a pause is in no model). Both are observed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
pub struct Situation {
    pub finished: usize,
    pub paused: bool,
}

/// The scores of earlier cycles of the same line (the same person at the same bench, a
/// cycle being one episode), which the calibration starts from; and an episode's own, to
/// carry into the next cycle.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct CalibrationSet {
    /// The person's predictions: the situation each was made in, and its score.
    pub person: Vec<(Situation, f64)>,
    /// Per robot: its placed actions' scores (beyond the spread they were given).
    pub robots: Vec<Vec<f64>>,
}

impl CalibrationSet {
    /// Adds another cycle's scores.
    pub fn extend(&mut self, other: &CalibrationSet) {
        self.person.extend_from_slice(&other.person);
        if self.robots.len() < other.robots.len() {
            self.robots.resize(other.robots.len(), Vec::new());
        }
        for (mine, theirs) in self.robots.iter_mut().zip(&other.robots) {
            mine.extend_from_slice(theirs);
        }
    }

    pub fn is_empty(&self) -> bool {
        self.person.is_empty() && self.robots.iter().all(Vec::is_empty)
    }

    /// Robot `r`'s scores (none if the set has none for it).
    pub fn robot(&self, r: usize) -> &[f64] {
        self.robots.get(r).map_or(&[], Vec::as_slice)
    }
}

/// The fewest scores for which the conformal quantile exists: ⌈(n + 1)(1 − α)⌉ ≤ n from
/// n = 19 on (below, the interval that covers at 1 − α would be unbounded; up to n = 38 the
/// quantile is the largest score). A situation with fewer is calibrated with all the scores.
const MIN_SCORES: usize = 19;

/// Scores filed by the situation their predictions were made in: earlier cycles' and this
/// episode's own, which it also keeps apart for the next cycle.
#[derive(Debug, Clone, Default)]
struct Mondrian {
    all: Conformal,
    by_situation: BTreeMap<Situation, Conformal>,
    own: Vec<(Situation, f64)>,
}

impl Mondrian {
    fn with_prior(prior: &[(Situation, f64)]) -> Mondrian {
        let mut grouped: BTreeMap<Situation, Vec<f64>> = BTreeMap::new();
        for &(situation, score) in prior {
            grouped.entry(situation).or_default().push(score);
        }
        let all: Vec<f64> = prior.iter().map(|p| p.1).collect();
        Mondrian {
            all: Conformal::with_prior(&all),
            by_situation: grouped
                .into_iter()
                .map(|(situation, scores)| (situation, Conformal::with_prior(&scores)))
                .collect(),
            own: Vec::new(),
        }
    }

    fn file(&mut self, situation: Situation, score: f64) {
        self.all.push(score);
        self.by_situation.entry(situation).or_default().push(score);
    }

    fn add(&mut self, situation: Situation, score: f64) {
        if score.is_finite() {
            self.file(situation, score);
            self.own.push((situation, score));
        }
    }

    /// The scores a prediction in `situation` is calibrated on: its own once there are enough
    /// of them, else every score; `None` before any.
    fn calibrated_on(&self, situation: Situation) -> Option<&Conformal> {
        match self.by_situation.get(&situation) {
            Some(c) if c.scores.len() >= MIN_SCORES => Some(c),
            _ => (!self.all.scores.is_empty()).then_some(&self.all),
        }
    }
}

/// The person's record: the belief's predictions of the current action, scored when it sees
/// the action end, on top of the earlier cycles' scores.
#[derive(Debug, Clone, Default)]
pub struct Calibrator {
    /// Predictions not yet seen finished: action, situation, time, t̄, σ.
    open: Vec<(ActionId, Situation, f64, f64, f64)>,
    /// The person's actions seen finished in this episode.
    finished: usize,
    scores: Mondrian,
}

impl Calibrator {
    /// Starts from the earlier cycles' scores of the person.
    pub fn with_prior(prior: &[(Situation, f64)]) -> Calibrator {
        Calibrator {
            scores: Mondrian::with_prior(prior),
            ..Calibrator::default()
        }
    }

    /// The situation a prediction made now is in (`paused`: the hand is still, short of
    /// its goal).
    pub fn situation(&self, paused: bool) -> Situation {
        Situation {
            finished: self.finished,
            paused,
        }
    }

    /// The belief predicted at `t` that `remaining_s` (spread `sigma_s`) remains of `action`.
    pub fn predicted(
        &mut self,
        action: ActionId,
        situation: Situation,
        t: f64,
        remaining_s: f64,
        sigma_s: f64,
    ) {
        self.open.push((action, situation, t, remaining_s, sigma_s));
    }

    /// The belief saw `action` finished at `t`: its predictions are scored.
    pub fn finished(&mut self, action: ActionId, t: f64) {
        if !t.is_finite() {
            self.forget(action);
            return;
        }
        self.finished += 1;
        for &(_, situation, at, remaining, sigma) in self.open.iter().filter(|p| p.0 == action) {
            self.scores
                .add(situation, score_scaled(at + remaining, sigma, t));
        }
        self.forget(action);
    }

    /// The action was left unfinished (or was another): its predictions cannot be scored.
    pub fn forget(&mut self, action: ActionId) {
        self.open.retain(|p| p.0 != action);
    }

    /// The half-width of the interval around a prediction of spread `sigma_s` made in
    /// `situation`, seconds ([`PRIOR`] times the spread before any score); never below 0,
    /// where the scores say the person takes less than predicted (the planner's worst case
    /// never takes a duration below its mean).
    pub fn half_width(&self, situation: Situation, sigma_s: f64) -> f64 {
        self.width(situation, sigma_s, Conformal::multiplier)
    }

    /// How far below the prediction the interval's bottom lies, seconds: the same with the
    /// scores' signs turned (the bottom at the 95 % quantile of how much shorter than predicted
    /// the actions took). The planner's worst case never uses it; the robot's interval does,
    /// as the person at the fast end of theirs ([`crate::plan`]).
    pub fn bottom_width(&self, situation: Situation, sigma_s: f64) -> f64 {
        self.width(situation, sigma_s, Conformal::lower_multiplier)
    }

    /// `side`'s multiplier of the scores `situation` is calibrated on, times the spread.
    fn width(&self, situation: Situation, sigma_s: f64, side: fn(&Conformal) -> f64) -> f64 {
        let q = self.scores.calibrated_on(situation).map_or(PRIOR, side);
        (q * (sigma_s + FLOOR_S)).max(0.0)
    }

    /// This episode's own scores.
    pub fn own(&self) -> &[(Situation, f64)] {
        &self.scores.own
    }

    /// How many predictions have been scored, earlier cycles' included.
    #[cfg(test)]
    pub fn scored(&self) -> usize {
        self.scores.all.len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MOVING: Situation = Situation {
        finished: 0,
        paused: false,
    };

    /// A worker the model expects to take 1 s per action, who takes 2 s: the first action's
    /// predictions miss, and from then on the interval is wide enough for an error that size.
    #[test]
    fn the_interval_grows_to_cover_the_errors_it_has_seen() {
        let mut c = Calibrator::default();
        assert_eq!(c.half_width(MOVING, 0.0), PRIOR * FLOOR_S);
        let a = ActionId(0);
        for k in 0..8 {
            let t = 0.25 * k as f64;
            // Predicted: the action ends at 1 s; it ends at 2 s.
            c.predicted(a, c.situation(false), t, (1.0 - t).max(0.0), 0.02);
        }
        c.finished(a, 2.0);
        assert_eq!(c.scored(), 8);
        assert_eq!(c.own().len(), 8);
        // The largest error, 1 s at a spread of 0.12 s: covered by the next interval, in the
        // next situation too (it has no scores of its own yet).
        assert_eq!(c.situation(false).finished, 1);
        let next = c.half_width(c.situation(false), 0.02);
        assert!(next >= 1.0 - 1e-9, "{next}");
        // Another action's predictions are not scored by this end, and forgetting drops them.
        c.predicted(ActionId(1), c.situation(false), 2.0, 1.0, 0.02);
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
            c.predicted(a, MOVING, 0.0, 1.0, 0.0);
            c.finished(a, 1.0 + error);
        }
        let q = c.half_width(MOVING, 0.0) / FLOOR_S;
        assert!(q < 1.0 && q > 0.5, "{q}");
    }

    /// The interval is calibrated on its top: a person who takes less than predicted does not
    /// widen it (before, `|error|` did: 90 predictions 0.8 s too long would have set it), and
    /// when every action took less than predicted it adds nothing to the mean.
    #[test]
    fn taking_less_than_predicted_does_not_widen_the_interval() {
        let mut c = Calibrator::default();
        for k in 0..100 {
            let a = ActionId(k);
            // Predicted 1 s at no spread: 90 took 0.2 s, 10 took 1.05 s.
            let took = if k % 10 == 0 { 1.05 } else { 0.2 };
            c.predicted(a, MOVING, 0.0, 1.0, 0.0);
            c.finished(a, took);
        }
        // The 96th smallest of the scores (−8 ninety times, +0.5 ten times) is +0.5; with their
        // signs turned (8 ninety times, −0.5 ten times), 8: the bottom is 0.8 s below.
        assert!((c.half_width(MOVING, 0.0) - 0.5 * FLOOR_S).abs() < 1e-12);
        assert!((c.bottom_width(MOVING, 0.0) - 8.0 * FLOOR_S).abs() < 1e-12);
        let mut faster = Calibrator::default();
        for k in 0..40 {
            faster.predicted(ActionId(k), MOVING, 0.0, 1.0, 0.0);
            faster.finished(ActionId(k), 0.5);
        }
        assert_eq!(faster.half_width(MOVING, 0.3), 0.0);
        assert!((faster.bottom_width(MOVING, 0.0) - 0.5).abs() < 1e-9);
        // A robot's action 1 s faster than its spread's top scores below 0: its margin narrows.
        let mut robot = Conformal::default();
        assert!((robot.score_beyond(5.0, 0.5, 4.5) + 10.0).abs() < 1e-9);
        assert!(robot.margin_s() < 0.0);
    }

    /// Earlier cycles' scores calibrate each situation that has enough of them on its own:
    /// a pause (errors of 5 s) gets an interval that covers them, moving on (errors of 0.1 s)
    /// stays narrow; a situation with too few scores is calibrated on all of them.
    #[test]
    fn each_situation_is_calibrated_on_its_own_scores_once_it_has_enough() {
        let paused = Situation {
            finished: 1,
            paused: true,
        };
        let moving = Situation {
            paused: false,
            ..paused
        };
        let rare = Situation {
            finished: 4,
            paused: false,
        };
        let mut earlier = CalibrationSet::default();
        earlier.person.extend((0..40).map(|_| (paused, 50.0)));
        earlier.person.extend((0..60).map(|_| (moving, 1.0)));
        earlier.person.extend((0..5).map(|_| (rare, 2.0)));
        let c = Calibrator::with_prior(&earlier.person);
        assert_eq!(c.scored(), 105);
        assert!(c.own().is_empty());
        assert_eq!(c.half_width(paused, 0.0), 50.0 * FLOOR_S);
        assert_eq!(c.half_width(moving, 0.0), 1.0 * FLOOR_S);
        // All 105: the 95 % quantile is among the pauses' scores.
        assert_eq!(c.half_width(rare, 0.0), 50.0 * FLOOR_S);
        // The first situation of an episode, never seen: all of them too.
        assert_eq!(c.half_width(c.situation(false), 0.0), 50.0 * FLOOR_S);
    }

    /// A score that is not a number (a prediction that was not one) is not kept, whether it
    /// comes from earlier cycles or from the episode.
    #[test]
    fn a_score_that_is_not_a_number_is_not_kept() {
        let c = Calibrator::with_prior(&[(MOVING, f64::NAN), (MOVING, 1.0)]);
        assert_eq!(c.scored(), 1);
        let mut c = Calibrator::default();
        c.predicted(ActionId(0), MOVING, 0.0, f64::NAN, 0.0);
        c.predicted(ActionId(0), MOVING, 0.0, 1.0, 0.0);
        c.finished(ActionId(0), 2.0);
        assert_eq!((c.scored(), c.own().len()), (1, 1));
        let mut r = Conformal::with_prior(&[f64::INFINITY]);
        assert_eq!(r.len(), 0);
        assert!(r.score_beyond(f64::NAN, 0.0, 1.0).is_nan());
        assert_eq!(r.len(), 0);
    }

    /// A cycle's scores carry into the next: the person's appended, each robot's to its own.
    #[test]
    fn a_cycles_scores_are_added_to_the_earlier_ones() {
        let mut all = CalibrationSet {
            person: vec![(MOVING, 1.0)],
            robots: vec![vec![2.0]],
        };
        assert!(!all.is_empty());
        all.extend(&CalibrationSet {
            person: vec![(MOVING, 3.0)],
            robots: vec![vec![4.0], vec![5.0]],
        });
        assert_eq!(all.person, vec![(MOVING, 1.0), (MOVING, 3.0)]);
        assert_eq!(all.robot(0), &[2.0, 4.0]);
        assert_eq!(all.robot(1), &[5.0]);
        assert!(all.robot(2).is_empty());
        assert!(CalibrationSet::default().is_empty());
    }
}
