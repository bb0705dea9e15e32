//! What an episode measured: who did what when (the truth, after the fact), what failed, what
//! collided, and how well the belief predicted the human.

use crate::calibrate::CalibrationSet;
use tandem_task::{ActionId, Agent};

/// Who did an action, and when (only actions that were done: their object rests in its area).
#[derive(Debug, Clone, PartialEq)]
pub struct ActionRecord {
    pub name: String,
    pub agent: Agent,
    pub start_s: f64,
    pub end_s: f64,
    /// For a robot action, the duration the planner was given for it (its timing model's
    /// estimate; the robust planner's, the top of its interval); the execution is
    /// `end_s − start_s`.
    pub estimated_s: Option<f64>,
    /// For a robot action, the half-width of the interval the planner guarded against (0 but
    /// for the robust planner): it expected `estimated_s − half_width_s`, and at most
    /// `estimated_s` (the calibration is one-sided: only the top is what it guards against).
    pub half_width_s: Option<f64>,
    /// For a robot action, its motion's planned length at full speed, and the largest joint
    /// tracking error while it moved (rad).
    pub planned_s: Option<f64>,
    pub tracking_error_rad: Option<f64>,
}

impl ActionRecord {
    /// For a robot action with an estimate: whether its execution took no longer than the top
    /// of the interval the planner guarded against.
    pub fn within_top(&self) -> Option<bool> {
        let top = self.estimated_s?;
        Some(self.end_s - self.start_s <= top)
    }
}

/// The safety figures of an episode (what really happened between the body and the arms).
#[derive(Debug, Clone, PartialEq)]
pub struct SafetyReport {
    /// `ssm`, `pfl` or `off`.
    pub mode: &'static str,
    /// Per body region ([`tandem_sim::body::Region::ALL`] order): its contacts.
    pub regions: Vec<RegionReport>,
    /// The smallest true separation of any region from any arm, m.
    pub min_separation_m: f64,
    /// Arm-seconds an arm moved (faster than 1 cm/s) with a region closer than its S_p (by
    /// more than 1 mm).
    pub below_protective_s: f64,
    /// Protective stops (category 2, the arm held powered): SSM's, which resume by themselves,
    /// and those a sensed contact caused, which hold until the person has moved away.
    pub separation_stops: usize,
    pub contact_stops: usize,
    /// Time the speed override cost the robot's actions, arm-seconds.
    pub slowdown_s: f64,
    /// With several arms: the closest any two came (what they carried counts), metres, and
    /// how often a robot's start was held back because its path would meet a busy arm's.
    pub min_arm_separation_m: Option<f64>,
    pub arm_path_waits: usize,
}

impl SafetyReport {
    /// Contacts the robot caused, over the regions.
    pub fn contacts_while_moving(&self) -> usize {
        self.regions.iter().map(|r| r.contacts).sum()
    }

    /// Contacts the person caused (walking or reaching into a standing or slower arm), over
    /// the regions.
    pub fn contacts_by_person(&self) -> usize {
        self.regions.iter().map(|r| r.person_contacts).sum()
    }

    /// Contacts the robot caused above their limit, over the regions.
    pub fn exceedances(&self) -> usize {
        self.regions.iter().map(|r| r.exceedances).sum()
    }

    /// The largest force of a contact with a moving arm as a fraction of its limit (0 with
    /// none).
    pub fn worst_force_fraction(&self) -> f64 {
        self.regions
            .iter()
            .filter(|r| r.contacts > 0)
            .map(|r| r.max_force_n / r.limit_n)
            .fold(0.0, f64::max)
    }
}

/// The contacts of one body region with the arms.
#[derive(Debug, Clone, PartialEq)]
pub struct RegionReport {
    pub region: tandem_sim::body::Region,
    /// Contacts the robot caused (its arm moving and bringing at least half the closing
    /// speed), how many were clamping, how many went over their limit.
    pub contacts: usize,
    pub clamped: usize,
    pub exceedances: usize,
    /// The peak force of the contact nearest its limit, and that limit (the transient limit
    /// when there was no contact), N.
    pub max_force_n: f64,
    pub limit_n: f64,
    /// Contacts the person caused (into a standing arm, or faster than the arm came at them),
    /// and the largest force of those, N.
    pub person_contacts: usize,
    pub max_person_force_n: f64,
}

impl RegionReport {
    pub(crate) fn new(region: tandem_sim::body::Region) -> RegionReport {
        RegionReport {
            region,
            contacts: 0,
            clamped: 0,
            exceedances: 0,
            max_force_n: 0.0,
            limit_n: crate::safety::RegionLimits::of(region)
                .limit_n(crate::safety::ContactKind::Transient),
            person_contacts: 0,
            max_person_force_n: 0.0,
        }
    }
}

/// One action the human really performed (done or not), for scoring predictions.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HumanInterval {
    pub action: ActionId,
    pub start_s: f64,
    pub end_s: f64,
}

/// A robot sent to an action: a decision of the episode.
#[derive(Debug, Clone, PartialEq)]
pub struct Dispatched {
    pub t: f64,
    pub robot: usize,
    pub action: ActionId,
    /// The safety forecast's factor on its planned motion ([`crate::forecast`]).
    pub safety_factor: f64,
}

/// One prediction of what remains of the human's current action, scored after the fact.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Prediction {
    pub t: f64,
    /// t̄_0 and one σ_0 from the adapted model and the estimator (whatever the planner).
    pub predicted_s: f64,
    pub sigma_s: f64,
    /// The half-width of the interval the robust planner guarded against at t (calibrated on
    /// its top: what remains is at most `predicted_s + half_width_s` in 95 % of predictions).
    pub half_width_s: f64,
    /// What really remained of the action the human was doing at t.
    pub true_s: f64,
    /// Whether the belief named that action correctly at t.
    pub recognised_correctly: bool,
}

impl Prediction {
    /// Whether the truth is at most the top of the robust planner's interval, t̄ + the
    /// half-width.
    pub fn within_top(&self) -> bool {
        self.true_s <= self.predicted_s + self.half_width_s
    }
}

/// A plan's duration of an action ahead (not begun) for the person, scored against how long
/// the person then took for it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AheadPrediction {
    pub t: f64,
    pub predicted_s: f64,
    /// The half-width the plan guarded against (0 but for the robust planner).
    pub half_width_s: f64,
    /// From when the person began the action to its end, in the truth.
    pub true_s: f64,
}

impl AheadPrediction {
    /// The plans' durations `ahead` (time of the plan, action, duration, half-width), each
    /// scored against the person's next doing of its action after the plan (an attempt that
    /// failed counts: the person spent that long on it); those of actions the person did not
    /// do after the plan (a robot did them) are dropped. One per plan: an action planned by
    /// several plans before the person begins it is scored once for each.
    pub(crate) fn scored(
        ahead: &[(f64, ActionId, f64, f64)],
        intervals: &[HumanInterval],
    ) -> Vec<AheadPrediction> {
        ahead
            .iter()
            .filter_map(|&(t, a, predicted_s, half_width_s)| {
                let h = intervals.iter().find(|h| h.action == a && h.start_s >= t)?;
                Some(AheadPrediction {
                    t,
                    predicted_s,
                    half_width_s,
                    true_s: h.end_s - h.start_s,
                })
            })
            .collect()
    }

    /// Whether the truth is at most the top of the plan's interval.
    pub fn within_top(&self) -> bool {
        self.true_s <= self.predicted_s + self.half_width_s
    }
}

/// Counts of what went wrong.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Failures {
    /// Robot actions that ended without their object resting in its area (a miss, a failed
    /// grasp, a time-out), and human actions the same.
    pub failed_actions: usize,
    /// Both agents went for the same object: the robot stopped (its target moved or was held)
    /// or the hand found its object taken.
    pub conflicts: usize,
    /// The belief renamed the human's action (a revision replans).
    pub revisions: usize,
    /// Robot actions whose part the suction cup could not hold (among the failed actions).
    pub drops: usize,
}

/// What an episode measured.
#[derive(Debug, Clone, PartialEq)]
pub struct EpisodeResult {
    pub completed: bool,
    /// When the last action ended (if incomplete: when the episode ended: the time limit, a
    /// stop, or the simulated person stuck).
    pub completion_s: f64,
    pub actions: Vec<ActionRecord>,
    pub replans: usize,
    /// Wall time spent in the planner's solves, seconds (not reproducible; reported only on
    /// request).
    pub planner_time_s: f64,
    /// The wall time of each plan, seconds (the robot's durations with their safety forecasts,
    /// the human's estimate, the solve; not reproducible, for benches).
    pub plan_times_s: Vec<f64>,
    /// Human actions the belief named, and how many of them were right when first named.
    pub recognized: usize,
    pub recognized_correctly: usize,
    pub failures: Failures,
    /// For each action, whether its object ended resting in its area.
    pub placed: Vec<(String, bool)>,
    pub predictions: Vec<Prediction>,
    /// The plans' durations of the person's actions ahead, for actions the person then did.
    pub ahead: Vec<AheadPrediction>,
    pub safety: SafetyReport,
    /// An incomplete episode: every action not done, and why.
    pub unfinished: Vec<Unfinished>,
    /// The decision side's decisions: every robot it sent to an action, in order.
    pub dispatched: Vec<Dispatched>,
    /// The decision side's own calibration scores of this cycle, for the next
    /// ([`crate::warm_up`]).
    pub calibration: CalibrationSet,
}

/// An action the episode did not get done.
#[derive(Debug, Clone, PartialEq)]
pub struct Unfinished {
    pub action: String,
    pub why: Stall,
}

/// Why an action was not done when the episode ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stall {
    /// Its part fell off the table: nobody can reach it.
    PartLost,
    /// It waits for actions not done.
    Waiting,
    /// A robot was at it (held back by its safety stop, say).
    RobotAtWork,
    /// The human was at it.
    HumanAtWork,
    /// It could be done and nobody was at it (the time ran out first).
    Open,
}

impl Stall {
    pub fn name(self) -> &'static str {
        match self {
            Stall::PartLost => "part_fell_off_the_table",
            Stall::Waiting => "waits_for_others",
            Stall::RobotAtWork => "robot_at_it",
            Stall::HumanAtWork => "human_at_it",
            Stall::Open => "open",
        }
    }
}

/// What the human really did at time t: the action and when it ended.
pub(crate) fn truth_at(intervals: &[HumanInterval], t: f64) -> Option<&HumanInterval> {
    intervals.iter().find(|h| h.start_s <= t && t < h.end_s)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A robot action is within its interval's top when its execution took no longer than
    /// the top (the mean plus the half-width), however much faster; a human action has no
    /// estimate.
    #[test]
    fn a_robot_action_is_within_its_top_when_it_took_no_longer() {
        let record =
            |end_s: f64, estimated_s: Option<f64>, half_width_s: Option<f64>| ActionRecord {
                name: "label".into(),
                agent: Agent::Robot(0),
                start_s: 1.0,
                end_s,
                estimated_s,
                half_width_s,
                planned_s: None,
                tracking_error_rad: None,
            };
        // Mean 5 s ± 1 s (given 6 s): up to 6 s is within.
        for (took, inside) in [(0.5, true), (3.9, true), (5.9, true), (6.1, false)] {
            let r = record(1.0 + took, Some(6.0), Some(1.0));
            assert_eq!(r.within_top(), Some(inside), "{took}");
        }
        // A planner that trusts the mean: the mean itself is its top.
        assert_eq!(record(6.0, Some(5.0), Some(0.0)).within_top(), Some(true));
        assert_eq!(record(6.1, Some(5.0), Some(0.0)).within_top(), Some(false));
        assert_eq!(record(6.0, None, None).within_top(), None);
    }

    /// An action ahead is within its interval's top when the person took no longer than the
    /// plan's duration plus the half-width.
    #[test]
    fn an_action_ahead_is_within_its_top_when_the_person_took_no_longer() {
        let ahead = |true_s: f64| AheadPrediction {
            t: 0.0,
            predicted_s: 2.0,
            half_width_s: 0.5,
            true_s,
        };
        for (took, inside) in [(0.5, true), (1.6, true), (2.4, true), (2.6, false)] {
            assert_eq!(ahead(took).within_top(), inside, "{took}");
        }
    }

    /// Each plan's duration is scored against the person's next doing of the action after
    /// the plan; an action the person never did after it is dropped.
    #[test]
    fn an_action_ahead_is_scored_against_the_persons_next_doing_of_it() {
        let (fan, tape, label) = (ActionId(0), ActionId(1), ActionId(2));
        let interval = |action, start_s, end_s| HumanInterval {
            action,
            start_s,
            end_s,
        };
        // The fan tried from 1 to 3 s (failed), then done from 5 to 6.5 s; the tape from 3 to 5 s.
        let intervals = [
            interval(fan, 1.0, 3.0),
            interval(tape, 3.0, 5.0),
            interval(fan, 5.0, 6.5),
        ];
        let plans = [
            (0.0, fan, 1.8, 0.3),
            (0.5, tape, 2.2, 0.3),
            (4.0, fan, 1.6, 0.3),
            (0.0, label, 2.0, 0.3),
            (5.5, tape, 2.0, 0.3),
        ];
        let scored = AheadPrediction::scored(&plans, &intervals);
        let got: Vec<(f64, f64)> = scored.iter().map(|p| (p.t, p.true_s)).collect();
        assert_eq!(got, [(0.0, 2.0), (0.5, 2.0), (4.0, 1.5)]);
        assert_eq!(scored[0].predicted_s, 1.8);
    }
}
