//! The decision side: belief, the robots' timing, the planner and dispatch, stepped on what
//! crosses from the cell — the sensors' percepts and the robots' verdicts on their own
//! actions — and on the robots' answers about themselves ([`RobotIo`]). It holds no simulator:
//! the same [`Decider`] runs in an episode and on a percept log ([`crate::replay`]).

use std::time::Instant;

use tandem_human::uncertainty::{Estimator, EstimatorConfig};
use tandem_task::ActionId;

use crate::belief::{Belief, Noticed};
use crate::calibrate::{CalibrationSet, Calibrator, PlannedAction, PlannedPerson};
use crate::controller::{RobotEvent, RobotOutcome};
use crate::perception::Percepts;
use crate::plan::{plan, Busy, Decision, PlanView, Planner, RobotNext, RobotStart};
use crate::policy::{BeliefState, Choice, DecisionPoint, Policy};
use crate::record::{BeliefSample, Recorder};
use crate::result::{Dispatched, Failures};
use crate::seeds::DecisionSeed;
use crate::setup::Setup;
use crate::timing::{RobotDuration, RobotTiming};

use crate::robot_io::{Refusal, RobotIo};

/// How often the belief's prediction of the human is logged, seconds.
const PREDICTION_PERIOD_S: f64 = 0.25;

/// What the decision side keeps besides its systems: the plan shown to the worker, counters.
#[derive(Default)]
pub(crate) struct Log {
    pub view: PlanView,
    pub replans: usize,
    pub planner_time_s: f64,
    /// The wall time of each plan (its durations, forecasts and solve), seconds.
    pub plan_times_s: Vec<f64>,
    pub failures: Failures,
    /// (time, action) of each first recognition, scored against the truth afterwards.
    pub recognitions: Vec<(f64, ActionId)>,
    /// (time, action, remaining s, σ s, the robust planner's half-width then, s).
    pub predictions: Vec<(f64, ActionId, f64, f64, f64)>,
    /// (time of a plan, an action ahead it offered the person, their duration s, its
    /// half-width s).
    pub ahead: Vec<(f64, ActionId, f64, f64)>,
    /// Per robot: the action under way, the duration the planner gave it, and when it
    /// started; then the estimate of every robot action that was placed, by robot.
    pub robot_estimate: Vec<Option<(ActionId, Option<RobotDuration>, f64)>>,
    pub placed_estimates: Vec<(usize, ActionId, Option<RobotDuration>)>,
    /// Robot starts held back because their paths would meet another arm's; and whether to
    /// plan again at the next step (one was).
    pub path_waits: usize,
    replan_now: bool,
    pub dispatched: Vec<Dispatched>,
    /// When the belief saw each human action finished.
    pub human_finished: Vec<(f64, ActionId)>,
}

/// Samples of the belief for scoring and for recorders, each with its own generator.
struct Watchers {
    scoring: Estimator,
    recorder: Estimator,
    next_scoring: f64,
    next_recorder: f64,
}

/// The decision side of one episode.
pub struct Decider<'a> {
    setup: &'a Setup,
    planner: Planner,
    replan_period_s: f64,
    pub(crate) belief: Belief<'a>,
    timing: Vec<RobotTiming>,
    /// Per robot: the safety forecast's factor on the action it was last started on.
    safety_factor: Vec<f64>,
    pub(crate) log: Log,
    next_plan: f64,
    watchers: Watchers,
    /// An outside policy in the planner's seat ([`crate::policy`]), and whether it ended
    /// the episode.
    policy: Option<&'a mut dyn Policy>,
    stopped: bool,
}

impl<'a> Decider<'a> {
    /// The decision side of one cycle, its calibration starting from `earlier` cycles'
    /// scores.
    pub fn new(
        setup: &'a Setup,
        planner: Planner,
        replan_period_s: f64,
        seed: DecisionSeed,
        earlier: &CalibrationSet,
    ) -> Decider<'a> {
        let robots = setup.robots.len();
        let mut belief = Belief::new(setup, seed);
        belief.calibration = Calibrator::with_prior(earlier);
        Decider {
            setup,
            planner,
            replan_period_s,
            belief,
            timing: (0..robots)
                .map(|r| RobotTiming::with_prior(earlier.robot(r)))
                .collect(),
            safety_factor: vec![1.0; robots],
            log: Log {
                robot_estimate: vec![None; robots],
                ..Log::default()
            },
            next_plan: 0.0,
            watchers: Watchers {
                scoring: Estimator::new(EstimatorConfig::default(), seed.scoring()),
                recorder: Estimator::new(EstimatorConfig::default(), seed.recorder()),
                next_scoring: 0.0,
                next_recorder: 0.0,
            },
            policy: None,
            stopped: false,
        }
    }

    /// The same decision side with `policy` choosing what the idle robots start.
    pub fn with_policy(mut self, policy: &'a mut dyn Policy) -> Decider<'a> {
        self.policy = Some(policy);
        self
    }

    /// Whether the policy ended the episode.
    pub fn stopped(&self) -> bool {
        self.stopped
    }

    /// The plan shown to the worker.
    pub fn view(&self) -> &PlanView {
        &self.log.view
    }

    /// Every object where the camera last saw it.
    pub fn objects_seen(&self) -> &[[f64; 3]] {
        self.belief.objects_seen()
    }

    /// The robots sent so far.
    pub fn dispatched(&self) -> &[Dispatched] {
        &self.log.dispatched
    }

    /// The belief's predictions of the human so far: (time, action, remaining s, σ s), four
    /// a second.
    pub fn predictions(&self) -> &[(f64, ActionId, f64, f64, f64)] {
        &self.log.predictions
    }

    /// This episode's calibration scores, for the next cycle.
    pub fn calibration(&self) -> CalibrationSet {
        CalibrationSet {
            person: self.belief.calibration.own().to_vec(),
            ahead: self.belief.calibration.own_ahead().to_vec(),
            budgets: self.belief.calibration.own_budgets(),
            robots: self
                .timing
                .iter()
                .map(|t| t.own_scores().to_vec())
                .collect(),
        }
    }

    /// When the belief saw each human action finished.
    pub fn human_finished(&self) -> &[(f64, ActionId)] {
        &self.log.human_finished
    }

    /// Whether robot `r` is at work, as the decision side knows (it sent it and has not had
    /// its verdict).
    pub fn robot_busy(&self, r: usize) -> bool {
        self.log.robot_estimate.get(r).is_some_and(|e| e.is_some())
    }

    /// One step: the robots' verdicts and the percepts of time `t`, then a plan if one is
    /// due, dispatched through `io`.
    pub fn step(
        &mut self,
        percepts: &Percepts,
        events: &[RobotEvent],
        io: &mut dyn RobotIo,
        recorder: &mut dyn Recorder,
    ) {
        let t = percepts.hand.t;
        let mut noticed = Vec::new();
        for e in events {
            self.robot_ended(e, recorder);
            noticed.push(self.belief.robot_event(e));
        }
        noticed.extend(self.belief.observe(percepts));
        for n in &noticed {
            self.note(n, t, recorder);
        }
        self.watch(t, recorder);
        let robots = self.setup.robots.len();
        let some_idle = (0..robots).any(|r| !self.robot_busy(r));
        let replan_now = std::mem::take(&mut self.log.replan_now);
        if some_idle && (replan_now || !noticed.is_empty() || t >= self.next_plan) {
            self.next_plan = t + self.replan_period_s;
            let started = Instant::now();
            let seen = self.belief.objects_seen().to_vec();
            let busy = self.busy_robots(t);
            let timing = &mut self.timing;
            let mut estimate = |r: usize, a| timing[r].estimate(a, || io.planned(r, a, &seen));
            let decision = plan(
                self.planner,
                self.setup,
                &mut self.belief,
                &mut estimate,
                &busy,
                t,
            );
            let took = started.elapsed().as_secs_f64();
            self.log.planner_time_s += took;
            self.log.plan_times_s.push(took);
            match decision {
                Some(d) => {
                    let d = self.consult(d, t);
                    self.dispatch(d, &seen, t, io, recorder)
                }
                // Nothing the robot could do: the plan shown gives the robot nothing.
                None => self.log.view = PlanView::default(),
            }
        }
    }

    /// The plan with the policy's choices in place of the planner's, if there is a policy.
    fn consult(&mut self, mut d: Decision, t: f64) -> Decision {
        if self.policy.is_none() {
            return d;
        }
        let state = self.belief_state(t);
        let idle: Vec<usize> = (0..self.setup.robots.len())
            .filter(|r| !self.robot_busy(*r))
            .collect();
        let mut next = Vec::new();
        let mut changed = Vec::new();
        for r in idle {
            let planned = d.robot_next.iter().find(|n| n.robot == r).copied();
            match self.ask(&d, &state, r, planned, t) {
                None => {
                    self.stopped = true;
                    d.robot_next.clear();
                    return d;
                }
                Some(chosen) => {
                    if chosen.map(|n| n.action) != planned.map(|n| n.action) {
                        changed.push(r);
                    }
                    next.extend(chosen);
                }
            }
        }
        self.reassign(&mut d, next, &changed);
        d
    }

    /// Asks the policy what idle robot `r` starts: `Some(None)` to wait, `None` to stop.
    fn ask(
        &mut self,
        d: &Decision,
        state: &BeliefState,
        r: usize,
        planned: Option<RobotNext>,
        t: f64,
    ) -> Option<Option<RobotNext>> {
        let options: Vec<RobotNext> = d.options.iter().filter(|o| o.robot == r).copied().collect();
        let point = DecisionPoint {
            t,
            robot: r,
            options: options.iter().map(|o| o.action).collect(),
            planned: planned.map(|n| n.action),
            state: state.clone(),
        };
        match self.policy.as_deref_mut()?.choose(&point) {
            Choice::Stop => None,
            Choice::Start(a) => Some(options.into_iter().find(|o| o.action == a)),
            Choice::Wait => Some(None),
        }
    }

    /// The plan as the policy's choices make it: the robots start `next`; where a robot's
    /// choice differs from the plan's (`changed`), the actions the plan had given it are shown
    /// to the person (else they would wait for a robot that does not come). The plan event
    /// the recorders see says the same.
    fn reassign(&self, d: &mut Decision, next: Vec<RobotNext>, changed: &[usize]) {
        let tree = &self.setup.tree;
        for (a, who) in &mut d.view.assignment {
            if let Some(n) = next.iter().find(|n| n.action == *a) {
                *who = tandem_task::Agent::Robot(n.robot);
            } else if let tandem_task::Agent::Robot(r) = *who {
                if changed.contains(&r) && tree.action(*a).capability.human {
                    *who = tandem_task::Agent::Human;
                }
            }
        }
        debug_assert_eq!(d.event.assignment.len(), d.view.assignment.len());
        for (entry, (_, who)) in d.event.assignment.iter_mut().zip(&d.view.assignment) {
            entry.2 = *who;
        }
        d.event.robot_starts = next.iter().map(|n| RobotStart::of(tree, n)).collect();
        d.robot_next = next;
    }

    /// The episode ended at `t`: the policy is told what the decision side knew then.
    pub(crate) fn end(&mut self, t: f64) {
        if self.policy.is_none() {
            return;
        }
        let state = self.belief_state(t);
        if let Some(p) = self.policy.as_deref_mut() {
            p.ended(t, &state);
        }
    }

    /// What the decision side knows now, as a policy is shown it: no random draw (the
    /// person's remaining time is the last prediction's, counted down).
    fn belief_state(&self, t: f64) -> BeliefState {
        let tree = &self.setup.tree;
        let progress = &self.belief.progress;
        let human = self.belief.human_current(t).map(|(a, _, _)| {
            let last = self.log.predictions.iter().rev().find(|p| p.1 == a);
            (a, last.map_or(0.0, |p| (p.2 - (t - p.0)).max(0.0)))
        });
        BeliefState {
            actions: tree.ids().map(|a| progress.state(a)).collect(),
            enabled: tree.ids().map(|a| progress.is_enabled(tree, a)).collect(),
            human,
            robots: self
                .busy_robots(t)
                .iter()
                .map(|b| b.map(|b| (b.action, b.remaining_s)))
                .collect(),
        }
    }

    /// The robots at work, as the planner sees them: what remains of the duration each was
    /// given.
    fn busy_robots(&self, t: f64) -> Vec<Option<Busy>> {
        self.log
            .robot_estimate
            .iter()
            .map(|e| {
                e.map(|(action, estimate, start)| Busy {
                    action,
                    remaining_s: (estimate.map_or(0.0, |d| d.guarded_s()) - (t - start)).max(0.0),
                })
            })
            .collect()
    }

    /// Samples the belief about the human's current action: four times a second for
    /// scoring, and as often as the recorder asks.
    fn watch(&mut self, t: f64, recorder: &mut dyn Recorder) {
        let Some((a, _, _)) = self.belief.human_current(t) else {
            return;
        };
        let m = &mut self.watchers;
        if t >= m.next_scoring {
            m.next_scoring = t + PREDICTION_PERIOD_S;
            let e = self.belief.estimate_with(&mut m.scoring, t);
            // Scored against the truth afterwards, with the interval the robust planner
            // would guard against now; and by the belief itself, once it sees the action end.
            let situation = self.belief.situation();
            let c = &mut self.belief.calibration;
            let half_width = c.half_width(situation, e.remaining_sigma_s);
            self.log
                .predictions
                .push((t, a, e.remaining_s, e.remaining_sigma_s, half_width));
            c.predicted(a, situation, t, e.remaining_s);
        }
        let Some(period) = recorder.belief_period_s() else {
            return;
        };
        if t >= m.next_recorder {
            m.next_recorder = t + period;
            let e = self.belief.estimate_with(&mut m.recorder, t);
            let beta = self.belief.beta();
            let mean = |f: fn(&tandem_human::model::Beta) -> f64| {
                beta.iter().map(f).sum::<f64>() / beta.len().max(1) as f64
            };
            recorder.belief(&BeliefSample {
                t,
                action: self.setup.tree.action(a).name.clone(),
                remaining_s: e.remaining_s,
                sigma_s: e.remaining_sigma_s,
                beta: [
                    mean(|b| b.time_scale),
                    mean(|b| b.time_shift),
                    mean(|b| b.amplitude_scale),
                ],
            });
        }
    }

    /// A robot's verdict on its action: its estimate against its execution, which the
    /// timing model learns from when the action succeeded.
    fn robot_ended(&mut self, e: &RobotEvent, recorder: &mut dyn Recorder) {
        let log = &mut self.log;
        // The verdict ends the robot's job only if it is on the action it was sent to.
        let job = &mut log.robot_estimate[e.robot];
        let estimate = match job {
            Some((a, d, _)) if *a == e.action => {
                let d = *d;
                *job = None;
                d
            }
            _ => None,
        };
        if e.outcome == RobotOutcome::Placed {
            log.placed_estimates.push((e.robot, e.action, estimate));
            // What the forecast of the safety layer did not foresee is the correction's;
            // how far the duration given was off, the calibration's.
            let forecast = e.planned_s * self.safety_factor[e.robot];
            self.timing[e.robot].learn(forecast, estimate, e.duration_s);
        }
        if e.outcome == RobotOutcome::Dropped {
            log.failures.drops += 1;
        }
        let name = &self.setup.tree.action(e.action).name;
        if e.outcome != RobotOutcome::Placed {
            recorder.log(e.t, &format!("robot {name}: {}", e.outcome.name()));
        }
        let given_s = estimate.map(|d| d.guarded_s());
        recorder.robot_action(e.t, name, given_s, e.duration_s);
    }

    /// Books one thing the belief noticed.
    fn note(&mut self, n: &Noticed, t: f64, recorder: &mut dyn Recorder) {
        let setup = self.setup;
        let log = &mut self.log;
        let name = |a: &ActionId| setup.tree.action(*a).name.as_str();
        // "robot" alone, or "robot0", "robot1" with several.
        let robot = |r: usize| match setup.robots.len() {
            1 => "robot".to_string(),
            _ => tandem_task::Agent::Robot(r).to_string(),
        };
        let text = match n {
            Noticed::Recognised(a) => {
                log.recognitions.push((t, *a));
                format!("recognised the human's action as {}", name(a))
            }
            Noticed::Revised { from, to } => {
                log.failures.revisions += 1;
                format!("revised the human's action: {} -> {}", name(from), name(to))
            }
            Noticed::HumanFinished(a) => {
                log.human_finished.push((t, *a));
                recorder.done(t, setup.layout.object[a.0]);
                format!("human finished {}", name(a))
            }
            Noticed::HumanGaveUp(a) => format!("human left {} unfinished", name(a)),
            Noticed::RobotFinished(r, a) => {
                self.timing[*r].arm_moved();
                recorder.done(t, setup.layout.object[a.0]);
                format!("{} placed {}", robot(*r), name(a))
            }
            Noticed::RobotConflict(r, a) => {
                self.timing[*r].arm_moved();
                log.failures.conflicts += 1;
                format!("{} stopped: {} was taken", robot(*r), name(a))
            }
            Noticed::RobotFailed(r, a) => {
                self.timing[*r].arm_moved();
                log.failures.failed_actions += 1;
                format!("{} failed {}", robot(*r), name(a))
            }
        };
        recorder.log(t, &text);
    }

    /// What plan `d` gave the person: for the scores against the truth after the episode,
    /// and for the calibration.
    fn note_planned(&mut self, d: &Decision, t: f64) {
        let log = d.ahead.iter().map(|a| (t, a.action, a.mean_s, a.above_s));
        self.log.ahead.extend(log);
        let current = self.belief.human_current(t).map(|c| c.0);
        let person = PlannedPerson {
            t,
            situation: self.belief.situation(),
            current: current
                .zip(d.event.current)
                .map(|(action, (mean_s, above_s))| PlannedAction {
                    action,
                    mean_s,
                    above_s,
                }),
            ahead: &d.ahead,
        };
        self.belief.calibration.planned(person);
    }

    /// Shows the plan to the worker and starts each idle robot's next action.
    fn dispatch(
        &mut self,
        d: Decision,
        seen: &[[f64; 3]],
        t: f64,
        io: &mut dyn RobotIo,
        recorder: &mut dyn Recorder,
    ) {
        let setup = self.setup;
        self.log.replans += 1;
        recorder.plan(&d.event);
        self.note_planned(&d, t);
        self.log.view = d.view;
        for next in d.robot_next {
            let (r, a, estimate) = (next.robot, next.action, next.duration);
            if !self.belief.progress.is_enabled(&setup.tree, a) {
                continue;
            }
            match io.dispatch(r, a, seen) {
                Ok(_) => {
                    self.belief.robot_started(r, a);
                    self.log.robot_estimate[r] = Some((a, estimate, t));
                    self.safety_factor[r] = next.safety_factor;
                    self.log.dispatched.push(Dispatched {
                        t,
                        robot: r,
                        action: a,
                        safety_factor: next.safety_factor,
                    });
                }
                Err(Refusal::PathConflict {
                    by,
                    idle,
                    clearance_m,
                }) => {
                    // Not while `by` stays as it is: plan again at once without it.
                    self.belief.robot_blocked_by(r, a, by);
                    self.log.path_waits += 1;
                    self.log.replan_now = true;
                    let name = &setup.tree.action(a).name;
                    let who = tandem_task::Agent::Robot(r);
                    let place = if idle { "where it stands" } else { "its path" };
                    let text = format!(
                        "{who} holds back from {name}: its path passes {:.0} mm from \
                         robot{by}'s {place}",
                        clearance_m * 1e3
                    );
                    recorder.log(t, &text);
                }
                Err(Refusal::Unplannable) => self.belief.robot_cannot_do(r, a),
            }
        }
    }
}
