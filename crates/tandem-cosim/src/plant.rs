//! What the decision side acts on, in one value: the truth, and on the robots' side their
//! controllers, their memory of the camera's frames, their safety monitors and whether each
//! arm's collision detection sensed a contact. The loop ([`crate::episode`]) steps it, shows
//! the decision side what it senses, and passes the decisions back through [`RobotIo`].
//!
//! A plant can be copied ([`Clone`]): the copy goes on exactly as the original would (its
//! generators draw the same numbers next), which paired episodes use ([`crate::paired`]).

use tandem_task::ActionId;

use crate::calibrate::CalibrationSet;
use crate::config::EpisodeConfig;
use crate::controller::{RobotController, RobotEvent, Sight};
use crate::decide::{Decider, Log};
use crate::monitor::SafetyMonitor;
use crate::perception::Percepts;
use crate::plan::PlanView;
use crate::record::Recorder;
use crate::result::{truth_at, AheadPrediction, EpisodeResult, Failures, Prediction};
use crate::robot_io::{Refusal, RobotIo};
use crate::setup::{CosimError, Setup};
use crate::truth::Truth;

#[derive(Clone)]
pub(crate) struct Plant<'a> {
    setup: &'a Setup,
    pub(crate) truth: Truth<'a>,
    controllers: Vec<RobotController>,
    /// The robots' controllers keep their own memory of the camera's frames (as the
    /// planner's belief does: two subscribers to one camera), updated before the decision
    /// side steps.
    seen: Vec<[f64; 3]>,
    safety: Vec<SafetyMonitor>,
    sensed: Vec<bool>,
    /// What the truth saw go wrong for the person (the belief cannot know it).
    failures: Failures,
    dt: f64,
}

impl<'a> Plant<'a> {
    pub(crate) fn new(setup: &'a Setup, cfg: &EpisodeConfig) -> Result<Plant<'a>, CosimError> {
        let truth = Truth::new(setup, cfg)?;
        let robots = setup.robots.len();
        let dt = truth.world().dt as f64;
        Ok(Plant {
            setup,
            truth,
            controllers: vec![RobotController::default(); robots],
            seen: setup.objects_at_start(),
            safety: (0..robots).map(|r| setup.monitor(r, dt)).collect(),
            sensed: vec![false; robots],
            failures: Failures::default(),
            dt,
        })
    }

    /// The most steps an episode of `cfg` takes.
    pub(crate) fn max_steps(&self, cfg: &EpisodeConfig) -> u64 {
        (cfg.time_limit_s / self.dt).ceil() as u64
    }

    /// Nothing is left to do, or nothing can move on.
    pub(crate) fn ended(&self) -> bool {
        self.truth.all_done() || self.truth.stuck()
    }

    /// One step: the monitors decide each arm's override from what they have seen (the parts
    /// where the decision side's camera memory `parts_seen` puts them), the truth steps, and
    /// the sensors read it; the robots' controllers judge their actions. What the decision
    /// side is shown: the percepts and the controllers' verdicts.
    pub(crate) fn sense(
        &mut self,
        parts_seen: &[[f64; 3]],
        recorder: &mut dyn Recorder,
    ) -> (Percepts, Vec<RobotEvent>) {
        let parts = parts_with_sizes(self.setup, parts_seen);
        let time = self.truth.time();
        let decisions: Vec<_> = self
            .safety
            .iter_mut()
            .enumerate()
            .map(|(r, s)| {
                let robot = self.truth.robot_self(r, self.controllers[r].carrying());
                s.decide(time, &parts, &robot, self.sensed[r], self.dt)
            })
            .collect();
        let (happened, sample) = self.truth.step(&decisions);
        recorder.safety(&sample);
        self.failures.conflicts += usize::from(happened.human_conflict);
        self.failures.failed_actions += usize::from(happened.human_failed);
        let percepts = self.truth.perceive();
        if let Some(frame) = &percepts.body {
            self.safety.iter_mut().for_each(|s| s.observe(frame));
        }
        self.sensed.clone_from(&percepts.contact_sensed);
        let events = self.judge_robots(&percepts);
        (percepts, events)
    }

    /// Each working robot's controller judges its step from its own readings and the
    /// camera's sightings (the newest of each object), and tells its executor what to do.
    fn judge_robots(&mut self, percepts: &Percepts) -> Vec<RobotEvent> {
        if let Some(frame) = &percepts.objects {
            for s in frame {
                if let Some(p) = self.seen.get_mut(s.object) {
                    *p = s.position;
                }
            }
        }
        let sight = Sight {
            t: percepts.hand.t,
            seen: &self.seen,
            new_frame: percepts.objects.is_some(),
            hand: &percepts.hand,
        };
        let mut events = Vec::new();
        for reading in &percepts.robots {
            let (command, event) =
                self.controllers[reading.robot].judge(self.setup, reading, &sight);
            if let Some(c) = command {
                self.truth.command_robot(reading.robot, c);
            }
            events.extend(event);
        }
        events
    }

    /// [`RobotIo::planned`] without keeping anything: the same answer, the plant unchanged.
    pub(crate) fn plan_length(&self, r: usize, a: ActionId, seen: &[[f64; 3]]) -> Option<f64> {
        self.truth.robot_plan_length(r, a, seen)
    }

    /// Whether the worker would do the same now shown `a` as shown `b`.
    pub(crate) fn same_to_worker(&self, a: &PlanView, b: &PlanView) -> bool {
        a == b || self.truth.worker_choice(a) == self.truth.worker_choice(b)
    }

    /// After the decision side's step: the worker reads the plan it is shown.
    pub(crate) fn show(&mut self, view: &PlanView) {
        self.truth.worker_chooses(view);
    }

    /// The episode's result, from what really happened and what the decision side logged.
    pub(crate) fn finish(self, mut decider: Decider) -> EpisodeResult {
        decider.end(self.truth.time());
        let mut log: Log = std::mem::take(&mut decider.log);
        log.failures.conflicts += self.failures.conflicts;
        log.failures.failed_actions += self.failures.failed_actions;
        let mut result = finish(self.truth, log, self.setup);
        result.calibration = decider.calibration();
        result
    }
}

/// Scores the episode against what really happened.
fn finish(mut truth: Truth, log: Log, setup: &Setup) -> EpisodeResult {
    let completed = truth.all_done();
    let unfinished = truth.unfinished();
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
        let given = found.and_then(|i| estimates.remove(i).2);
        record.estimated_s = given.map(|d| d.guarded_s());
        record.half_width_s = given.map(|d| d.half_width_s);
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
        .filter_map(|&(t, a, predicted_s, sigma_s, half_width_s)| {
            let h = truth_at(&intervals, t)?;
            Some(Prediction {
                t,
                predicted_s,
                sigma_s,
                half_width_s,
                true_s: h.end_s - t,
                recognised_correctly: h.action == a,
            })
        })
        .collect();
    let ahead = AheadPrediction::scored(&log.ahead, &intervals);
    EpisodeResult {
        completed,
        completion_s,
        actions,
        replans: log.replans,
        planner_time_s: log.planner_time_s,
        plan_times_s: log.plan_times_s.clone(),
        recognized: log.recognitions.len(),
        recognized_correctly,
        failures: log.failures,
        placed,
        predictions,
        ahead,
        safety,
        dispatched: log.dispatched.clone(),
        unfinished,
        calibration: CalibrationSet::default(),
    }
}

/// The parts as the camera last saw them, with their half extents (the robot knows the parts'
/// sizes from the scene): for the monitor, which counts a part lifted beside the hand as the
/// hand's.
fn parts_with_sizes(setup: &Setup, seen: &[[f64; 3]]) -> Vec<([f64; 3], [f64; 3])> {
    seen.iter()
        .zip(&setup.scene.spec.objects)
        .map(|(c, o)| (*c, o.size.map(|s| s / 2.0)))
        .collect()
}

/// The robots as the decision side reaches them: each one's motion planner and executor (in
/// the truth) under its own controller, which judges its actions from its sensors.
impl RobotIo for Plant<'_> {
    fn planned(&mut self, r: usize, a: ActionId, seen: &[[f64; 3]]) -> Option<f64> {
        self.truth.robot_planned(r, a, seen)
    }
    fn dispatch(&mut self, r: usize, a: ActionId, seen: &[[f64; 3]]) -> Result<f64, Refusal> {
        let planned_s = self.truth.dispatch_robot(r, a, seen)?;
        let object = self.setup.layout.object[a.0];
        let at = seen.get(object).copied().unwrap_or([f64::NAN; 3]);
        self.controllers[r].start(self.setup, a, at, self.truth.time(), planned_s);
        Ok(planned_s)
    }
}
