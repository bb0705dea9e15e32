//! Calibrating the robust planner's intervals from the decision side's own record (split
//! conformal prediction, online), for the person and for each robot.
//!
//! **The person's current action.** Four times a second the belief predicts what remains of
//! the human's current action; when it then sees the action finished, each of those
//! predictions gets a score, how much longer it took than predicted, `(seen end − t − t̄)` in
//! tenths of a second ([`FLOOR_S`]; negative when it took less). The top of the interval the
//! planner guards against is `t̄ + max(q, 0)·FLOOR_S` with `q` the scores' conformal `1 − ALPHA`
//! quantile; its bottom, `t̄ − max(q', 0)·FLOOR_S` with `q'` that of the scores with their signs
//! turned.
//! Before any score, the paper's `3σ` (plus the floor). The scores are in seconds, not in units
//! of the sampler's σ: σ does not follow the error (see [`width`]).
//!
//! **The actions ahead.** Each plan gives the person a duration for every action they have not
//! begun; when the belief sees the person do one, the plans' durations of it are scored the
//! same way against how long it took, from when the person was free of the action before (or
//! it could start, if later) to when they are free of it. An action ahead is calibrated on its
//! own record, not on the current action's: a whole action carries the model's error on every
//! phase, what remains of one only on the rest.
//!
//! **The budget.** The planner's worst case is over a budget set: at most γ of the person's
//! durations at their tops at once. Each plan is scored, after the episode, by how many of its
//! tops the person used: each duration's overrun as a share of its top, capped at 1, summed.
//! γ is the conformal quantile of those sums, filed by situation like the predictions (ε's
//! √(2 ln(1/ε) L) before any plan was seen). A plan with an action the episode ended before
//! the belief saw it finished is left out.
//!
//! **A robot.** When its own controller reports an action placed, the duration the plan gave
//! it is scored against the duration the robot measured, beyond the spread the plan gave it
//! ([`crate::timing`]).
//!
//! **One-sided.** The robust planner's worst case over its budget set takes every duration at
//! or above its mean (a makespan never shrinks when a duration grows), so the interval's top is
//! what it guards against, and it is calibrated on its own: the truth exceeds it in at most
//! `ALPHA` of predictions. A score that says the action took less than predicted never widens
//! the top. The bottom is calibrated the same way on the other side; only the robot's interval
//! reads it (the person at the fast end of theirs). (Two-sided scores `|seen − t̄|` had widened
//! the top for errors of the other sign: beside the natural worker, whom the model predicts too
//! slow, the robot's interval was ±7 s where its top needed 0.3 s.)
//! Everything here is observed: the predictions are the decision side's, the ends are when the
//! belief saw the person free again (the part set down, the hand back up) or the robot's own
//! report.
//!
//! An episode is one cycle of a line, a handful of actions: too few scores to calibrate on
//! alone. A line runs the same cycle again and again with the same person, so the calibration
//! starts from the scores of earlier cycles ([`CalibrationSet`], [`crate::warm_up`]), and
//! tells the person's predictions apart by the [`Situation`] they were made in: a prediction
//! before the adapter has seen the person finish anything, or during a pause, is calibrated on
//! earlier predictions made in the same situation, or of the same kind
//! ([`Situation::kind`]).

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

/// How much longer than `predicted_s` it took, `seen_s`, in units of [`FLOOR_S`]; negative
/// when it took less.
fn score(predicted_s: f64, seen_s: f64) -> f64 {
    (seen_s - predicted_s) / FLOOR_S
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
        self.quantile().unwrap_or(PRIOR)
    }

    /// The conformal quantile of the scores; `None` before any.
    fn quantile(&self) -> Option<f64> {
        self.rank().map(|k| self.scores[k - 1])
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

impl Situation {
    /// The situations a prediction with too few scores of its own situation is calibrated
    /// with: those alike in what the belief knew (the adapter had seen the person finish
    /// something or not, the hand paused or not). Before the adapter has seen anything its
    /// means are the nominal person's, whom a slow worker exceeds many times over; after, they
    /// are this worker's.
    fn kind(&self) -> usize {
        usize::from(self.paused) * 2 + usize::from(self.finished > 0)
    }
}

/// The scores of earlier cycles of the same line (the same person at the same bench, a
/// cycle being one episode), which the calibration starts from; and an episode's own, to
/// carry into the next cycle.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct CalibrationSet {
    /// The person's predictions of their current action: the situation each was made in,
    /// and its score.
    pub person: Vec<(Situation, f64)>,
    /// The plans' durations of the person's actions ahead: the situation each plan was made
    /// in, and its score.
    #[serde(default)]
    pub ahead: Vec<(Situation, f64)>,
    /// Per plan: the situation it was made in, and how many of its intervals' tops the
    /// person used at once ([`Calibrator::budget`]).
    #[serde(default)]
    pub budgets: Vec<(Situation, f64)>,
    /// Per robot: its placed actions' scores (beyond the spread they were given).
    pub robots: Vec<Vec<f64>>,
}

impl CalibrationSet {
    /// Adds another cycle's scores.
    pub fn extend(&mut self, other: &CalibrationSet) {
        self.person.extend_from_slice(&other.person);
        self.ahead.extend_from_slice(&other.ahead);
        self.budgets.extend_from_slice(&other.budgets);
        if self.robots.len() < other.robots.len() {
            self.robots.resize(other.robots.len(), Vec::new());
        }
        for (mine, theirs) in self.robots.iter_mut().zip(&other.robots) {
            mine.extend_from_slice(theirs);
        }
    }

    pub fn is_empty(&self) -> bool {
        self.person.is_empty()
            && self.ahead.is_empty()
            && self.budgets.is_empty()
            && self.robots.iter().all(Vec::is_empty)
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
    /// Every score of each kind of situation ([`Situation::kind`]).
    by_kind: [Conformal; 4],
    by_situation: BTreeMap<Situation, Conformal>,
    own: Vec<(Situation, f64)>,
}

impl Mondrian {
    fn with_prior(prior: &[(Situation, f64)]) -> Mondrian {
        let mut grouped: BTreeMap<Situation, Vec<f64>> = BTreeMap::new();
        for &(situation, score) in prior {
            grouped.entry(situation).or_default().push(score);
        }
        let kind = |k: usize| {
            let scores: Vec<f64> = prior
                .iter()
                .filter(|p| p.0.kind() == k)
                .map(|p| p.1)
                .collect();
            Conformal::with_prior(&scores)
        };
        Mondrian {
            by_kind: [0, 1, 2, 3].map(kind),
            by_situation: grouped
                .into_iter()
                .map(|(situation, scores)| (situation, Conformal::with_prior(&scores)))
                .collect(),
            own: Vec::new(),
        }
    }

    fn file(&mut self, situation: Situation, score: f64) {
        self.by_kind[situation.kind()].push(score);
        self.by_situation.entry(situation).or_default().push(score);
    }

    fn add(&mut self, situation: Situation, score: f64) {
        if score.is_finite() {
            self.file(situation, score);
            self.own.push((situation, score));
        }
    }

    /// The scores a prediction in `situation` is calibrated on: its own once there are enough
    /// of them, else every score of its kind ([`Situation::kind`]); `None` before any.
    fn calibrated_on(&self, situation: Situation) -> Option<&Conformal> {
        let all = &self.by_kind[situation.kind()];
        match self.by_situation.get(&situation) {
            Some(c) if c.scores.len() >= MIN_SCORES => Some(c),
            _ => (!all.scores.is_empty()).then_some(all),
        }
    }
}

/// A plan's duration of one of the person's actions, for its budget: what it expected, how
/// far above it the interval's top was, and once seen, how much of that the person used.
#[derive(Debug, Clone, Copy)]
struct Term {
    action: ActionId,
    /// The current action: when it was expected to end; an action ahead: how long.
    expected: Expected,
    above_s: f64,
    /// `min(max(seen − expected, 0) / above, 1)`, once seen (0 where it cannot be: the person
    /// gave it up, a robot did it).
    used: Option<f64>,
}

#[derive(Debug, Clone, Copy)]
enum Expected {
    End(f64),
    Lasting(f64),
}

impl Term {
    fn see(&mut self, began_s: f64, end_s: f64) {
        let beyond = match self.expected {
            Expected::End(at) => end_s - at,
            Expected::Lasting(d) => end_s - began_s - d,
        };
        self.used = Some(share_of_top(beyond, self.above_s));
    }
}

/// How much of a top `above_s` wide a duration `beyond_s` longer than expected used, capped
/// at all of it.
fn share_of_top(beyond_s: f64, above_s: f64) -> f64 {
    if beyond_s <= 0.0 {
        0.0
    } else if beyond_s >= above_s {
        1.0
    } else {
        beyond_s / above_s
    }
}

/// A duration a plan gave the person.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlannedAction {
    pub action: ActionId,
    pub mean_s: f64,
    /// How far above the mean the interval the plan guarded against reached (0 but for the
    /// robust planner).
    pub above_s: f64,
}

/// What a plan made at `t` gave the person: the rest of the current action (`mean_s`: what
/// remains of it) and each action ahead.
pub struct PlannedPerson<'p> {
    pub t: f64,
    pub situation: Situation,
    pub current: Option<PlannedAction>,
    pub ahead: &'p [PlannedAction],
}

/// The person's record, on top of the earlier cycles' scores: the belief's predictions of
/// the current action, scored when it sees the action end; and the plans' durations of
/// actions ahead, scored against how long the person then took from the action's start to
/// its end, as the belief saw them. The two are calibrated apart: what remains of an action
/// under way and a whole action not begun are errors of different kinds (the second carries
/// the model's error on every phase, the first only on what is left).
#[derive(Debug, Clone, Default)]
pub struct Calibrator {
    /// Predictions not yet seen finished: action, situation, time, t̄.
    open: Vec<(ActionId, Situation, f64, f64)>,
    /// This episode's plans: the situation each was made in, and its person's terms (those
    /// not yet seen are the open durations ahead).
    plans: Vec<(Situation, Vec<Term>)>,
    /// Earlier cycles' plans' budgets used.
    budgets: Mondrian,
    /// The person's actions seen finished in this episode.
    finished: usize,
    scores: Mondrian,
    ahead: Mondrian,
}

impl Calibrator {
    /// Starts from the earlier cycles' scores of the person.
    pub fn with_prior(earlier: &CalibrationSet) -> Calibrator {
        Calibrator {
            scores: Mondrian::with_prior(&earlier.person),
            ahead: Mondrian::with_prior(&earlier.ahead),
            budgets: Mondrian::with_prior(&earlier.budgets),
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

    /// The belief predicted at `t` that `remaining_s` remains of `action`.
    pub fn predicted(&mut self, action: ActionId, situation: Situation, t: f64, remaining_s: f64) {
        self.open.push((action, situation, t, remaining_s));
    }

    /// A plan gave the person `p`: each duration ahead is scored once the action is seen
    /// done, and the plan's budget once the episode is over.
    pub fn planned(&mut self, p: PlannedPerson) {
        let mut terms = Vec::with_capacity(p.ahead.len() + 1);
        if let Some(c) = p.current {
            terms.push(Term {
                action: c.action,
                expected: Expected::End(p.t + c.mean_s),
                above_s: c.above_s,
                used: None,
            });
        }
        for a in p.ahead {
            terms.push(Term {
                action: a.action,
                expected: Expected::Lasting(a.mean_s),
                above_s: a.above_s,
                used: None,
            });
        }
        self.plans.push((p.situation, terms));
    }

    /// The budget γ of the robust planner's uncertainty set for a plan made in `situation`:
    /// the conformal `1 − ALPHA` quantile of how many of their tops the earlier cycles' plans
    /// saw the person use (each duration's share of its top, capped at 1, summed over the
    /// plan), those made in the same situation once there are enough of them, else those of
    /// its kind; `None` before any plan was seen (then ε's budget).
    /// The plan's worst case takes the γ largest tops: a person's actions run late together
    /// before the adapter has seen them (a slow worker is slow at everything), less so after.
    pub fn budget(&self, situation: Situation) -> Option<f64> {
        self.budgets.calibrated_on(situation)?.quantile()
    }

    /// This episode's plans' budgets used, for the next cycle: every action a plan gave the
    /// person that they were then seen to finish counts, one a robot took or the person gave
    /// up counts 0; a plan with an action not yet seen finished when the episode ended (the
    /// belief had not yet seen the person free of it) is left out, since what it used is not
    /// known.
    pub fn own_budgets(&self) -> Vec<(Situation, f64)> {
        self.plans
            .iter()
            .filter_map(|(situation, terms)| {
                let used: Option<f64> = terms.iter().map(|t| t.used).sum();
                Some((*situation, used?))
            })
            .collect()
    }

    /// The belief saw `action`, begun at `began_s`, finished at `t`: its predictions, and
    /// the durations plans gave it before it began, are scored.
    pub fn finished(&mut self, action: ActionId, began_s: f64, t: f64) {
        if !t.is_finite() {
            self.forget(action);
            return;
        }
        self.finished += 1;
        for &(_, situation, at, remaining) in self.open.iter().filter(|p| p.0 == action) {
            self.scores.add(situation, score(at + remaining, t));
        }
        for (situation, terms) in &mut self.plans {
            let open = terms
                .iter_mut()
                .filter(|term| term.action == action && term.used.is_none());
            for term in open {
                if let Expected::Lasting(d) = term.expected {
                    self.ahead.add(*situation, score(d, t - began_s));
                }
                term.see(began_s, t);
            }
        }
        self.forget(action);
    }

    /// The plans' terms of `action` not yet seen.
    fn open_terms(&mut self, action: ActionId) -> impl Iterator<Item = &mut Term> {
        self.plans
            .iter_mut()
            .flat_map(|(_, terms)| terms)
            .filter(move |t| t.action == action && t.used.is_none())
    }

    /// The action was left unfinished (or was another): its predictions cannot be scored.
    /// (The durations ahead wait for the person's next doing of it, or for its end.)
    pub fn forget(&mut self, action: ActionId) {
        self.open.retain(|p| p.0 != action);
        for term in self.open_terms(action) {
            if matches!(term.expected, Expected::End(_)) {
                term.used = Some(0.0);
            }
        }
    }

    /// A robot took `action`: the durations plans gave the person for it are not scored, and
    /// count no overrun in their plans' budgets.
    pub fn robot_took(&mut self, action: ActionId) {
        self.gave_up(action);
    }

    /// The person gave `action` up: the durations plans gave it are not scored (what the
    /// belief saw of the attempt is not the action's duration).
    pub fn gave_up(&mut self, action: ActionId) {
        self.forget(action);
        for term in self.open_terms(action) {
            term.used = Some(0.0);
        }
    }

    /// How far below and above a duration of spread `sigma_s`, which a plan made in
    /// `situation` gives an action the person has not begun, its interval reaches, seconds
    /// (see [`Calibrator::half_width`]).
    pub fn ahead_widths(&self, situation: Situation, sigma_s: f64) -> (f64, f64) {
        (
            width(&self.ahead, situation, sigma_s, Conformal::lower_multiplier),
            width(&self.ahead, situation, sigma_s, Conformal::multiplier),
        )
    }

    /// How far above a prediction of what remains of the current action (of spread
    /// `sigma_s`, made in `situation`) its interval's top reaches, seconds: the conformal
    /// quantile of how much longer than predicted earlier predictions took (the paper's 3σ,
    /// plus the floor, before any); never below 0, where the scores say the person takes less
    /// than predicted (the planner's worst case never takes a duration below its mean).
    pub fn half_width(&self, situation: Situation, sigma_s: f64) -> f64 {
        width(&self.scores, situation, sigma_s, Conformal::multiplier)
    }

    /// How far below the prediction the interval's bottom lies, seconds: the same with the
    /// scores' signs turned (the bottom at the 95 % quantile of how much shorter than predicted
    /// the actions took). The planner's worst case never uses it; the robot's interval does,
    /// as the person at the fast end of theirs ([`crate::plan`]).
    pub fn bottom_width(&self, situation: Situation, sigma_s: f64) -> f64 {
        width(
            &self.scores,
            situation,
            sigma_s,
            Conformal::lower_multiplier,
        )
    }

    /// This episode's own scores of the current action.
    pub fn own(&self) -> &[(Situation, f64)] {
        &self.scores.own
    }

    /// This episode's own scores of the durations ahead.
    pub fn own_ahead(&self) -> &[(Situation, f64)] {
        &self.ahead.own
    }

    /// How many predictions have been scored, earlier cycles' included.
    #[cfg(test)]
    pub fn scored(&self) -> usize {
        self.scores.by_kind.iter().map(|c| c.scores.len()).sum()
    }
}

/// `side`'s quantile of the scores `situation` is calibrated on, in seconds; before any,
/// [`PRIOR`] times the spread `sigma_s` plus the floor. Not in units of σ: the sampler's
/// spread does not follow the error, and a quantile of errors in units of it, times the σ of
/// the moment, put the top 16.6 s above the 2.0 s the belief expected of a slacking worker's
/// action as they resumed from a pause (1.4 s remained).
fn width(
    scores: &Mondrian,
    situation: Situation,
    sigma_s: f64,
    side: fn(&Conformal) -> f64,
) -> f64 {
    let w = scores
        .calibrated_on(situation)
        .map_or(PRIOR * (sigma_s + FLOOR_S), |c| side(c) * FLOOR_S);
    w.max(0.0)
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
            c.predicted(a, c.situation(false), t, (1.0 - t).max(0.0));
        }
        c.finished(a, 0.0, 2.0);
        assert_eq!(c.scored(), 8);
        assert_eq!(c.own().len(), 8);
        // The largest error, 1 s: covered by the next interval of a prediction made before
        // anything was seen finished, whatever its spread (the scores are in seconds).
        for sigma in [0.02, 2.0] {
            let next = c.half_width(MOVING, sigma);
            assert!((next - 1.0).abs() < 1e-9, "{next}");
        }
        // Once the person has finished something, the adapter's means are this person's: the
        // nominal person's errors do not calibrate them, and there is none of their kind yet.
        assert_eq!(c.situation(false).finished, 1);
        let next = c.half_width(c.situation(false), 0.02);
        assert!((next - PRIOR * (0.02 + FLOOR_S)).abs() < 1e-9, "{next}");
        // Another action's predictions are not scored by this end, and forgetting drops them.
        c.predicted(ActionId(1), c.situation(false), 2.0, 1.0);
        c.finished(a, 0.0, 3.0);
        assert_eq!(c.scored(), 8);
        c.forget(ActionId(1));
        c.finished(ActionId(1), 0.0, 3.0);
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
            c.predicted(a, MOVING, 0.0, 1.0);
            c.finished(a, 0.0, 1.0 + error);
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
            c.predicted(a, MOVING, 0.0, 1.0);
            c.finished(a, 0.0, took);
        }
        // The 96th smallest of the scores (−8 ninety times, +0.5 ten times) is +0.5; with their
        // signs turned (8 ninety times, −0.5 ten times), 8: the bottom is 0.8 s below.
        assert!((c.half_width(MOVING, 0.0) - 0.5 * FLOOR_S).abs() < 1e-12);
        assert!((c.bottom_width(MOVING, 0.0) - 8.0 * FLOOR_S).abs() < 1e-12);
        let mut faster = Calibrator::default();
        for k in 0..40 {
            faster.predicted(ActionId(k), MOVING, 0.0, 1.0);
            faster.finished(ActionId(k), 0.0, 0.5);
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
    /// stays narrow; a situation with too few scores is calibrated on all of its kind (the
    /// hand moving, after something was finished), and a kind with none on the prior.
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
        let c = Calibrator::with_prior(&earlier);
        assert_eq!(c.scored(), 105);
        assert!(c.own().is_empty());
        assert_eq!(c.half_width(paused, 0.0), 50.0 * FLOOR_S);
        assert_eq!(c.half_width(moving, 0.0), 1.0 * FLOOR_S);
        // The 65 of its kind: the 95 % quantile is among the rare situation's own five.
        assert_eq!(c.half_width(rare, 0.0), 2.0 * FLOOR_S);
        // The first situation of an episode, never seen, nor any of its kind: the prior.
        assert_eq!(c.half_width(c.situation(false), 0.0), PRIOR * FLOOR_S);
    }

    /// A plan's durations of the actions ahead are scored on their own record, from when the
    /// person began each to when they were free of it, in seconds whatever the model's
    /// spread; one the person gave up, or a robot took, is never scored. The plan's budget
    /// counts each of its durations' share of its top, the current action's included.
    #[test]
    fn durations_ahead_are_scored_on_their_own_record() {
        let mut c = Calibrator::default();
        let ahead = |action, above_s| PlannedAction {
            action: ActionId(action),
            mean_s: 2.0,
            above_s,
        };
        c.planned(PlannedPerson {
            t: 0.0,
            situation: MOVING,
            current: Some(PlannedAction {
                action: ActionId(0),
                mean_s: 1.0,
                above_s: 0.2,
            }),
            ahead: &[ahead(1, 0.0), ahead(2, 1.0), ahead(3, 1.0), ahead(4, 2.0)],
        });
        assert_eq!(c.ahead_widths(MOVING, 0.5), (PRIOR * 0.6, PRIOR * 0.6));
        // The current action ends 0.5 s late: its top (0.2 s) used in full.
        c.finished(ActionId(0), 0.0, 1.5);
        // Action 1: 3 s, 1 s longer than planned; its top was 0: used in full.
        c.finished(ActionId(1), 1.5, 4.5);
        c.gave_up(ActionId(2));
        c.robot_took(ActionId(3));
        // A plan made now, of an action the episode ends before the person is seen free of:
        // what it used is not known, and it is left out.
        c.planned(PlannedPerson {
            t: 4.5,
            situation: MOVING,
            current: None,
            ahead: &[ahead(4, 2.0), ahead(5, 2.0)],
        });
        // Action 4: 3 s, half of its 2 s top.
        c.finished(ActionId(4), 4.5, 7.5);
        assert_eq!(
            c.own_ahead(),
            &[(MOVING, 10.0), (MOVING, 10.0), (MOVING, 10.0)]
        );
        assert!(c.own().is_empty());
        for sigma in [0.0, 5.0] {
            assert_eq!(c.ahead_widths(MOVING, sigma), (0.0, 1.0));
        }
        assert_eq!(c.own_budgets(), vec![(MOVING, 2.5)]);
    }

    /// The budget γ: the conformal quantile of how many tops earlier plans saw the person use
    /// at once, per kind of situation (before anything was finished the nominal person's means
    /// run late together); before any plan, none (ε's budget then).
    #[test]
    fn the_budget_is_the_quantile_of_the_tops_used_at_once() {
        assert_eq!(Calibrator::default().budget(MOVING), None);
        let after = Situation {
            finished: 2,
            paused: false,
        };
        let mut earlier = CalibrationSet::default();
        earlier
            .budgets
            .extend((0..40).map(|k| (MOVING, if k < 38 { 3.0 } else { 5.0 })));
        earlier
            .budgets
            .extend((0..40).map(|k| (after, f64::from(k % 4) * 0.5)));
        let c = Calibrator::with_prior(&earlier);
        // 40 scores: the 39th smallest (⌈41 × 0.95⌉).
        assert_eq!(c.budget(MOVING), Some(5.0));
        assert_eq!(c.budget(after), Some(1.5));
        // A situation of the same kind with no plans of its own: its kind's.
        let later = Situation {
            finished: 3,
            paused: false,
        };
        assert_eq!(c.budget(later), Some(1.5));
    }

    /// A score that is not a number (a prediction that was not one) is not kept, whether it
    /// comes from earlier cycles or from the episode.
    #[test]
    fn a_score_that_is_not_a_number_is_not_kept() {
        let c = Calibrator::with_prior(&CalibrationSet {
            person: vec![(MOVING, f64::NAN), (MOVING, 1.0)],
            ..CalibrationSet::default()
        });
        assert_eq!(c.scored(), 1);
        let mut c = Calibrator::default();
        c.predicted(ActionId(0), MOVING, 0.0, f64::NAN);
        c.predicted(ActionId(0), MOVING, 0.0, 1.0);
        c.finished(ActionId(0), 0.0, 2.0);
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
            ..CalibrationSet::default()
        };
        assert!(!all.is_empty());
        all.extend(&CalibrationSet {
            person: vec![(MOVING, 3.0)],
            ahead: vec![(MOVING, 6.0)],
            budgets: vec![(MOVING, 1.5)],
            robots: vec![vec![4.0], vec![5.0]],
        });
        assert_eq!(all.person, vec![(MOVING, 1.0), (MOVING, 3.0)]);
        assert_eq!(all.ahead, vec![(MOVING, 6.0)]);
        assert_eq!(all.budgets, vec![(MOVING, 1.5)]);
        let budgets_only = CalibrationSet {
            budgets: vec![(MOVING, 1.5)],
            ..CalibrationSet::default()
        };
        assert!(!budgets_only.is_empty());
        assert_eq!(all.robot(0), &[2.0, 4.0]);
        assert_eq!(all.robot(1), &[5.0]);
        assert!(all.robot(2).is_empty());
        assert!(CalibrationSet::default().is_empty());
    }
}
