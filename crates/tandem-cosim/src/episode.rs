//! One episode of the closed loop: truth → sensors → belief → planner → robot, every step.

use std::time::Instant;

use tandem_human::worker::WorkerProfile;
use tandem_sim::world::World;
use tandem_task::ActionId;

use crate::belief::{Belief, Noticed};
use crate::plan::{plan, Decision, PlanEvent, PlanView, Planner};
use crate::result::{truth_at, EpisodeResult, Failures, Prediction};
use crate::setup::{CosimError, Setup};
use crate::timing::RobotTiming;
use crate::truth::Truth;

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
    /// After every plan.
    fn plan(&mut self, _event: &PlanEvent) {}
    /// What the belief expects of the human's current action, four times a second.
    fn belief(&mut self, _sample: &BeliefSample) {}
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
    /// The adapted time scale S_t, mean of the axes.
    pub time_scale: f64,
}

/// A recorder that records nothing.
pub struct NoRecorder;

impl Recorder for NoRecorder {}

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
    let mut timing = RobotTiming::new(&setup.home_estimates);
    let mut log = Log::default();
    let mut next_plan = 0.0;
    let mut next_prediction = 0.0;
    recorder.start(setup, truth.world());
    let max_steps = (cfg.time_limit_s / truth.world().dt as f64).ceil() as u64;
    for _ in 0..max_steps {
        if truth.all_done() {
            break;
        }
        meddle(&mut truth, &mut belief);
        truth.worker_chooses(&log.view);
        let (robot_event, happened) = truth.step();
        log.failures.conflicts += usize::from(happened.human_conflict);
        log.failures.failed_actions += usize::from(happened.human_failed);
        let percepts = truth.perceive(robot_event);
        let noticed = belief.observe(&percepts);
        for n in &noticed {
            note(n, truth.time(), &mut log, &mut timing, setup, recorder);
        }
        recorder.step(truth.world());

        let t = truth.time();
        // What the belief expects of the human's current action, four times a second (scored
        // against the truth at the end).
        if t >= next_prediction {
            next_prediction = t + PREDICTION_PERIOD_S;
            if let Some((a, _, _)) = belief.human_current(t) {
                let e = belief.estimate(t, &[]);
                log.predictions
                    .push((t, a, e.remaining_s, e.remaining_sigma_s));
                let beta = belief.beta();
                recorder.belief(&BeliefSample {
                    t,
                    action: setup.tree.action(a).name.clone(),
                    remaining_s: e.remaining_s,
                    sigma_s: e.remaining_sigma_s,
                    time_scale: beta.iter().map(|b| b.time_scale).sum::<f64>()
                        / beta.len().max(1) as f64,
                });
            }
        }
        if !truth.robot_busy() && (!noticed.is_empty() || t >= next_plan) {
            next_plan = t + cfg.replan_period_s;
            let started = Instant::now();
            let mut dry_run = |a| timing.duration(a, || truth.robot_dry_run(a));
            let decision = plan(cfg.planner, setup, &mut belief, &mut dry_run, t);
            log.planner_time_s += started.elapsed().as_secs_f64();
            if let Some(d) = decision {
                dispatch(d, &mut truth, &mut belief, &mut log, setup, recorder);
            }
        }
    }
    Ok(finish(truth, log, setup))
}

/// Books one thing the belief noticed.
fn note(
    n: &Noticed,
    t: f64,
    log: &mut Log,
    timing: &mut RobotTiming,
    setup: &Setup,
    recorder: &mut dyn Recorder,
) {
    let name = |a: &ActionId| setup.tree.action(*a).name.as_str();
    let text = match n {
        Noticed::Recognised(a) => {
            log.recognitions.push((t, *a));
            format!("recognised the human's action as {}", name(a))
        }
        Noticed::Revised { from, to } => {
            log.failures.revisions += 1;
            format!("revised the human's action: {} -> {}", name(from), name(to))
        }
        Noticed::HumanFinished(a) => format!("human finished {}", name(a)),
        Noticed::HumanGaveUp(a) => format!("human left {} unfinished", name(a)),
        Noticed::RobotFinished(a) => {
            timing.arm_moved();
            format!("robot placed {}", name(a))
        }
        Noticed::RobotConflict(a) => {
            timing.arm_moved();
            log.failures.conflicts += 1;
            format!("robot stopped: {} was taken", name(a))
        }
        Noticed::RobotFailed(a) => {
            timing.arm_moved();
            log.failures.failed_actions += 1;
            format!("robot failed {}", name(a))
        }
    };
    recorder.log(t, &text);
}

/// Shows the plan to the worker and starts the robot's next action.
fn dispatch(
    d: Decision,
    truth: &mut Truth,
    belief: &mut Belief,
    log: &mut Log,
    setup: &Setup,
    recorder: &mut dyn Recorder,
) {
    log.replans += 1;
    recorder.plan(&d.event);
    log.view = d.view;
    let Some(a) = d.robot_next else { return };
    if !belief.progress.is_enabled(&setup.tree, a) {
        return;
    }
    match truth.dispatch_robot(a) {
        Ok(()) => {
            belief.robot_started(a);
        }
        Err(_) => belief.robot_cannot_do(a),
    }
}

/// Scores the episode against what really happened.
fn finish(truth: Truth, log: Log, setup: &Setup) -> EpisodeResult {
    let completed = truth.all_done();
    let (world, actions, intervals) = truth.into_history();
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
        min_hand_arm_distance_m: world.min_hand_arm_distance as f64,
        recognized: log.recognitions.len(),
        recognized_correctly,
        failures: log.failures,
        placed,
        predictions,
    }
}

#[cfg(test)]
mod tests {
    //! The loop's honesty: the belief cannot read the truth, a failure is not a success, and a
    //! misrecognition has consequences.

    use super::*;

    fn setup() -> Setup {
        Setup::load(
            &std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("../../scenes/desktop_assembly.toml"),
        )
        .unwrap()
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

    #[test]
    fn a_dropped_object_is_not_done_and_is_redone() {
        let setup = setup();
        let cfg = EpisodeConfig::new(WorkerProfile::efficient(), Planner::Robust, 2);
        let mut dropped = false;
        let (r, _) = decisions(&setup, &cfg, &mut |t, _| {
            if !dropped && t.time() > 2.5 {
                dropped = t.drop_robot_grasp();
            }
        });
        assert!(dropped, "the robot carried something at 2.5 s");
        assert!(r.completed, "{r:?}");
        assert!(r.failures.failed_actions >= 1, "{:?}", r.failures);
        let mut names: Vec<&str> = r.actions.iter().map(|a| a.name.as_str()).collect();
        names.sort();
        assert_eq!(
            names,
            ["fan", "hood", "label", "memory", "tape"],
            "each once"
        );
        assert!(r.placed.iter().all(|p| p.1), "{:?}", r.placed);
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
        let mut names: Vec<&str> = wrong.actions.iter().map(|a| a.name.as_str()).collect();
        names.sort();
        assert_eq!(
            names,
            ["fan", "hood", "label", "memory", "tape"],
            "each once"
        );
    }
}
