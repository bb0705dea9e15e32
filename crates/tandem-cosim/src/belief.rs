//! The belief side: what the planner thinks is going on, built from observations only
//! ([`Percepts`]): which action the human is doing and how far it has got, how fast this
//! worker is (β), how uncertain that makes the rest, and the task's progress.
//!
//! - The hand's samples are filtered into estimates of position and velocity.
//! - At each onset of motion the recogniser starts over on the actions the human may begin
//!   (enabled in the belief's progress); once it names one, that action is in progress by the
//!   human. It keeps listening: a later, stronger name revises the belief, and so does an object
//!   seen moving with the hand.
//! - The phase tracker dates the reach, the grasp dwell and the carry from the hand alone;
//!   each stroke's clock starts where the nominal stroke would have crossed the onset speed.
//! - The adapter updates β from each estimate against the recognised action's goal (the
//!   object, then the area, as last seen by the camera).
//! - The human's action is done when the hand stops in an area and the camera sees an object
//!   resting there that moved during the action; the robot's actions end by its own report.

use tandem_human::adapt::{AdaptConfig, Adapter, Observation};
use tandem_human::model::{ActionModel, Beta, Phase};
use tandem_human::observe::{Estimate, Observer};
use tandem_human::recognize::{Recognizer, RecognizerConfig};
use tandem_human::segment::{crossing_time, PhaseConfig, PhaseEvent, PhaseTracker, Targets};
use tandem_human::uncertainty::{CurrentAction, DurationEstimate, Estimator, EstimatorConfig};
use tandem_task::{ActionId, ActionState, Agent, Progress};

use crate::calibrate::{Calibrator, Situation};
use crate::controller::{set_down_in_area, RobotEvent, RobotOutcome};
use crate::forecast::ArmStart;
use crate::perception::{HandSample, ObjectSighting, Percepts};
use crate::seeds::DecisionSeed;
use crate::setup::Setup;

/// The share of the rise back to travel height after a set-down at which the hand counts as
/// withdrawn.
const WITHDRAWN: f64 = 0.8;
/// ... and at least this far up from the lowest, metres: a hand at rest is not rising (the
/// hand tracker's noise is 1 mm by default, and the lowest of noisy samples lies about three of
/// it below the hand).
const MIN_RISE_M: f64 = 0.01;
/// An object counts as moved once seen this far from where it last rested, metres.
const MOVED_M: f64 = 0.02;
/// ... and as carried by the hand when it moved and is this close to it (x, y), metres.
const CARRIED_M: f64 = 0.08;
/// ... and lifted this far above where it rested, metres.
const LIFTED_M: f64 = 0.015;
/// Why a robot may not be given an action for now.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Block {
    /// Its path would pass too close to this arm's path or standing place: until that arm
    /// starts or ends an action.
    Arm(usize),
    /// The part was taken from under the robot (a conflict): the hand has it until it is seen
    /// to finish or give up what it does.
    Human,
}

/// A robot action that failed this often is left to the human.
const ROBOT_ATTEMPTS: usize = 2;

/// What the belief noticed in one step (each is a reason to plan again).
#[derive(Debug, Clone, PartialEq)]
pub enum Noticed {
    Recognised(ActionId),
    Revised {
        from: ActionId,
        to: ActionId,
    },
    HumanFinished(ActionId),
    /// The hand stopped in an area but nothing it moved rests there: the action is open again.
    HumanGaveUp(ActionId),
    RobotFinished(usize, ActionId),
    /// The robot found its target gone or held.
    RobotConflict(usize, ActionId),
    RobotFailed(usize, ActionId),
}

/// The human's current action, as believed.
#[derive(Debug, Clone)]
struct Current {
    action: ActionId,
    /// Where the hand was at the onset (the reach's start).
    from: [f64; 2],
    model: ActionModel,
    /// The clock origin of the phase under way, and the phase.
    phase: Phase,
    origin_s: f64,
    /// When the person began it, as a plan counts an action's duration: from when they were
    /// free of the one before (or it became enabled, if later) to when they are free of it.
    began_s: f64,
    /// The camera has seen its object lifted with the hand.
    lifted: bool,
}

/// An action seen set down, the person not yet free of it: its end, for the calibration, is
/// when the hand is seen back up toward travel height (or moves on).
#[derive(Debug, Clone, Copy)]
struct Withdrawing {
    action: ActionId,
    /// When its reach's clock started.
    began_s: f64,
    /// When the hand stopped in the area.
    stopped_s: f64,
    /// The lowest the hand has been since it stopped there, m.
    lowest_m: f64,
}

/// What the camera last saw of each object, and where it last rested.
#[derive(Debug, Clone)]
struct Objects {
    seen: Vec<[f64; 3]>,
    rest: Vec<[f64; 3]>,
    /// Moved since the current human action's onset.
    moved: Vec<bool>,
}

impl Objects {
    /// Takes a camera frame; returns an object the hand is carrying (moved, lifted, beside
    /// the hand), if any.
    fn update(&mut self, sightings: &[ObjectSighting], hand: [f64; 2]) -> Option<usize> {
        let mut carried = None;
        for s in sightings {
            let i = s.object;
            self.seen[i] = s.position;
            if dist3(s.position, self.rest[i]) > MOVED_M {
                self.moved[i] = true;
                let near = (s.position[0] - hand[0]).hypot(s.position[1] - hand[1]) < CARRIED_M;
                let lifted = s.position[2] - self.rest[i][2] > LIFTED_M;
                if near && lifted {
                    carried = Some(i);
                }
            }
        }
        carried
    }

    fn xy(&self, i: usize) -> [f64; 2] {
        [self.seen[i][0], self.seen[i][1]]
    }
}

fn dist3(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

/// The planner's knowledge of the episode.
pub struct Belief<'a> {
    setup: &'a Setup,
    pub(crate) progress: Progress,
    observer: Observer,
    tracker: PhaseTracker,
    recognizer: Option<Recognizer>,
    adapter: Adapter,
    estimator: Estimator,
    /// The robust planner's intervals, calibrated from the belief's own predictions.
    pub(crate) calibration: Calibrator,
    current: Option<Current>,
    objects: Objects,
    last_estimate: Option<Estimate>,
    /// Per robot, per action: its failures, and whether it will not be given the action again
    /// (it cannot reach it, its path would meet another arm's, or it failed twice).
    robot_failures: Vec<Vec<usize>>,
    pub(crate) robot_cannot: Vec<Vec<bool>>,
    /// Per robot, per action: why it may not be given the action for now.
    pub(crate) robot_blocked: Vec<Vec<Option<Block>>>,
    /// Per robot: where it stands, as its own reports say (home, or where it placed its last
    /// part; a stopped or failed motion leaves that as it was).
    pub(crate) robot_at: Vec<ArmStart>,
    /// The onset speed's crossing time of the nominal stroke, to start stroke clocks.
    onset_lead_s: f64,
    /// The last onset: when, and where the hand was.
    onset_at: Option<(f64, [f64; 2])>,
    /// Per action: since when it has been enabled, as the belief's progress says (`None`
    /// while it is not). A person who reaches for an action before it may start (the hood
    /// while a robot still labels it) begins it only then.
    enabled_since: Vec<Option<f64>>,
    /// Since when the person has been free (the episode's start, or when they were seen free
    /// of their last action or giving it up).
    free_since_s: f64,
    /// The hand stopped in an area at this time: waiting for the camera to see what it set
    /// down (the current action stays open until then).
    releasing: Option<f64>,
    /// The lowest the hand has been since it stopped in an area, m.
    lowest_since_stop_m: f64,
    /// An action seen set down, the person not yet free of it.
    withdrawing: Option<Withdrawing>,
    /// How long the person takes from stopping in an area to being free again.
    pub(crate) release: Release,
    /// The hand's height in the last sample, m.
    hand_height: f64,
    /// Whether the hand was last seen still, short of its goal (a pause).
    paused: bool,
    /// Tests: the next recognition names another candidate than the recogniser did.
    #[cfg(test)]
    pub(crate) mislabel_next: bool,
}

impl<'a> Belief<'a> {
    pub fn new(setup: &'a Setup, seed: DecisionSeed) -> Belief<'a> {
        let tracker = PhaseTracker::new(PhaseConfig::default());
        let n = setup.scene.spec.objects.len();
        let start = setup.objects_at_start();
        // A representative stroke of the scene (30 cm) dates the onset crossing.
        let probe = setup.nominal.stroke(&[0.3, 0.0]);
        let onset_lead_s = crossing_time(&probe, tracker.config().onset_speed);
        Belief {
            setup,
            progress: Progress::new(&setup.tree),
            // 25 samples (0.1 s at 240 Hz): velocity noise below 1 cm/s for 1 mm position noise,
            // so that "stopped" and "moving" can be told apart.
            observer: Observer::filter(25),
            recognizer: None,
            adapter: Adapter::new(2, AdaptConfig::default()),
            estimator: Estimator::new(EstimatorConfig::default(), seed.belief()),
            calibration: Default::default(),
            current: None,
            objects: Objects {
                seen: start.clone(),
                rest: start,
                moved: vec![false; n],
            },
            last_estimate: None,
            robot_failures: vec![vec![0; setup.tree.len()]; setup.robots.len()],
            robot_cannot: vec![vec![false; setup.tree.len()]; setup.robots.len()],
            robot_blocked: vec![vec![None; setup.tree.len()]; setup.robots.len()],
            robot_at: vec![ArmStart::Home; setup.robots.len()],
            tracker,
            onset_lead_s,
            onset_at: None,
            enabled_since: vec![None; setup.tree.len()],
            free_since_s: 0.0,
            releasing: None,
            withdrawing: None,
            lowest_since_stop_m: f64::INFINITY,
            release: Release::default(),
            hand_height: 0.0,
            paused: false,
            #[cfg(test)]
            mislabel_next: false,
        }
    }

    /// The action the human is believed to be doing, its phase and that phase's clock.
    pub fn human_current(&self, t: f64) -> Option<(ActionId, Phase, f64)> {
        self.current
            .as_ref()
            .map(|c| (c.action, c.phase, t - c.origin_s))
    }

    /// The situation a prediction of the person made now is in, for the calibration.
    pub fn situation(&self) -> Situation {
        self.calibration
            .situation(self.current.is_some() && self.paused)
    }

    /// The nominal model of the current action (from where its reach began).
    pub fn current_model(&self) -> Option<&ActionModel> {
        self.current.as_ref().map(|c| &c.model)
    }

    pub fn beta(&self) -> &[Beta] {
        self.adapter.beta()
    }

    /// Where the human will be when the current action ends (its area), or the hand now.
    pub fn human_next_start(&self) -> [f64; 2] {
        match &self.current {
            Some(c) => self.setup.layout.area_center(c.action),
            None => self.last_estimate.map_or(
                [
                    self.setup.scene.spec.hand.start[0],
                    self.setup.scene.spec.hand.start[1],
                ],
                |e| e.position,
            ),
        }
    }

    /// Every object's centre where the camera last saw it, by object index.
    pub fn objects_seen(&self) -> &[[f64; 3]] {
        &self.objects.seen
    }

    /// The object of action `a` where the camera last saw it.
    pub fn object_seen(&self, a: ActionId) -> [f64; 2] {
        self.objects.xy(self.setup.layout.object[a.0])
    }

    /// The sampled durations of the current action's rest and of `future` actions, with the
    /// planner's estimator.
    pub fn estimate(&mut self, t: f64, future: &[ActionModel]) -> DurationEstimate {
        let (model, phase, clock) = self.current_for(t, future);
        let current = CurrentAction {
            model: &model,
            phase,
            clock,
        };
        let strokes = self.estimator.estimate(&self.adapter, current, future);
        self.with_release(t, strokes, self.release.median_s())
    }

    /// The same with another estimator: the scoring samples with a generator of its own (its
    /// predictions feed the calibration, so they are part of the decisions, on their own
    /// stream), and a recorder with another (watching an episode never changes it).
    pub fn estimate_with(&self, estimator: &mut Estimator, t: f64) -> DurationEstimate {
        let (model, phase, clock) = self.current_for(t, &[]);
        let current = CurrentAction {
            model: &model,
            phase,
            clock,
        };
        let strokes = estimator.estimate(&self.adapter, current, &[]);
        self.with_release(t, strokes, self.release.median_s())
    }

    /// What the strokes leave out added to an estimate of them: each action's release
    /// (`release_s`), and the rest of the current action's (none while the person is idle).
    pub fn with_release(
        &self,
        t: f64,
        mut strokes: DurationEstimate,
        release_s: f64,
    ) -> DurationEstimate {
        if self.current.is_some() {
            let since = self.releasing.map_or(0.0, |stopped| t - stopped);
            strokes.remaining_s += (release_s - since).max(0.0);
        }
        for (mean_s, _) in &mut strokes.future {
            *mean_s += release_s;
        }
        strokes
    }

    /// The current action's model, phase and clock (idle: the first future action, done).
    fn current_for(&self, t: f64, future: &[ActionModel]) -> (ActionModel, Phase, f64) {
        match &self.current {
            Some(c) => (c.model.clone(), c.phase, t - c.origin_s),
            None => (
                future.first().cloned().unwrap_or_else(|| {
                    let here = self.human_next_start();
                    self.setup.nominal.action(here, here, here)
                }),
                Phase::Carry,
                f64::INFINITY,
            ),
        }
    }

    /// Robot `r` starts `a`.
    pub fn robot_started(&mut self, r: usize, a: ActionId) -> bool {
        self.unblock(r);
        let started = self
            .progress
            .start(&self.setup.tree, a, Agent::Robot(r))
            .is_ok();
        if started {
            self.calibration.robot_took(a);
        }
        started
    }

    /// Robot `r` may not start `a` while robot `by` stays as it is: their paths would meet.
    pub fn robot_blocked_by(&mut self, r: usize, a: ActionId, by: usize) {
        self.robot_blocked[r][a.0] = Some(Block::Arm(by));
    }

    /// Robot `by` moves on (starts or ends an action): what it blocked is open again.
    fn unblock(&mut self, by: usize) {
        self.clear_blocks(Block::Arm(by));
    }

    fn clear_blocks(&mut self, which: Block) {
        for b in self.robot_blocked.iter_mut().flatten() {
            if *b == Some(which) {
                *b = None;
            }
        }
    }

    /// Takes what the sensors saw after one step.
    pub fn observe(&mut self, p: &Percepts) -> Vec<Noticed> {
        self.note_enabled(p.hand.t);
        let mut noticed = Vec::new();
        self.note_height(p.hand.height);
        self.withdrawn(p.hand.t, false);
        let carried = p
            .objects
            .as_ref()
            .and_then(|s| self.objects.update(s, p.hand.position));
        if p.objects.is_some() {
            if let Some(n) = self.confirm_release(p.hand.t, false) {
                noticed.push(n);
            }
        }
        if let Some(n) = self.hand_sample(&p.hand, carried) {
            noticed.push(n);
        }
        let hand_free = noticed
            .iter()
            .any(|n| matches!(n, Noticed::HumanFinished(_) | Noticed::HumanGaveUp(_)));
        if hand_free {
            self.clear_blocks(Block::Human);
        }
        noticed
    }

    /// Which actions are enabled at `t`, and since when.
    fn note_enabled(&mut self, t: f64) {
        let tree = &self.setup.tree;
        for a in tree.ids() {
            let since = &mut self.enabled_since[a.0];
            if !self.progress.is_enabled(tree, a) {
                *since = None;
            } else if since.is_none() {
                *since = Some(t);
            }
        }
    }

    /// When the person, named as doing `a`, began it as a plan counts it: once free of what
    /// they did before and `a` could start (if the belief had it blocked, as by the action it
    /// took the hand for, once free).
    fn began_s(&self, a: ActionId) -> f64 {
        let free = self.free_since_s;
        free.max(self.enabled_since[a.0].unwrap_or(free))
    }

    /// A robot's verdict on its action.
    pub fn robot_event(&mut self, e: &RobotEvent) -> Noticed {
        self.unblock(e.robot);
        let tree = &self.setup.tree;
        let a = e.action;
        match e.outcome {
            RobotOutcome::Placed => {
                let _ = self.progress.finish(tree, a);
                self.robot_at[e.robot] = ArmStart::After(a);
                let o = self.setup.layout.object[a.0];
                self.objects.rest[o] = self.objects.seen[o];
                Noticed::RobotFinished(e.robot, a)
            }
            RobotOutcome::Conflict => {
                // Someone took the part from under it: the hand has it, whatever the
                // recognition says, until it is seen to finish or give up what it does.
                let _ = self.progress.abandon(tree, a);
                self.robot_blocked[e.robot][a.0] = Some(Block::Human);
                Noticed::RobotConflict(e.robot, a)
            }
            _ => {
                let _ = self.progress.abandon(tree, a);
                self.robot_failures[e.robot][a.0] += 1;
                if self.robot_failures[e.robot][a.0] >= ROBOT_ATTEMPTS {
                    self.robot_cannot[e.robot][a.0] = true;
                }
                Noticed::RobotFailed(e.robot, a)
            }
        }
    }

    /// Robot `r` could not even plan `a` (an unreachable waypoint), or its path would meet an
    /// arm that stands idle.
    pub fn robot_cannot_do(&mut self, r: usize, a: ActionId) {
        self.robot_cannot[r][a.0] = true;
    }

    fn hand_sample(&mut self, s: &HandSample, carried: Option<usize>) -> Option<Noticed> {
        let e = self.observer.estimate(s.t, s.position)?;
        let since = self.last_estimate.map(|l| l.t);
        self.last_estimate = Some(e);
        let targets = self.current.as_ref().map(|c| self.targets(c.action));
        let event = self.tracker.observe(&e, targets.as_ref());
        let mut noticed = match event {
            Some(PhaseEvent::Onset { t }) => self.onset(t, e.position),
            Some(PhaseEvent::Arrived { t }) => {
                self.enter(Phase::Dwell, t);
                None
            }
            Some(PhaseEvent::Departed { t }) => {
                self.enter(Phase::Carry, t - self.onset_lead_s);
                None
            }
            Some(PhaseEvent::Released { t }) => {
                self.releasing = Some(t);
                self.lowest_since_stop_m = self.hand_height;
                self.recognizer = None;
                None
            }
            None => None,
        };
        if noticed.is_none() {
            noticed = self.recognise(&e, carried);
        }
        self.set_down_seen(&e, carried);
        self.adapt(&e, since);
        noticed
    }

    /// A carry too short for the tracker to see (the object was already at its area): once
    /// the camera has seen the current object lifted, the hand still and the object set down
    /// in its area mean a release all the same.
    fn set_down_seen(&mut self, e: &Estimate, carried: Option<usize>) {
        let Some(c) = self.current.as_mut() else {
            return;
        };
        let object = self.setup.layout.object[c.action.0];
        c.lifted |= carried == Some(object);
        let (lifted, a) = (c.lifted, c.action);
        if lifted && self.still(e) && self.releasing.is_none() && self.set_down(a) {
            self.releasing = Some(e.t);
            self.lowest_since_stop_m = self.hand_height;
            self.recognizer = None;
            self.tracker.reset();
        }
    }

    /// Whether the hand is still, by the tracker's measure.
    fn still(&self, e: &Estimate) -> bool {
        e.velocity[0].hypot(e.velocity[1]) < self.tracker.config().stop_speed
    }

    /// Whether the camera sees the object of `a`, moved during this action, set down (low,
    /// no higher than resting on the tallest object of the scene) inside the area of `a`.
    fn set_down(&self, a: ActionId) -> bool {
        let o = self.setup.layout.object[a.0];
        self.objects.moved[o] && set_down_in_area(self.setup, a, self.objects.seen[o])
    }

    fn targets(&self, a: ActionId) -> Targets {
        Targets {
            object: self.object_seen(a),
            area_center: self.setup.layout.area_center(a),
            area_half: self.setup.layout.area_half(a),
        }
    }

    /// The hand's height in a sample, and the lowest it has been since it stopped in an area.
    fn note_height(&mut self, height: f64) {
        self.hand_height = height;
        if self.releasing.is_some() {
            self.lowest_since_stop_m = self.lowest_since_stop_m.min(height);
        }
    }

    /// `a` (begun at `began_s`) is seen set down (the hand stopped in its area at
    /// `stopped_s`): its end is the hand's rise from the lowest it has been since it stopped.
    fn start_withdrawing(&mut self, action: ActionId, began_s: f64, stopped_s: f64) {
        self.withdrawing = Some(Withdrawing {
            action,
            began_s,
            stopped_s,
            lowest_m: self.lowest_since_stop_m.min(self.hand_height),
        });
    }

    /// The hand is back up from the action it set down (most of the way from the lowest it
    /// went since it stopped in the area to travel height, and by at least [`MIN_RISE_M`]), or
    /// moves on (`anyway`): that action's end, for the calibration. From the lowest, not from
    /// where it was when the camera confirmed the set-down: a hand that carries above travel
    /// height is still going down then (the lazy worker's, 0.23 s before it lets go), and
    /// taking its height then had ended the action before the release.
    fn withdrawn(&mut self, t: f64, anyway: bool) {
        let Some(w) = self.withdrawing.as_mut() else {
            return;
        };
        w.lowest_m = w.lowest_m.min(self.hand_height);
        let w = *w;
        let travel = self.setup.scene.spec.hand.start[2];
        let rise = self.hand_height - w.lowest_m;
        if anyway || rise >= (WITHDRAWN * (travel - w.lowest_m)).max(MIN_RISE_M) {
            self.calibration.finished(w.action, w.began_s, t);
            self.release.learn(t - w.stopped_s);
            self.withdrawing = None;
            self.free_since_s = t;
        }
    }

    /// The hand starts to move: a new action begins; which one is for the recogniser.
    fn onset(&mut self, t: f64, at: [f64; 2]) -> Option<Noticed> {
        let tree = &self.setup.tree;
        // The hand moves on: what it set down must be seen now, or the action was given up;
        // and whatever it set down, the person is free of it now.
        let mut noticed = self
            .releasing
            .is_some()
            .then(|| self.confirm_release(t, true))
            .flatten();
        self.withdrawn(t, true);
        if let Some(c) = self.current.take() {
            // A new reach while an action was still open: that one was given up.
            let _ = self.progress.abandon(tree, c.action);
            self.calibration.gave_up(c.action);
            self.free_since_s = t;
            noticed = Some(Noticed::HumanGaveUp(c.action));
        }
        for m in &mut self.objects.moved {
            *m = false;
        }
        let candidates: Vec<(usize, [f64; 2])> = self
            .progress
            .enabled(tree)
            .into_iter()
            .filter(|a| tree.action(*a).capability.human)
            .map(|a| (a.0, self.object_seen(a)))
            .collect();
        self.recognizer = Some(Recognizer::new(candidates, RecognizerConfig::default()));
        self.onset_at = Some((t, at));
        self.adapter.start_stroke();
        noticed
    }

    /// Listens to the recogniser and the camera: names, or renames, the human's action.
    fn recognise(&mut self, e: &Estimate, carried: Option<usize>) -> Option<Noticed> {
        let tree = &self.setup.tree;
        let mut named = self
            .recognizer
            .as_mut()
            .filter(|_| {
                // Once the camera has seen the action's part lifted with the hand, only
                // another part lifted with it renames the action.
                self.current
                    .as_ref()
                    .is_none_or(|c| c.phase != Phase::Carry && !c.lifted)
            })
            .and_then(|r| r.observe(e))
            .map(ActionId);
        let mut by_camera = false;
        if let Some(o) = carried {
            // An object moving with the hand names its action outright.
            let by_object = tree.ids().find(|a| {
                self.setup.layout.object[a.0] == o
                    && tree.action(*a).capability.human
                    && !self.progress.is_done(*a)
            });
            by_camera = by_object.is_some();
            named = by_object.or(named);
        }
        let new = named?;
        match self.current.as_ref().map(|c| c.action) {
            Some(old) if old == new => None,
            Some(old) => {
                if self.progress.state(new) != ActionState::Pending
                    || !self.enabled_without(old, new)
                {
                    return None;
                }
                let _ = self.progress.abandon(tree, old);
                let _ = self.progress.start(tree, new, Agent::Human);
                // The predictions made of the wrong action cannot be scored.
                self.calibration.forget(old);
                self.retarget(new);
                if let Some(c) = self.current.as_mut() {
                    c.lifted = by_camera;
                }
                Some(Noticed::Revised { from: old, to: new })
            }
            None => {
                #[cfg(test)]
                let new = self.mislabelled(new);
                if self.progress.start(tree, new, Agent::Human).is_err() {
                    return None;
                }
                let (onset_s, from) = self.onset_at.unwrap_or((e.t, e.position));
                let model = self.model_from(from, new);
                // Named with no reach seen (by the part it lifted): the person has moved on.
                self.withdrawn(e.t, true);
                let began_s = self.began_s(new);
                self.current = Some(Current {
                    action: new,
                    from,
                    model,
                    phase: Phase::Reach,
                    origin_s: onset_s - self.onset_lead_s,
                    began_s,
                    lifted: false,
                });
                Some(Noticed::Recognised(new))
            }
        }
    }

    /// Tests: another enabled human action than `named`, once.
    #[cfg(test)]
    fn mislabelled(&mut self, named: ActionId) -> ActionId {
        if !std::mem::take(&mut self.mislabel_next) {
            return named;
        }
        let tree = &self.setup.tree;
        self.progress
            .enabled(tree)
            .into_iter()
            .find(|a| *a != named && tree.action(*a).capability.human)
            .unwrap_or(named)
    }

    /// Whether `new` would be enabled once `old` is no longer in progress.
    fn enabled_without(&self, old: ActionId, new: ActionId) -> bool {
        let mut p = self.progress.clone();
        let _ = p.abandon(&self.setup.tree, old);
        p.is_enabled(&self.setup.tree, new)
    }

    /// The nominal model of action `a` done from hand position `from`, its object where the
    /// camera last saw it.
    pub(crate) fn model_from(&self, from: [f64; 2], a: ActionId) -> ActionModel {
        self.setup
            .nominal
            .action(from, self.object_seen(a), self.setup.layout.area_center(a))
    }

    /// The current action becomes `a` (same phase and clock, its own goals).
    fn retarget(&mut self, a: ActionId) {
        let from = self.current.as_ref().map_or([0.0; 2], |c| c.from);
        let model = self.model_from(from, a);
        let began_s = self.began_s(a);
        if let Some(c) = self.current.as_mut() {
            c.action = a;
            c.model = model;
            c.began_s = began_s;
        }
    }

    fn enter(&mut self, phase: Phase, origin_s: f64) {
        if let Some(c) = self.current.as_mut() {
            c.phase = phase;
            c.origin_s = origin_s;
            self.adapter.start_stroke();
        }
    }

    /// After the hand stopped in an area, on each camera frame: the action is done once an
    /// object that moved during it is seen set down (low, inside the area) in the area of an
    /// open human action — usually the current one. Nothing within half a second (or now, when
    /// `now_or_never`: the hand has moved on): given up.
    fn confirm_release(&mut self, t: f64, now_or_never: bool) -> Option<Noticed> {
        let since = self.releasing?;
        let tree = &self.setup.tree;
        let (c, began_s) = self.current.as_ref().map(|c| (c.action, c.began_s))?;
        let layout = &self.setup.layout;
        let open = |a: &ActionId| {
            tree.action(*a).capability.human
                && matches!(
                    self.progress.state(*a),
                    ActionState::Pending | ActionState::InProgress(Agent::Human)
                )
        };
        let done = std::iter::once(c)
            .chain(tree.ids())
            .find(|a| open(a) && self.set_down(*a));
        let Some(a) = done else {
            if t - since < 0.5 && !now_or_never {
                return None;
            }
            self.releasing = None;
            self.current = None;
            let _ = self.progress.abandon(tree, c);
            self.calibration.gave_up(c);
            self.free_since_s = t;
            return Some(Noticed::HumanGaveUp(c));
        };
        self.releasing = None;
        self.current = None;
        let began_s = if a == c { began_s } else { self.began_s(a) };
        if a != c {
            let _ = self.progress.abandon(tree, c);
            let _ = self.progress.start(tree, a, Agent::Human);
            self.calibration.forget(c);
        }
        let _ = self.progress.finish(tree, a);
        self.withdrawn(t, true);
        self.start_withdrawing(a, began_s, since);
        let o = layout.object[a.0];
        self.objects.rest[o] = self.objects.seen[o];
        Some(Noticed::HumanFinished(a))
    }

    /// One adaptation step against the current phase's goal.
    fn adapt(&mut self, e: &Estimate, since: Option<f64>) {
        let Some(c) = &self.current else { return };
        let (stroke, goal) = match c.phase {
            Phase::Reach => (&c.model.reach, self.object_seen(c.action)),
            Phase::Carry => (&c.model.carry, self.setup.layout.area_center(c.action)),
            Phase::Dwell => {
                self.paused = false;
                return;
            }
        };
        // Stopped in the area, waiting for the camera to confirm the set-down: the stroke is
        // over and what remains is the release, not a pause (the hand may stop anywhere in
        // the area, not only at its centre).
        if self.releasing.is_some() {
            self.paused = false;
            return;
        }
        // A pause: the hand still, short of its goal. The strokes describe movement, not rest,
        // so the stroke's clock stops and the adapter learns nothing from it (else a person
        // who stops for a moment would be taken for a slow one from then on).
        let short = (goal[0] - e.position[0]).hypot(goal[1] - e.position[1])
            > self.tracker.config().stop_radius;
        self.paused = self.still(e) && short;
        if self.paused {
            if let (Some(c), Some(before)) = (self.current.as_mut(), since) {
                c.origin_s += e.t - before;
            }
            return;
        }
        let clock = e.t - c.origin_s;
        if clock <= 0.0 {
            return;
        }
        let obs = Observation {
            t: clock,
            to_go: vec![goal[0] - e.position[0], goal[1] - e.position[1]],
            velocity: e.velocity.to_vec(),
        };
        self.adapter.observe(stroke, &obs);
    }
}

/// How long the person takes from stopping in an area to being free again — setting the part
/// down and withdrawing the hand, which the planar strokes of the model do not contain (the
/// demonstrations are planar): learned from what the belief sees, from the hand stopped in the
/// area to the hand back up (or moving on), the median of those seen with a prior of
/// [`RELEASE_PRIOR_S`] counted as one (a median: a hand left resting in the area before the
/// next reach makes one long, and it should not lengthen every action after it).
#[derive(Debug, Clone, Default)]
pub struct Release {
    /// Kept sorted.
    seen_s: Vec<f64>,
}

/// The planner's model of a set-down before it has seen one, seconds (the safety forecast's
/// person sets a part down in as long).
pub const RELEASE_PRIOR_S: f64 = 0.25;

impl Release {
    fn learn(&mut self, seconds: f64) {
        if seconds.is_finite() && seconds >= 0.0 {
            let at = self.seen_s.partition_point(|s| *s < seconds);
            self.seen_s.insert(at, seconds);
        }
    }

    /// The release now: the median of the prior and what was seen, seconds.
    pub fn median_s(&self) -> f64 {
        let mut all = self.seen_s.clone();
        let at = all.partition_point(|s| *s < RELEASE_PRIOR_S);
        all.insert(at, RELEASE_PRIOR_S);
        let n = all.len();
        if n % 2 == 1 {
            all[n / 2]
        } else {
            0.5 * (all[n / 2 - 1] + all[n / 2])
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The belief with the person believed carrying the part of `name` since 4 s.
    fn carrying(belief: &mut Belief, name: &str) -> ActionId {
        let setup = belief.setup;
        let a = setup.tree.find(name).unwrap();
        let here = belief.human_next_start();
        belief.current = Some(Current {
            action: a,
            from: here,
            model: setup.nominal.action(here, here, here),
            phase: Phase::Carry,
            origin_s: 4.0,
            began_s: 3.0,
            lifted: true,
        });
        a
    }

    /// The release is added where the person still has it ahead: to every future action, to
    /// the current one until the hand stops in its area, and then only what is left of it.
    #[test]
    fn the_release_is_added_where_it_is_still_ahead() {
        let setup = crate::setup::scene("desktop_assembly.toml").without_forecast();
        let mut belief = Belief::new(&setup, DecisionSeed::from_log(0));
        let strokes = || DurationEstimate {
            remaining_s: 1.0,
            remaining_sigma_s: 0.1,
            future: vec![(2.0, 0.2), (3.0, 0.3)],
        };
        // Idle: only the future actions.
        let idle = belief.with_release(5.0, strokes(), 0.4);
        assert_eq!(idle.remaining_s, 1.0);
        assert_eq!(idle.future, vec![(2.4, 0.2), (3.4, 0.3)]);
        carrying(&mut belief, "fan");
        let carrying = belief.with_release(5.0, strokes(), 0.4);
        assert!((carrying.remaining_s - 1.4).abs() < 1e-12);
        // The hand stopped in the area 0.3 s ago: 0.1 s of the release is left; later, none.
        belief.releasing = Some(4.7);
        let stopped = belief.with_release(5.0, strokes(), 0.4);
        assert!((stopped.remaining_s - 1.1).abs() < 1e-12);
        assert_eq!(belief.with_release(6.0, strokes(), 0.4).remaining_s, 1.0);
    }

    /// A hand still short of its goal is a pause; a hand still in the area while the set-down
    /// waits for the camera is not, wherever in the area it stopped (the stroke is over).
    #[test]
    fn a_hand_stopped_in_its_area_is_releasing_not_paused() {
        let setup = crate::setup::scene("desktop_assembly.toml").without_forecast();
        let mut belief = Belief::new(&setup, DecisionSeed::from_log(0));
        let a = carrying(&mut belief, "fan");
        // Inside the fan's area (12 cm square), 5 cm off its centre: beyond the 3 cm a
        // stroke's goal is reached within.
        let centre = setup.layout.area_center(a);
        let still = Estimate {
            t: 5.0,
            position: [centre[0] + 0.05, centre[1]],
            velocity: [0.0, 0.0],
        };
        belief.adapt(&still, Some(4.9));
        assert!(belief.situation().paused);
        belief.releasing = Some(5.0);
        belief.adapt(&Estimate { t: 5.1, ..still }, Some(5.0));
        assert!(!belief.situation().paused);
    }

    /// The person is free again once the hand has risen most of the way from the lowest it
    /// went to travel height: a hand that carried above travel height (the lazy worker's, as
    /// sampled on the desk) and was still going down when the set-down was confirmed is not
    /// free until it has let go and come back up.
    #[test]
    fn the_person_is_free_once_the_hand_is_back_up_from_its_lowest() {
        let setup = crate::setup::scene("desktop_assembly.toml").without_forecast();
        assert!((setup.scene.spec.hand.start[2] - 0.10).abs() < 1e-9);
        let mut belief = Belief::new(&setup, DecisionSeed::from_log(0));
        let a = setup.tree.find("fan").unwrap();
        // Confirmed at 10.7 cm, going down to let go at 7.1 cm, then back up.
        belief.withdrawing = Some(Withdrawing {
            action: a,
            began_s: 2.0,
            stopped_s: 4.0,
            lowest_m: 0.107,
        });
        let heights = [
            (4.21, 0.102),
            (4.25, 0.088),
            (4.33, 0.071),
            (4.36, 0.076),
            (4.40, 0.090),
            (4.42, 0.096),
        ];
        let mut free_at = None;
        for (t, h) in heights {
            belief.hand_height = h;
            belief.withdrawn(t, false);
            if free_at.is_none() && belief.withdrawing.is_none() {
                free_at = Some(t);
            }
        }
        // 80 % of the way from 7.1 to 10 cm is 9.42 cm: free at 4.42 s, not at 4.21 s; the
        // next action begins then, as a plan counts it.
        assert_eq!(free_at, Some(4.42));
        assert_eq!(belief.free_since_s, 4.42);
        let release = belief.release.median_s();
        assert!(
            (release - 0.5 * (RELEASE_PRIOR_S + 0.42)).abs() < 1e-9,
            "{release}"
        );
    }

    /// The rise is counted from the lowest the hand went after it stopped in the area, also
    /// before the camera confirmed the set-down: a hand that let go at 7.1 cm and was back at
    /// 8 cm when the confirmation came is free at 80 % of the way from 7.1 cm (9.42 cm), not
    /// from 8 cm (9.6 cm).
    #[test]
    fn the_rise_counts_from_the_lowest_since_the_hand_stopped() {
        let setup = crate::setup::scene("desktop_assembly.toml").without_forecast();
        let mut belief = Belief::new(&setup, DecisionSeed::from_log(0));
        let a = setup.tree.find("fan").unwrap();
        belief.note_height(0.09);
        belief.releasing = Some(4.0);
        belief.lowest_since_stop_m = belief.hand_height;
        for h in [0.075, 0.071, 0.080] {
            belief.note_height(h);
        }
        belief.releasing = None;
        belief.start_withdrawing(a, 2.0, 4.0);
        belief.note_height(0.095);
        belief.withdrawn(4.3, false);
        assert!(belief.withdrawing.is_none(), "{:?}", belief.withdrawing);
    }

    /// An action begins, as a plan counts it, when the person is free of the one before and it
    /// may start: the hood, which may not overlap the label, when the robot has labelled, though
    /// the person was free before; an action open all along, when the person was free.
    #[test]
    fn an_action_begins_when_the_person_is_free_and_it_may_start() {
        let setup = crate::setup::scene("desktop_assembly.toml").without_forecast();
        let tree = &setup.tree;
        let mut belief = Belief::new(&setup, DecisionSeed::from_log(0));
        let id = |name: &str| tree.find(name).unwrap();
        belief.note_enabled(0.0);
        belief
            .progress
            .start(tree, id("label"), Agent::Robot(0))
            .unwrap();
        for (k, name) in ["fan", "memory", "tape"].into_iter().enumerate() {
            belief.progress.start(tree, id(name), Agent::Human).unwrap();
            belief.progress.finish(tree, id(name)).unwrap();
            belief.note_enabled(2.0 * (k + 1) as f64);
        }
        belief.free_since_s = 6.0;
        belief.note_enabled(6.5);
        assert_eq!(belief.enabled_since[id("hood").0], None);
        belief.progress.finish(tree, id("label")).unwrap();
        belief.note_enabled(7.25);
        assert_eq!(belief.began_s(id("hood")), 7.25);
        belief.free_since_s = 8.0;
        assert_eq!(belief.began_s(id("hood")), 8.0);
    }

    /// Before any set-down is seen, the prior; then the median of what was seen, the prior
    /// counting as one: one long wait with the hand in the area does not move it.
    #[test]
    fn the_release_learns_from_what_it_sees() {
        let mut r = Release::default();
        assert_eq!(r.median_s(), RELEASE_PRIOR_S);
        r.learn(0.45);
        assert!((r.median_s() - 0.5 * (RELEASE_PRIOR_S + 0.45)).abs() < 1e-12);
        r.learn(0.35);
        r.learn(f64::NAN);
        r.learn(-1.0);
        assert_eq!(r.median_s(), 0.35);
        r.learn(6.0);
        assert!((r.median_s() - 0.4).abs() < 1e-12, "{}", r.median_s());
    }
}
