//! One episode of the closed loop: truth → sensors → belief → planner → robot, every step.

use std::time::Instant;

use tandem_human::worker::WorkerProfile;
use tandem_sim::world::World;
use tandem_task::ActionId;

use tandem_human::uncertainty::{Estimator, EstimatorConfig};

use crate::belief::{Belief, Noticed};
use crate::monitor::SafetyMonitor;
use crate::perception::RobotEvent;
use crate::plan::{plan, Busy, Decision, PlanEvent, PlanView, Planner};
use crate::result::{truth_at, EpisodeResult, Failures, Prediction};
use crate::setup::{CosimError, Setup};
use crate::timing::RobotTiming;
use crate::truth::{Refusal, SafetySample, Truth};

/// One episode's settings.
#[derive(Debug, Clone, PartialEq)]
pub struct EpisodeConfig {
    pub worker: WorkerProfile,
    pub planner: Planner,
    pub seed: u64,
    /// The episode ends, incomplete, at this simulated time.
    pub time_limit_s: f64,
    /// While the robot waits, plan again this often.
    pub replan_period_s: f64,
}

impl EpisodeConfig {
    pub fn new(worker: WorkerProfile, planner: Planner, seed: u64) -> EpisodeConfig {
        EpisodeConfig {
            worker,
            planner,
            seed,
            time_limit_s: 120.0,
            replan_period_s: 0.5,
        }
    }
}

/// Sees an episode as it runs (a recording, a live view). Every method has a default that
/// does nothing. It sees the truth (to draw it) but decides nothing.
pub trait Recorder {
    /// Before the first step.
    fn start(&mut self, _setup: &Setup, _world: &World) {}
    /// After every physics step.
    fn step(&mut self, _world: &World) {}
    /// After every physics step: the safety monitor's decision and what really happened.
    fn safety(&mut self, _sample: &SafetySample) {}
    /// After every plan.
    fn plan(&mut self, _event: &PlanEvent) {}
    /// How often the recorder wants [`Recorder::belief`] samples (none by default). They are
    /// drawn with a generator of their own: recording never changes an episode.
    fn belief_period_s(&self) -> Option<f64> {
        None
    }
    /// What the belief expects of the human's current action.
    fn belief(&mut self, _sample: &BeliefSample) {}
    /// The belief counts the action on object `object` as done.
    fn done(&mut self, _t: f64, _object: usize) {}
    /// A robot action ended: its name, the duration the planner was given, the executed one.
    fn robot_action(&mut self, _t: f64, _name: &str, _estimate_s: Option<f64>, _executed_s: f64) {}
    /// The episode is over (the result holds the truth the predictions are scored against).
    fn end(&mut self, _result: &EpisodeResult) {}
    /// A line of the episode's log.
    fn log(&mut self, _t: f64, _text: &str) {}
}

/// The belief about the human's current action at one instant.
#[derive(Debug, Clone, PartialEq)]
pub struct BeliefSample {
    pub t: f64,
    pub action: String,
    /// t̄_0 and one σ_0 of what remains of it.
    pub remaining_s: f64,
    pub sigma_s: f64,
    /// The adapted β, mean of the axes: time scale S_t, time shift s_t (s), amplitude S_D.
    pub beta: [f64; 3],
}

/// A recorder that records nothing.
pub struct NoRecorder;

impl Recorder for NoRecorder {}

/// Two recorders seeing the same episode (a recording and a trace, say).
pub struct Tee<'a>(pub &'a mut dyn Recorder, pub &'a mut dyn Recorder);

impl Recorder for Tee<'_> {
    fn start(&mut self, setup: &Setup, world: &World) {
        self.0.start(setup, world);
        self.1.start(setup, world);
    }
    fn step(&mut self, world: &World) {
        self.0.step(world);
        self.1.step(world);
    }
    fn safety(&mut self, sample: &SafetySample) {
        self.0.safety(sample);
        self.1.safety(sample);
    }
    fn plan(&mut self, event: &PlanEvent) {
        self.0.plan(event);
        self.1.plan(event);
    }
    fn belief_period_s(&self) -> Option<f64> {
        match (self.0.belief_period_s(), self.1.belief_period_s()) {
            (Some(a), Some(b)) => Some(a.min(b)),
            (a, b) => a.or(b),
        }
    }
    fn belief(&mut self, sample: &BeliefSample) {
        self.0.belief(sample);
        self.1.belief(sample);
    }
    fn done(&mut self, t: f64, object: usize) {
        self.0.done(t, object);
        self.1.done(t, object);
    }
    fn robot_action(&mut self, t: f64, name: &str, estimate_s: Option<f64>, executed_s: f64) {
        self.0.robot_action(t, name, estimate_s, executed_s);
        self.1.robot_action(t, name, estimate_s, executed_s);
    }
    fn end(&mut self, result: &EpisodeResult) {
        self.0.end(result);
        self.1.end(result);
    }
    fn log(&mut self, t: f64, text: &str) {
        self.0.log(t, text);
        self.1.log(t, text);
    }
}

/// Runs one episode to completion or to its time limit.
pub fn run_episode(setup: &Setup, cfg: &EpisodeConfig) -> Result<EpisodeResult, CosimError> {
    run_recorded(setup, cfg, &mut NoRecorder)
}

/// How often the belief's prediction of the human is logged, seconds.
const PREDICTION_PERIOD_S: f64 = 0.25;

/// What the loop keeps besides the systems: the plan shown to the worker, counters.
#[derive(Default)]
struct Log {
    view: PlanView,
    replans: usize,
    planner_time_s: f64,
    failures: Failures,
    /// (time, action) of each first recognition, scored against the truth afterwards.
    recognitions: Vec<(f64, ActionId)>,
    predictions: Vec<(f64, ActionId, f64, f64)>,
    /// Per robot: the action under way, the duration the planner gave it, and when it
    /// started; then the estimate of every robot action that was placed, by robot.
    robot_estimate: Vec<Option<(ActionId, Option<f64>, f64)>>,
    placed_estimates: Vec<(usize, ActionId, Option<f64>)>,
    /// Robot starts held back because their paths would meet another arm's; and whether to
    /// plan again at the next step (one was).
    path_waits: usize,
    replan_now: bool,
}

/// Samples of the belief for scoring and for recorders, each with its own generator.
struct Monitors {
    scoring: Estimator,
    recorder: Estimator,
    next_scoring: f64,
    next_recorder: f64,
}

/// Runs one episode, showing it to `recorder`.
pub fn run_recorded(
    setup: &Setup,
    cfg: &EpisodeConfig,
    recorder: &mut dyn Recorder,
) -> Result<EpisodeResult, CosimError> {
    run_loop(setup, cfg, recorder, &mut |_, _| {})
}

/// The loop; `meddle` is called before every step (the tests inject faults through it).
fn run_loop(
    setup: &Setup,
    cfg: &EpisodeConfig,
    recorder: &mut dyn Recorder,
    meddle: &mut dyn FnMut(&mut Truth, &mut Belief),
) -> Result<EpisodeResult, CosimError> {
    let mut truth = Truth::new(setup, cfg)?;
    let mut belief = Belief::new(setup, cfg.seed);
    let robots = setup.robots.len();
    let mut timing = vec![RobotTiming::new(); robots];
    let dt = truth.world().dt as f64;
    let mut safety: Vec<SafetyMonitor> = setup
        .arms
        .iter()
        .map(|arm| {
            SafetyMonitor::new(
                setup.safety.clone(),
                setup.scene.spec.body,
                setup.scene.spec.hand.radius,
                arm.stopping.clone(),
                arm.moving_mass_kg,
                dt,
            )
        })
        .collect();
    let mut sensed = vec![false; robots];
    let mut log = Log {
        robot_estimate: vec![None; robots],
        ..Log::default()
    };
    let mut next_plan = 0.0;
    let mut monitors = Monitors {
        scoring: Estimator::new(EstimatorConfig::default(), cfg.seed.wrapping_add(3)),
        recorder: Estimator::new(EstimatorConfig::default(), cfg.seed.wrapping_add(4)),
        next_scoring: 0.0,
        next_recorder: 0.0,
    };
    recorder.start(setup, truth.world());
    let max_steps = (cfg.time_limit_s / truth.world().dt as f64).ceil() as u64;
    for _ in 0..max_steps {
        if truth.all_done() {
            break;
        }
        meddle(&mut truth, &mut belief);
        let parts = parts_seen(setup, belief.objects_seen());
        let decisions: Vec<_> = safety
            .iter_mut()
            .enumerate()
            .map(|(r, s)| s.decide(truth.time(), &parts, &truth.robot_self(r), sensed[r], dt))
            .collect();
        let (robot_events, happened, sample) = truth.step(&decisions, belief.objects_seen());
        recorder.safety(&sample);
        log.failures.conflicts += usize::from(happened.human_conflict);
        log.failures.failed_actions += usize::from(happened.human_failed);
        let percepts = truth.perceive(robot_events);
        if let Some(frame) = &percepts.body {
            safety.iter_mut().for_each(|s| s.observe(frame));
        }
        sensed.clone_from(&percepts.contact_sensed);
        for e in &percepts.robots {
            robot_ended(e, &mut log, &mut timing[e.robot], setup, recorder);
        }
        let noticed = belief.observe(&percepts);
        for n in &noticed {
            note(n, truth.time(), &mut log, &mut timing, setup, recorder);
        }
        recorder.step(truth.world());
        let t = truth.time();
        watch(&belief, &mut monitors, t, &mut log, setup, recorder);
        let some_idle = (0..robots).any(|r| !truth.robot_busy(r));
        let replan_now = std::mem::take(&mut log.replan_now);
        if some_idle && (replan_now || !noticed.is_empty() || t >= next_plan) {
            next_plan = t + cfg.replan_period_s;
            let started = Instant::now();
            let seen = belief.objects_seen().to_vec();
            let busy = busy_robots(&log, t);
            let mut duration =
                |r: usize, a| timing[r].duration(a, || truth.robot_planned(r, a, &seen));
            let decision = plan(cfg.planner, setup, &mut belief, &mut duration, &busy, t);
            log.planner_time_s += started.elapsed().as_secs_f64();
            match decision {
                Some(d) => dispatch(d, &seen, &mut truth, &mut belief, &mut log, setup, recorder),
                // Nothing the robot could do: the plan shown gives the robot nothing.
                None => log.view = PlanView::default(),
            }
        }
        // The worker chooses after the plan is made, so that at the start it has one.
        truth.worker_chooses(&log.view);
    }
    let result = finish(truth, log, setup);
    recorder.end(&result);
    Ok(result)
}

/// The parts as the camera last saw them, with their half extents (the robot knows the parts'
/// sizes from the scene): for the monitor, which counts a part lifted beside the hand as the
/// hand's.
fn parts_seen(setup: &Setup, seen: &[[f64; 3]]) -> Vec<([f64; 3], [f64; 3])> {
    seen.iter()
        .zip(&setup.scene.spec.objects)
        .map(|(c, o)| (*c, o.size.map(|s| s / 2.0)))
        .collect()
}

/// The robots at work, as the planner sees them: what remains of the duration each was given.
fn busy_robots(log: &Log, t: f64) -> Vec<Option<Busy>> {
    log.robot_estimate
        .iter()
        .map(|e| {
            e.map(|(action, estimate, start)| Busy {
                action,
                remaining_s: (estimate.unwrap_or(0.0) - (t - start)).max(0.0),
            })
        })
        .collect()
}

/// Samples the belief about the human's current action: four times a second for scoring, and
/// as often as the recorder asks.
fn watch(
    belief: &Belief,
    m: &mut Monitors,
    t: f64,
    log: &mut Log,
    setup: &Setup,
    recorder: &mut dyn Recorder,
) {
    let Some((a, _, _)) = belief.human_current(t) else {
        return;
    };
    if t >= m.next_scoring {
        m.next_scoring = t + PREDICTION_PERIOD_S;
        let e = belief.estimate_with(&mut m.scoring, t);
        log.predictions
            .push((t, a, e.remaining_s, e.remaining_sigma_s));
    }
    let Some(period) = recorder.belief_period_s() else {
        return;
    };
    if t >= m.next_recorder {
        m.next_recorder = t + period;
        let e = belief.estimate_with(&mut m.recorder, t);
        let beta = belief.beta();
        let mean = |f: fn(&tandem_human::model::Beta) -> f64| {
            beta.iter().map(f).sum::<f64>() / beta.len().max(1) as f64
        };
        recorder.belief(&BeliefSample {
            t,
            action: setup.tree.action(a).name.clone(),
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

/// The robot reported the end of an action: its estimate against its execution, which the
/// timing model learns from when the action succeeded.
fn robot_ended(
    e: &RobotEvent,
    log: &mut Log,
    timing: &mut RobotTiming,
    setup: &Setup,
    recorder: &mut dyn Recorder,
) {
    let estimate = log.robot_estimate[e.robot]
        .take()
        .filter(|(a, _, _)| *a == e.action)
        .and_then(|(_, d, _)| d);
    if e.outcome == tandem_sim::pick::Outcome::Placed {
        log.placed_estimates.push((e.robot, e.action, estimate));
        timing.learn(e.planned_s, e.duration_s);
    }
    if matches!(e.outcome, tandem_sim::pick::Outcome::Dropped { .. }) {
        log.failures.drops += 1;
    }
    let name = &setup.tree.action(e.action).name;
    if e.outcome != tandem_sim::pick::Outcome::Placed {
        recorder.log(e.t, &format!("robot {name}: {:?}", e.outcome));
    }
    recorder.robot_action(e.t, name, estimate, e.duration_s);
}

/// Books one thing the belief noticed.
fn note(
    n: &Noticed,
    t: f64,
    log: &mut Log,
    timing: &mut [RobotTiming],
    setup: &Setup,
    recorder: &mut dyn Recorder,
) {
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
            recorder.done(t, setup.layout.object[a.0]);
            format!("human finished {}", name(a))
        }
        Noticed::HumanGaveUp(a) => format!("human left {} unfinished", name(a)),
        Noticed::RobotFinished(r, a) => {
            timing[*r].arm_moved();
            recorder.done(t, setup.layout.object[a.0]);
            format!("{} placed {}", robot(*r), name(a))
        }
        Noticed::RobotConflict(r, a) => {
            timing[*r].arm_moved();
            log.failures.conflicts += 1;
            format!("{} stopped: {} was taken", robot(*r), name(a))
        }
        Noticed::RobotFailed(r, a) => {
            timing[*r].arm_moved();
            log.failures.failed_actions += 1;
            format!("{} failed {}", robot(*r), name(a))
        }
    };
    recorder.log(t, &text);
}

/// Shows the plan to the worker and starts each idle robot's next action.
fn dispatch(
    d: Decision,
    seen: &[[f64; 3]],
    truth: &mut Truth,
    belief: &mut Belief,
    log: &mut Log,
    setup: &Setup,
    recorder: &mut dyn Recorder,
) {
    log.replans += 1;
    recorder.plan(&d.event);
    log.view = d.view;
    for (r, a, estimate_s) in d.robot_next {
        if !belief.progress.is_enabled(&setup.tree, a) {
            continue;
        }
        match truth.dispatch_robot(r, a, seen) {
            Ok(()) => {
                belief.robot_started(r, a);
                log.robot_estimate[r] = Some((a, estimate_s, truth.time()));
            }
            Err(refusal) => {
                let name = &setup.tree.action(a).name;
                let who = tandem_task::Agent::Robot(r);
                if let Refusal::PathConflict {
                    by,
                    idle,
                    clearance_m,
                } = refusal
                {
                    // Not while `by` stays as it is: plan again at once without it.
                    belief.robot_blocked_by(r, a, by);
                    log.path_waits += 1;
                    log.replan_now = true;
                    let place = if idle { "where it stands" } else { "its path" };
                    let text = format!(
                        "{who} holds back from {name}: its path passes {:.0} mm from \
                         robot{by}'s {place}",
                        clearance_m * 1e3
                    );
                    recorder.log(truth.time(), &text);
                }
                if let Refusal::Unplannable(_) = refusal {
                    belief.robot_cannot_do(r, a);
                }
            }
        }
    }
}

/// Scores the episode against what really happened.
fn finish(mut truth: Truth, log: Log, setup: &Setup) -> EpisodeResult {
    let completed = truth.all_done();
    truth.close_contacts();
    let mut safety = truth.safety_tally().figures.clone();
    let (world, mut actions, intervals) = truth.into_history();
    if world.arms.len() > 1 {
        safety.min_arm_separation_m = Some(world.min_arm_arm_distance as f64);
        safety.arm_path_waits = log.path_waits;
    }
    // Each robot action records the duration the planner was given for it: the first
    // unclaimed placement by the same robot of the same action.
    let mut estimates = log.placed_estimates.clone();
    for record in actions.iter_mut() {
        let tandem_task::Agent::Robot(robot) = record.agent else {
            continue;
        };
        let name = &record.name;
        let found = estimates
            .iter()
            .position(|(r, a, _)| *r == robot && setup.tree.action(*a).name == *name);
        record.estimated_s = found.and_then(|i| estimates.remove(i).2);
    }
    let tree = &setup.tree;
    let placed = tree
        .ids()
        .map(|a| {
            let inside = world.rests_in(setup.layout.object[a.0], &setup.layout.area[a.0]);
            (tree.action(a).name.clone(), inside)
        })
        .collect();
    let completion_s = if completed {
        actions.iter().map(|r| r.end_s).fold(0.0, f64::max)
    } else {
        world.time
    };
    let recognized_correctly = log
        .recognitions
        .iter()
        .filter(|(t, a)| truth_at(&intervals, *t).is_some_and(|h| h.action == *a))
        .count();
    let predictions = log
        .predictions
        .iter()
        .filter_map(|&(t, a, predicted_s, sigma_s)| {
            let h = truth_at(&intervals, t)?;
            Some(Prediction {
                t,
                predicted_s,
                sigma_s,
                true_s: h.end_s - t,
                recognised_correctly: h.action == a,
            })
        })
        .collect();
    EpisodeResult {
        completed,
        completion_s,
        actions,
        replans: log.replans,
        planner_time_s: log.planner_time_s,
        recognized: log.recognitions.len(),
        recognized_correctly,
        failures: log.failures,
        placed,
        predictions,
        safety,
    }
}

#[cfg(test)]
mod tests {
    //! The loop's honesty: the belief cannot read the truth, a failure is not a success, and a
    //! misrecognition has consequences.

    use super::*;

    fn setup() -> Setup {
        crate::setup::scene("desktop_assembly.toml")
    }

    fn decisions(
        setup: &Setup,
        cfg: &EpisodeConfig,
        meddle: &mut dyn FnMut(&mut Truth, &mut Belief),
    ) -> (EpisodeResult, Vec<PlanEvent>) {
        struct Plans(Vec<PlanEvent>);
        impl Recorder for Plans {
            fn plan(&mut self, e: &PlanEvent) {
                self.0.push(e.clone());
            }
        }
        let mut plans = Plans(Vec::new());
        let mut r = run_loop(setup, cfg, &mut plans, meddle).unwrap();
        r.planner_time_s = 0.0;
        (r, plans.0)
    }

    /// Every action of the desktop task done exactly once, every object resting in its area.
    fn each_action_done_once(r: &EpisodeResult) {
        let mut names: Vec<&str> = r.actions.iter().map(|a| a.name.as_str()).collect();
        names.sort();
        assert_eq!(
            names,
            ["fan", "hood", "label", "memory", "tape"],
            "each once"
        );
        assert!(r.placed.iter().all(|p| p.1), "{:?}", r.placed);
    }

    /// The speeds SSM assumes are bounds the simulated workers respect: at every step of
    /// episodes of every preset worker, no part of the hand or arm moves faster than v_h
    /// (ISO 13855's 2.0 m/s) and no part of the trunk or head faster than the trunk's.
    #[test]
    fn the_simulated_workers_respect_the_speeds_safety_assumes() {
        use tandem_sim::body::Keypoints;
        let setup = setup();
        let s = &setup.safety;
        for worker in WorkerProfile::PRESETS {
            for seed in 0..3 {
                let cfg = EpisodeConfig::new(
                    WorkerProfile::named(worker).unwrap(),
                    Planner::Robust,
                    seed,
                );
                let mut before: Option<Keypoints> = None;
                let (mut limb, mut trunk) = (0.0f64, 0.0f64);
                let mut steps = 0;
                decisions(&setup, &cfg, &mut |t, _| {
                    let now = t.body();
                    if let Some(b) = before {
                        let v = |a: tandem_sim::world::Vector3, b: tandem_sim::world::Vector3| {
                            ((a - b).length() * 240.0) as f64
                        };
                        limb = limb
                            .max(v(now.hand, b.hand))
                            .max(v(now.elbow, b.elbow))
                            .max(v(now.shoulder, b.shoulder));
                        trunk = trunk
                            .max(v(now.neck, b.neck))
                            .max(v(now.head, b.head))
                            .max(v(now.pelvis, b.pelvis));
                        steps += 1;
                    }
                    before = Some(now);
                });
                assert!(steps > 1000);
                assert!(
                    limb <= s.human_speed_mps,
                    "{worker} {seed}: limb {limb} m/s"
                );
                assert!(
                    trunk <= s.trunk_speed_mps + 1e-3,
                    "{worker} {seed}: trunk {trunk}"
                );
                // Not vacuous: the hands come near the bound, and the trunk leans.
                if worker == "efficient" {
                    assert!(limb > 1.5, "{limb}");
                }
            }
        }
    }

    #[test]
    fn hidden_truth_changes_no_decision_and_observed_truth_does() {
        let setup = setup();
        let cfg = EpisodeConfig::new(WorkerProfile::lazy(), Planner::Robust, 4);
        let plain = decisions(&setup, &cfg, &mut |_, _| {});
        // The worker's true tempo, rewritten every step: the sensors do not report it.
        let hidden = decisions(&setup, &cfg, &mut |t, _| t.scramble_true_tempo());
        assert_eq!(plain, hidden);
        // The hand's position, 5 mm off for a while: the sensors report it, the plans change.
        let mut k = 0;
        let seen = decisions(&setup, &cfg, &mut |t, _| {
            k += 1;
            t.shift_hand(if (200..400).contains(&k) { 0.005 } else { 0.0 });
        });
        assert_ne!(plain.1, seen.1, "a change the belief can see must show");
    }

    /// Two UR5s at one desk: with their paths checked against each other they keep more than
    /// the checked clearance apart; started unchecked, they come closer than it (into each
    /// other, on some seeds), so the check is what keeps them apart.
    #[test]
    fn two_arms_keep_apart_because_their_paths_are_checked() {
        let setup = crate::setup::scene("desktop_two_arms.toml");
        let closest = |unchecked: bool, seed: u64| {
            let cfg = EpisodeConfig::new(WorkerProfile::lazy(), Planner::Robust, seed);
            let (r, _) = decisions(&setup, &cfg, &mut |t, _| t.unchecked_paths = unchecked);
            assert!(r.completed, "{r:?}");
            let waits = r.safety.arm_path_waits;
            (r.safety.min_arm_separation_m.unwrap(), waits)
        };
        let mut unchecked_min = f64::INFINITY;
        for seed in 0..4 {
            let (checked, waits) = closest(false, seed);
            assert!(checked > 0.02, "seed {seed}: {checked} m");
            assert!(waits > 0, "seed {seed}: the check held nothing back");
            let (free, no_waits) = closest(true, seed);
            assert_eq!(no_waits, 0);
            eprintln!("seed {seed}: checked {checked:.3} m, unchecked {free:.3} m");
            unchecked_min = unchecked_min.min(free);
        }
        assert!(
            unchecked_min < 0.02,
            "unchecked, the arms still kept {unchecked_min} m apart"
        );
    }

    #[test]
    fn a_dropped_object_is_not_done_and_is_redone() {
        let setup = setup();
        let cfg = EpisodeConfig::new(WorkerProfile::efficient(), Planner::Robust, 2);
        let mut dropped = false;
        let (r, _) = decisions(&setup, &cfg, &mut |t, _| {
            // The first moment after 1.5 s that it holds its part.
            if !dropped && t.time() > 1.5 {
                dropped = t.drop_robot_grasp();
            }
        });
        assert!(dropped, "the robot carried something after 1.5 s");
        assert!(r.completed, "{r:?}");
        assert!(r.failures.failed_actions >= 1, "{:?}", r.failures);
        each_action_done_once(&r);
    }

    #[test]
    fn a_misrecognition_has_consequences_and_nothing_is_lost() {
        let setup = setup();
        let cfg = EpisodeConfig::new(WorkerProfile::lazy(), Planner::Robust, 1);
        let (right, _) = decisions(&setup, &cfg, &mut |_, _| {});
        let mut once = true;
        let (wrong, _) = decisions(&setup, &cfg, &mut |_, b| {
            if std::mem::take(&mut once) {
                b.mislabel_next = true;
            }
        });
        assert_ne!(right, wrong, "a wrong name changes the episode");

        assert!(
            wrong.recognized_correctly < wrong.recognized,
            "the tally sees it: {} of {}",
            wrong.recognized_correctly,
            wrong.recognized
        );
        assert!(
            wrong.failures.revisions + wrong.failures.conflicts >= 1,
            "the belief corrects itself or the robot runs into the human: {:?}",
            wrong.failures
        );
        assert!(wrong.completed);
        each_action_done_once(&wrong);
    }

    /// The worker sees the first plan before it starts: it never goes first for the action
    /// that plan sends the robot to. (Choosing before any plan, the efficient worker took the
    /// fan on seed 0, and the first plan sent the robot for it too.)
    #[test]
    fn the_worker_starts_from_the_first_plan() {
        let setup = setup();
        for seed in 0..6 {
            let cfg = EpisodeConfig::new(WorkerProfile::efficient(), Planner::Robust, seed);
            let (r, plans) = decisions(&setup, &cfg, &mut |_, _| {});
            let robot_first = &plans[0].robot_starts[0].action;
            let human_first = r
                .actions
                .iter()
                .filter(|a| a.agent == tandem_task::Agent::Human)
                .min_by(|a, b| a.start_s.total_cmp(&b.start_s))
                .map(|a| a.name.clone());
            assert_ne!(human_first.as_ref(), Some(robot_first), "seed {seed}");
            assert_eq!(r.failures.conflicts, 0, "seed {seed}: {:?}", r.failures);
        }
    }

    #[test]
    fn a_robot_sent_for_what_the_human_took_stops_and_nothing_is_done_twice() {
        let setup = setup();
        let cfg = EpisodeConfig::new(WorkerProfile::efficient(), Planner::Robust, 0);
        // The worker goes at once, before any plan, for the action the first plan gives the
        // robot: that plan has seen nothing yet, so it sends the robot there too.
        let (_, plain) = decisions(&setup, &cfg, &mut |_, _| {});
        let target = plain[0].robot_starts[0].action.clone();
        let id = setup.tree.find(&target).unwrap();
        let mut first = true;
        let (r, plans) = decisions(&setup, &cfg, &mut |t, _| {
            if std::mem::take(&mut first) {
                t.force_choice = Some(id);
                t.worker_chooses(&PlanView::default());
            }
        });
        assert_eq!(plans[0].robot_starts[0].action, target);
        // Stopped once, it is not sent back while the hand has the part (it was sent again
        // and again, 7 times on this seed), and the camera's naming of the part sticks (the
        // recogniser renamed it 17 times).
        assert_eq!(r.failures.conflicts, 1, "{:?}", r.failures);
        assert!(r.failures.revisions <= 1, "{:?}", r.failures);
        assert!(r.completed, "{r:?}");
        let l = r.actions.iter().find(|a| a.name == target).unwrap();
        assert_eq!(l.agent, tandem_task::Agent::Human, "{r:?}");
        each_action_done_once(&r);
    }
}
