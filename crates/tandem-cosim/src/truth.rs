//! The truth side: the physics world, the simulated worker and each arm's executor. Its state
//! is private to this module; the rest of the loop sees it only through the sensors
//! ([`Truth::perceive`]), the robots' own planners and executors (their planned durations,
//! starts and commands, and their view of themselves for safety) and — for drawing and for the
//! final tally, never for a decision — a read-only view of the world.
//!
//! The worker chooses its next action as a person at the bench would: among the actions that
//! are really possible now (their predecessors really done, nobody on their object), the one the
//! plan shown to it gives the human, else one only a human can do, else the first one the plan
//! does not give the robot. Its hand reaches at hover height, comes down onto the object half-way
//! through the grasp dwell and takes it only if it touches it, carries it clear of the table,
//! sets it down at the end of the carry and lets go; the action is done when the object rests in
//! its area. A grasp that finds the object gone (the robot took it) is given up.

use tandem_human::worker::{ActionGeometry, Performance, Worker};
use tandem_sim::body::{Keypoints, Region};
use tandem_sim::capsule::Capsule;
use tandem_sim::clearance::{densify, keeps_clear, sweep, Sweep, ARM_CLEARANCE_M};
use tandem_sim::drive::SphereMotion;
use tandem_sim::pick::{Outcome, PickPlace, Report};
use tandem_sim::separation::BodyPart;
use tandem_sim::world::{Vector3, World};
use tandem_task::{ActionId, ActionState, Agent, Progress};

use crate::config::EpisodeConfig;
use crate::contact::{SafetyTally, Slot, Touching};
use crate::controller::RobotCommand;
use crate::monitor::{RobotSelf, SafetyDecision};
use crate::perception::{Percepts, RobotTruth, SensorConfig, SensorSeeds, Sensors};
use crate::plan::PlanView;
use crate::result::{ActionRecord, HumanInterval, Stall, Unfinished};
use crate::robot_io::Refusal;
use crate::safety::robot_effective_mass;
use crate::seeds::Streams;
use crate::setup::{CosimError, Setup};

/// One physics step as the safety trace shows it (truth, for analysis; it decides nothing).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SafetySample {
    pub t: f64,
    /// The hand's true centre.
    pub hand: [f64; 3],
    /// The fastest point of the arm or the part it carries, m/s.
    pub robot_speed_mps: f64,
    /// The true separation of the body (the part the hand carries counts) and the arms, m,
    /// and the region it is measured from.
    pub separation_m: f64,
    pub nearest_region: Region,
    /// S_p of that region at the override the nearest arm runs (the monitor's), m.
    pub protective_distance_m: f64,
    /// The nearest arm's monitor's decision for this step.
    pub decision: SafetyDecision,
    /// The largest contact force of the step, N (from the contacts' dynamics).
    pub contact_n: Option<f64>,
    /// The body's true pose (for drawing).
    pub body: Keypoints,
}

/// The truth measures separations exactly up to this far beyond a region's S_p, m; beyond,
/// the capsules' lower bound stands in (a separation that far is no close call: the trace
/// and the tally then show the bound).
const EXACT_WITHIN_M: f64 = 0.1;

/// Contact slots per arm: the five regions, then the part the hand carries.
const SLOTS: usize = 6;

/// A part whose centre is this far below the table top has fallen off it, metres.
const FELL_OFF_Z: f32 = -0.05;

/// The carried object's bottom this high above the table, metres (clear of parts 3 cm tall).
const CARRY_CLEARANCE_M: f32 = 0.06;
/// How long the hand takes to set an object down at the end of a carry, seconds.
const SET_DOWN_S: f64 = 0.25;
/// After letting go, the hand withdraws this long before the action counts as over.
const WITHDRAW_S: f64 = 0.1;
/// The longest the worker waits for a part still moving after it let go, seconds.
const SETTLE_WAIT_S: f64 = 2.0;

/// An idle hand's way back to where it rests (the scene's hand start): a person waiting for
/// the next thing to do does not leave the hand over the parts.
#[derive(Clone)]
struct Return {
    from: Vector3,
    start_s: f64,
    duration_s: f64,
}

/// A body part whose lowest point is this close to the table top, pressed down by the arm,
/// is clamped against it, m.
const CLAMP_SUPPORT_M: f64 = 0.02;

/// The speed of a relaxed return to rest, m/s, and its shortest duration, s.
const RETURN_SPEED_MPS: f64 = 0.4;
/// The share of a reach over which the hand rises to hover height from where it began.
const LIFT_SHARE: f64 = 0.4;
const RETURN_MIN_S: f64 = 0.6;

/// What the worker's hand is doing.
#[derive(Clone)]
struct HandJob {
    action: ActionId,
    object: usize,
    perf: Performance,
    /// The hand's height when the action began (low if it had just given up a grasp), on top
    /// of the object, and where it sets the object down.
    start_z: f32,
    on_top_z: f32,
    place_z: f32,
    grasped: bool,
    released: bool,
}

/// What the worker makes of the plan it is shown.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum WorkerChoice {
    /// Its hand is at work: the plan changes nothing now.
    Busy,
    /// Nothing it may do: it rests its hand.
    Rest,
    Start(ActionId),
}

/// The robot's action in progress.
#[derive(Clone)]
struct RobotJob {
    action: ActionId,
    pick: PickPlace,
    /// The space its motion takes, with several arms (piece k is the pick's segment k).
    sweep: Option<Sweep>,
    /// Whether the truth let it start (the object was free); if not it will find out.
    started_in_truth: bool,
}

/// What happened to the truth in one step that the tally needs (not the belief).
#[derive(Debug, Default)]
pub(crate) struct Happened {
    /// The worker gave up a grasp: the object was gone or held.
    pub human_conflict: bool,
    /// A human action ended without its object resting in its area.
    pub human_failed: bool,
}

/// A motion an idle robot planned in one step, from the sightings `seen`.
#[derive(Clone)]
struct PlannedNow {
    step: u64,
    robot: usize,
    action: ActionId,
    seen: Vec<[f64; 3]>,
    pick: PickPlace,
}

#[derive(Clone)]
pub(crate) struct Truth<'a> {
    setup: &'a Setup,
    world: World,
    worker: Worker,
    sensors: Sensors,
    progress: Progress,
    hand: Option<HandJob>,
    returning: Option<Return>,
    /// Each arm's action in progress, by arm.
    robots: Vec<Option<RobotJob>>,
    hover_z: f32,
    records: Vec<ActionRecord>,
    intervals: Vec<HumanInterval>,
    tally: SafetyTally,
    /// The body as it is now and at the last step; the shoulder at rest.
    body: Keypoints,
    body_before: Keypoints,
    shoulder: Vector3,
    lean: Vector3,
    /// Per arm: the contacts under way, and whether its collision detection senses one.
    slots: Vec<[Slot; SLOTS]>,
    sensed: Vec<bool>,
    /// The motions idle robots planned this step (for their timing), for a start in the same
    /// step to take instead of planning again.
    planned_now: Vec<PlannedNow>,
    /// Tests: a displacement of the hand along x, metres.
    #[cfg(test)]
    hand_offset_x: f32,
    /// Tests: the action the worker takes next, whatever the plan says.
    #[cfg(test)]
    pub(crate) force_choice: Option<ActionId>,
    /// Tests: start robots without checking their paths against the other arms'.
    #[cfg(test)]
    pub(crate) unchecked_paths: bool,
}

impl<'a> Truth<'a> {
    pub(crate) fn new(setup: &'a Setup, cfg: &EpisodeConfig) -> Result<Truth<'a>, CosimError> {
        let world = setup.world()?;
        let streams = Streams::new(cfg.seed);
        let worker = Worker::new(cfg.worker.clone(), streams.worker())
            .map_err(|e| CosimError::Scene(e.to_string()))?;
        let s = &setup.safety;
        let sensors = Sensors::new(
            SensorConfig {
                hand_noise_m: cfg.worker.noise_m,
                object_noise_m: 0.002,
                camera_hz: 30.0,
                tracker_hz: s.tracker_hz,
                tracker_latency_s: s.tracker_latency_s,
                tracker_noise_m: s.tracker_noise_m,
            },
            SensorSeeds {
                hand_and_camera: streams.sensors(),
                tracker: streams.tracker(),
                vacuum: streams.vacuum(),
            },
            setup.robots.len(),
        );
        let spec = &setup.scene.spec;
        let shoulder = spec.body.rest_shoulder(spec.hand.start);
        let body = spec.body.pose_settled(shoulder, world.hand_position());
        let lean = body.shoulder - shoulder;
        Ok(Truth {
            setup,
            hover_z: setup.scene.spec.hand.start[2] as f32,
            world,
            worker,
            sensors,
            progress: Progress::new(&setup.tree),
            hand: None,
            returning: None,
            robots: (0..setup.robots.len()).map(|_| None).collect(),
            records: Vec::new(),
            intervals: Vec::new(),
            tally: SafetyTally::new(setup.safety.mode, setup.robots.len()),
            body,
            body_before: body,
            shoulder,
            lean,
            slots: (0..setup.robots.len())
                .map(|_| Default::default())
                .collect(),
            sensed: vec![false; setup.robots.len()],
            planned_now: Vec::new(),
            #[cfg(test)]
            hand_offset_x: 0.0,
            #[cfg(test)]
            force_choice: None,
            #[cfg(test)]
            unchecked_paths: false,
        })
    }

    pub(crate) fn time(&self) -> f64 {
        self.world.time
    }

    /// For recorders and the final tally only.
    pub(crate) fn world(&self) -> &World {
        &self.world
    }

    pub(crate) fn all_done(&self) -> bool {
        self.progress.all_done()
    }

    /// Robot `r`'s own plan of an action: the motion's length at full speed, planned from its
    /// arm as it stands (its joint sensors) and every object where the camera last saw it
    /// (`seen`, by object index) — no physics is stepped, and the truth's object poses play
    /// no part. `None`: it cannot plan it.
    /// A busy arm's next motion is planned from where its present one ends.
    pub(crate) fn robot_planned(
        &mut self,
        r: usize,
        a: ActionId,
        seen: &[[f64; 3]],
    ) -> Option<f64> {
        let (pick, idle) = self.plan_robot(r, a, seen)?;
        let planned_s = pick.planned_s() as f64;
        if idle {
            let step = self.world.steps;
            self.planned_now.retain(|p| p.step == step);
            self.planned_now.push(PlannedNow {
                step,
                robot: r,
                action: a,
                seen: seen.to_vec(),
                pick,
            });
        }
        Some(planned_s)
    }

    /// [`Truth::robot_planned`] without keeping the motion for a start in the same step: the
    /// same answer, and nothing changes.
    pub(crate) fn robot_plan_length(
        &self,
        r: usize,
        a: ActionId,
        seen: &[[f64; 3]],
    ) -> Option<f64> {
        self.plan_robot(r, a, seen)
            .map(|(pick, _)| pick.planned_s() as f64)
    }

    /// Robot `r`'s motion for `a` from where it stands (or where its present motion ends),
    /// and whether it is idle.
    fn plan_robot(&self, r: usize, a: ActionId, seen: &[[f64; 3]]) -> Option<(PickPlace, bool)> {
        let l = &self.setup.layout;
        let objects = as_vectors(seen);
        let busy_until = self.robots[r].as_ref().and_then(|j| j.pick.final_joints());
        let start = match busy_until {
            Some(end) => end.to_vec(),
            None => self.world.arms[r].joint_positions(&self.world.multibody_joints),
        };
        let pick = PickPlace::plan_from(
            &self.world,
            r,
            &start,
            l.object[a.0],
            &l.area[a.0],
            &objects,
        )
        .ok()?;
        Some((pick, busy_until.is_none()))
    }

    /// The plan robot `r` made of `a` this step from the same sightings, if any: planning
    /// again from the same arm pose and sightings would give the same motion.
    fn take_planned_now(&mut self, r: usize, a: ActionId, seen: &[[f64; 3]]) -> Option<PickPlace> {
        let step = self.world.steps;
        let i = self.planned_now.iter().position(|p| {
            p.step == step && p.robot == r && p.action == a && p.seen.as_slice() == seen
        })?;
        Some(self.planned_now.swap_remove(i).pick)
    }

    /// Starts robot `r` on an action planned from the objects as seen. An action it cannot
    /// even plan is refused at once, and so is one whose path would meet another arm's.
    pub(crate) fn dispatch_robot(
        &mut self,
        r: usize,
        a: ActionId,
        seen: &[[f64; 3]],
    ) -> Result<f64, Refusal> {
        let l = &self.setup.layout;
        let pick = match self.take_planned_now(r, a, seen) {
            Some(pick) => pick,
            None => PickPlace::plan(
                &self.world,
                r,
                l.object[a.0],
                &l.area[a.0],
                &as_vectors(seen),
            )
            .map_err(|_| Refusal::Unplannable)?,
        };
        let sweep = (self.robots.len() > 1).then(|| {
            let path = densify(&pick.remaining_path(&self.world));
            sweep(&self.world, r, &path)
        });
        if let Some(conflict) = sweep.as_ref().and_then(|s| self.path_conflict(r, s)) {
            return Err(conflict);
        }
        let started_in_truth = self
            .progress
            .start(&self.setup.tree, a, Agent::Robot(r))
            .is_ok();
        let planned_s = pick.planned_s() as f64;
        self.robots[r] = Some(RobotJob {
            action: a,
            pick,
            sweep,
            started_in_truth,
        });
        Ok(planned_s)
    }

    /// Robot `r`'s controller tells its executor to go on at the grasp, or to stop (the
    /// action is over: the truth books what really became of the part).
    pub(crate) fn command_robot(&mut self, r: usize, command: RobotCommand) {
        let Some(job) = self.robots[r].as_mut() else {
            return;
        };
        match command {
            RobotCommand::Proceed => job.pick.proceed(),
            RobotCommand::Stop => {
                job.pick.halt(&mut self.world);
                let Some(job) = self.robots[r].take() else {
                    return;
                };
                let object = self.setup.layout.object[job.action.0];
                let area = &self.setup.layout.area[job.action.0];
                let outcome = if self.world.rests_in(object, area) {
                    Outcome::Placed
                } else {
                    Outcome::Missed {
                        center: self.world.object_position(object).to_array(),
                    }
                };
                let report = job.pick.report(&self.world, outcome);
                self.robot_ended(r, job.action, job.started_in_truth, &report);
            }
        }
    }

    /// What each working robot's sensors read of it: its executor, its cup.
    fn robot_truths(&self) -> Vec<RobotTruth> {
        self.robots
            .iter()
            .enumerate()
            .filter_map(|(r, j)| {
                j.as_ref().map(|j| RobotTruth {
                    robot: r,
                    status: j.pick.status(),
                    sealed: j.pick.sealed(),
                })
            })
            .collect()
    }

    /// Whether robot `r`'s planned motion would pass too close to another arm's: what that
    /// arm has still to do, or where it stands. The robots know their own plans and joints;
    /// the check steps nothing and does not depend on timing (see `tandem_sim::clearance`).
    fn path_conflict(&self, r: usize, mine: &Sweep) -> Option<Refusal> {
        #[cfg(test)]
        if self.unchecked_paths {
            return None;
        }
        (0..self.robots.len()).filter(|&i| i != r).find_map(|i| {
            let (theirs, idle) = self.claim(i);
            let c = keeps_clear(mine, &theirs, ARM_CLEARANCE_M).err()?;
            Some(Refusal::PathConflict {
                by: i,
                idle,
                clearance_m: c as f64,
            })
        })
    }

    /// The space arm `i` claims: the rest of its path (from the segment it is on), or where
    /// it stands if idle.
    fn claim(&self, i: usize) -> (Sweep, bool) {
        match &self.robots[i] {
            Some(RobotJob {
                pick,
                sweep: Some(s),
                ..
            }) => (s.from_piece(pick.segment()), false),
            _ => {
                let here = tandem_sim::clearance::PathPoint {
                    q: self.world.arms[i].joint_positions(&self.world.multibody_joints),
                    carrying: self.world.held_by_robot[i],
                };
                (sweep(&self.world, i, &[(0, here)]), true)
            }
        }
    }

    /// What robot `r` knows of itself, for its safety monitor: its geometry from its
    /// encoders, its plan, and the part its controller believes the cup holds (`carrying`,
    /// an object index: its shape rides on the cup; its mass is the scene's).
    pub(crate) fn robot_self(&self, r: usize, carrying: Option<usize>) -> RobotView<'_> {
        let payload_kg = carrying
            .and_then(|o| self.setup.scene.spec.objects.get(o))
            .map_or(0.0, |o| o.mass);
        RobotView {
            world: &self.world,
            arm: r,
            pick: self.robots[r].as_ref().map(|j| &j.pick),
            carried: carrying.filter(|o| *o < self.world.objects.len()),
            payload_kg,
        }
    }

    /// Every action not done, and why.
    pub(crate) fn unfinished(&self) -> Vec<Unfinished> {
        let tree = &self.setup.tree;
        self.undone()
            .map(|a| Unfinished {
                action: tree.action(a).name.clone(),
                why: self.why_undone(a),
            })
            .collect()
    }

    fn undone(&self) -> impl Iterator<Item = ActionId> + '_ {
        self.setup
            .tree
            .ids()
            .filter(|a| !matches!(self.progress.state(*a), ActionState::Done(_)))
    }

    fn why_undone(&self, a: ActionId) -> Stall {
        if self.fell_off(self.setup.layout.object[a.0]) {
            Stall::PartLost
        } else if self.robots.iter().flatten().any(|j| j.action == a) {
            Stall::RobotAtWork
        } else if self.hand.as_ref().is_some_and(|h| h.action == a) {
            Stall::HumanAtWork
        } else if !self.progress.is_enabled(&self.setup.tree, a) {
            Stall::Waiting
        } else {
            Stall::Open
        }
    }

    /// Whether nothing left can be done: a part fell off the table, and every action not
    /// done has lost its part or waits (the episode ends now; the clock would only run out).
    pub(crate) fn stuck(&self) -> bool {
        let lost = |a: &ActionId| self.fell_off(self.setup.layout.object[a.0]);
        self.undone().any(|a| lost(&a))
            && self
                .undone()
                .all(|a| matches!(self.why_undone(a), Stall::PartLost | Stall::Waiting))
    }

    /// Whether object `i` fell off the table (out of everyone's reach).
    fn fell_off(&self, i: usize) -> bool {
        self.world.object_position(i).z < FELL_OFF_Z
    }

    /// The safety tally so far.
    pub(crate) fn safety_tally(&self) -> &SafetyTally {
        &self.tally
    }

    /// The worker picks its next action if its hand is free.
    pub(crate) fn worker_chooses(&mut self, plan: &PlanView) {
        let choice = self.worker_choice(plan);
        self.worker_acts(choice);
    }

    /// What the worker makes of `plan` now (the plan plays no other part in the truth).
    pub(crate) fn worker_choice(&self, plan: &PlanView) -> WorkerChoice {
        if self.hand.is_some() {
            return WorkerChoice::Busy;
        }
        let tree = &self.setup.tree;
        let robot_targets: Vec<ActionId> = self.robots.iter().flatten().map(|j| j.action).collect();
        let possible: Vec<ActionId> = self
            .progress
            .enabled(tree)
            .into_iter()
            .filter(|a| tree.action(*a).capability.human && !robot_targets.contains(a))
            // A part that fell off the table is out of reach: the worker goes on with the
            // others (choosing it again every step froze the hand where it was).
            .filter(|a| !self.fell_off(self.setup.layout.object[a.0]))
            .collect();
        // The first action the plan gives the person, in the plan's order, that is possible.
        let choice = plan
            .assignment
            .iter()
            .filter(|(_, who)| *who == Agent::Human)
            .map(|(a, _)| a)
            .find(|a| possible.contains(a))
            .or_else(|| possible.iter().find(|a| !tree.action(**a).capability.robot))
            .or_else(|| possible.iter().find(|a| !plan.gives_robot(**a)))
            .copied();
        choice.map_or(WorkerChoice::Rest, WorkerChoice::Start)
    }

    /// The worker does what it chose.
    fn worker_acts(&mut self, choice: WorkerChoice) {
        let choice = match choice {
            WorkerChoice::Busy => return,
            WorkerChoice::Rest => None,
            WorkerChoice::Start(a) => Some(a),
        };
        #[cfg(test)]
        let choice = self.force_choice.take().or(choice);
        let Some(a) = choice else {
            self.go_to_rest();
            return;
        };
        let tree = &self.setup.tree;
        if self.progress.start(tree, a, Agent::Human).is_err() {
            return;
        }
        self.returning = None;
        let l = &self.setup.layout;
        let object = l.object[a.0];
        let hand = self.world.hand_position();
        let o = self.world.object_position(object);
        let half = self.world.objects[object].half_extents.z;
        let radius = self.world.hand.radius;
        let geometry = ActionGeometry {
            start: [hand.x as f64, hand.y as f64],
            object: [o.x as f64, o.y as f64],
            area: l.area_center(a),
        };
        let perf = self.worker.perform(&geometry, self.world.time);
        let c = geometry.area.map(|v| v as f32);
        let support = self.world.support_at(object, c[0], c[1], f32::INFINITY);
        self.hand = Some(HandJob {
            action: a,
            object,
            // At hover height already, but for rounding (the withdraw ends there): keep it
            // exactly, so that an ordinary reach is not touched.
            start_z: if (hand.z - self.hover_z).abs() < 1e-3 {
                self.hover_z
            } else {
                hand.z
            },
            on_top_z: o.z + half + radius,
            place_z: support + 2.0 * half + radius + 0.002,
            perf,
            grasped: false,
            released: false,
        });
    }

    /// One physics step: the hand moves, takes and lets go; each robot works at its safety
    /// monitor's speed override (`safety`, by arm); the world steps once. Returns what the
    /// tally needs and the step's safety sample.
    pub(crate) fn step(&mut self, safety: &[SafetyDecision]) -> (Happened, SafetySample) {
        let mut happened = Happened::default();
        self.move_hand(&mut happened);
        for (r, slot) in self.robots.iter_mut().enumerate() {
            let Some(job) = slot else {
                // Idle: once still, its links sleep (rapier skips them) until its next job.
                self.world.rest_arm(r);
                continue;
            };
            job.pick.set_speed_override(safety[r].speed_override as f32);
            if safety[r].speed_override <= 0.0 {
                // Stopped by its monitor: once still (and holding nothing), it rests as an
                // idle arm does.
                self.world.rest_arm(r);
            }
            // A drive fault shows in the executor's status; its controller stops it.
            let _ = job.pick.before_step(&mut self.world);
        }
        self.world.step();
        for job in self.robots.iter_mut().flatten() {
            let _ = job.pick.after_step(&mut self.world);
        }
        let sample = self.safety_sample(safety);
        self.hand_finishes(&mut happened);
        (happened, sample)
    }

    /// Measures the step for the safety tally (arm by arm) and the trace (the nearest
    /// arm's decision, the fastest arm's speed): every body region's true separation from
    /// every arm, and the contacts' dynamics.
    fn safety_sample(&mut self, decisions: &[SafetyDecision]) -> SafetySample {
        self.body_before = self.body;
        let spec = &self.setup.scene.spec;
        let hand = self.world.hand_position();
        let wanted = spec.body.wanted_lean(self.shoulder, hand);
        self.lean = spec.body.lean_toward(self.lean, wanted, self.world.dt);
        let mut body = spec.body.pose(self.shoulder, self.lean, hand);
        body.elbow = spec
            .body
            .follow_elbow(self.body_before.elbow, body.elbow, self.world.dt);
        self.body = body;
        let capsules = self.body.capsules(&spec.body, self.world.hand.radius);
        let h = self.world.hand_position();
        let mut sample = SafetySample {
            t: self.world.time,
            hand: [h.x as f64, h.y as f64, h.z as f64],
            robot_speed_mps: 0.0,
            separation_m: f64::INFINITY,
            nearest_region: Region::Hand,
            protective_distance_m: 0.0,
            decision: decisions[0],
            contact_n: None,
            body: self.body,
        };
        let dt = self.world.dt as f64;
        for (r, decision) in decisions.iter().enumerate() {
            // An idle arm holds still: its speed is only measured while it works.
            let speed = if self.robots[r].is_some() {
                self.world.robot_speed(r) as f64
            } else {
                0.0
            };
            let mut separations = [f64::INFINITY; 5];
            let mut force: f64 = 0.0;
            let parts = self.body_parts(&capsules);
            // Exact where it matters (near, or near the region's S_p); beyond, the capsules'
            // lower bound.
            let present: Vec<(usize, Region, BodyPart)> = parts
                .iter()
                .enumerate()
                .filter_map(|(slot, p)| p.map(|(region, part)| (slot, region, part)))
                .collect();
            let enough: Vec<f32> = present
                .iter()
                .map(|(_, region, _)| {
                    (decision.protective_m[region.index()] + EXACT_WITHIN_M) as f32
                })
                .collect();
            let shapes: Vec<BodyPart> = present.iter().map(|p| p.2).collect();
            let distances = self.world.body_clearances_within(r, &shapes, &enough);
            for slot in 0..SLOTS {
                let at = present.iter().position(|p| p.0 == slot);
                let (region, touching) = match at {
                    Some(j) => {
                        let (_, region, part) = present[j];
                        let d = distances[j] as f64;
                        let i = region.index();
                        separations[i] = separations[i].min(d);
                        let touching = (d <= 0.0)
                            .then(|| self.touching(r, region, part, speed))
                            .flatten();
                        (region, touching)
                    }
                    None => (Region::Hand, None),
                };
                let (f, ended) = self.slots[r][slot].step(region, touching.as_ref(), dt);
                force = force.max(f);
                if let Some(e) = ended {
                    self.tally.book_contact(&e);
                }
            }
            self.sensed[r] = force > self.setup.safety.contact_detection_n;
            self.tally.book_step(r, dt, &separations, speed, decision);
            sample.robot_speed_mps = sample.robot_speed_mps.max(speed);
            for region in Region::ALL {
                let d = separations[region.index()];
                if d < sample.separation_m {
                    sample.separation_m = d;
                    sample.nearest_region = region;
                    sample.protective_distance_m = decision.protective_m[region.index()];
                    sample.decision = *decision;
                }
            }
            if force > 0.0 {
                sample.contact_n = Some(sample.contact_n.map_or(force, |g: f64| g.max(force)));
            }
        }
        sample
    }

    /// The body's parts for contact slots: the five regions, then the part the hand carries
    /// (a part of the hand, as far as safety is concerned).
    fn body_parts<'c>(
        &self,
        capsules: &'c [(Region, Capsule); 5],
    ) -> [Option<(Region, BodyPart<'c>)>; SLOTS] {
        let held = self.world.hand.holding.map(|(i, _)| {
            (
                Region::Hand,
                BodyPart::Collider(self.world.objects[i].collider),
            )
        });
        let c = |i: usize| Some((capsules[i].0, BodyPart::Region(&capsules[i].1)));
        [c(0), c(1), c(2), c(3), c(4), held]
    }

    /// How a body part touches arm `r`: where, how fast each side moves, and whether the part
    /// is caught against the table (low over it, the arm pressing down).
    fn touching(
        &self,
        r: usize,
        region: Region,
        part: BodyPart,
        arm_speed: f64,
    ) -> Option<Touching> {
        let touch = self.world.body_touch(r, part)?;
        let dt = self.world.dt;
        let (now, before) = (self.body.to_array(), self.body_before.to_array());
        let velocity = |i: usize| (now[i] - before[i]) / dt;
        // The region's velocity: its keypoints', blended along the capsule to the contact.
        let ends = match region {
            Region::Hand => (0, 0),
            Region::LowerArm => (1, 0),
            Region::UpperArm => (2, 1),
            Region::Chest => (5, 3),
            Region::Head => (4, 4),
        };
        let (a, b) = (now[ends.0], now[ends.1]);
        let along = if (b - a).length() > 1e-6 {
            ((touch.point - a).dot(b - a) / (b - a).length_squared()).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let body_velocity = velocity(ends.0) * (1.0 - along) + velocity(ends.1) * along;
        // Clamped: pressed down, where the region lies on (or just over) the table.
        let low = match part {
            BodyPart::Region(c) => {
                let near = Capsule {
                    a: c.nearest_axis_point(touch.point),
                    b: c.nearest_axis_point(touch.point),
                    radius: c.radius,
                };
                crate::monitor::may_be_clamped(&self.setup.scene.spec.body, &near, CLAMP_SUPPORT_M)
            }
            BodyPart::Collider(_) => false,
        };
        let clamped = low && touch.normal.z < -0.5;
        let payload = self.world.held_by_robot[r]
            .and_then(|i| self.setup.scene.spec.objects.get(i))
            .map_or(0.0, |o| o.mass);
        Some(Touching {
            touch,
            body_velocity,
            clamped,
            arm_speed_mps: arm_speed,
            robot_kg: robot_effective_mass(self.setup.arms[r].moving_mass_kg, payload),
        })
    }

    fn robot_ended(&mut self, r: usize, a: ActionId, started: bool, report: &Report) {
        let tree = &self.setup.tree;
        if matches!(self.progress.state(a), ActionState::Done(_)) {
            // The human had already done it: the robot moved a finished part again, which
            // adds no action.
            return;
        }
        if report.outcome == Outcome::Placed {
            // The worker was still on its way to this object: it sees the robot took it.
            if self.progress.state(a) == ActionState::InProgress(Agent::Human) {
                let _ = self.progress.abandon(tree, a);
                self.hand = None;
            }
            if !started {
                let _ = self.progress.start(tree, a, Agent::Robot(r));
            }
            let _ = self.progress.finish(tree, a);
            self.records.push(ActionRecord {
                name: tree.action(a).name.clone(),
                agent: Agent::Robot(r),
                start_s: self.world.time - report.duration_s,
                end_s: self.world.time,
                estimated_s: None,
                half_width_s: None,
                planned_s: Some(report.planned_s),
                tracking_error_rad: Some(report.tracking_error as f64),
            });
        } else if started {
            let _ = self.progress.abandon(tree, a);
        }
    }

    /// With nothing to do, the hand starts back to its rest (once, if it is away from it).
    fn go_to_rest(&mut self) {
        let rest = self.rest();
        let from = self.world.hand_position();
        let distance = (rest - from).length() as f64;
        if self.returning.is_none() && distance > 0.01 {
            self.returning = Some(Return {
                from,
                start_s: self.world.time,
                duration_s: (distance / RETURN_SPEED_MPS).max(RETURN_MIN_S),
            });
        }
    }

    fn rest(&self) -> Vector3 {
        let r = self.setup.scene.spec.hand.start;
        Vector3::new(r[0] as f32, r[1] as f32, r[2] as f32)
    }

    /// The hand follows the worker's path, at the height its phase needs (or returns to rest).
    fn move_hand(&mut self, happened: &mut Happened) {
        let t = self.world.time;
        let Some(job) = self.hand.as_mut() else {
            if let Some(r) = &self.returning {
                let s = smoothstep((t - r.start_s) / r.duration_s) as f32;
                let at = r.from + (self.rest() - r.from) * s;
                self.world.move_hand(at);
            }
            return;
        };
        let p = &job.perf;
        let (xy, _) = p.path.state(t);
        let ramp = |from: f64, to: f64| smoothstep((t - from) / (to - from).max(1e-9)) as f32;
        let carry_z = job.on_top_z.max(job.place_z) + CARRY_CLEARANCE_M;
        let z = if t < p.arrive_s {
            // Up to hover height over the first part of the reach (a step would be a hand
            // moving at metres per second).
            let start = p.path.start_s();
            let lifted = start + LIFT_SHARE * (p.arrive_s - start);
            job.start_z + (self.hover_z - job.start_z) * ramp(start, lifted)
        } else if !job.grasped {
            let down = p.arrive_s + 0.8 * (p.grasp_s - p.arrive_s);
            self.hover_z + (job.on_top_z - self.hover_z) * ramp(p.arrive_s, down)
        } else if !job.released {
            let set_down = p.release_s - SET_DOWN_S.min(0.5 * (p.release_s - p.carry_s));
            let up = job.on_top_z + (carry_z - job.on_top_z) * ramp(p.grasp_s, p.carry_s);
            up + (job.place_z - carry_z) * ramp(set_down, p.release_s)
        } else {
            job.place_z + (self.hover_z - job.place_z) * ramp(p.release_s, p.end_s + WITHDRAW_S)
        };
        #[cfg(test)]
        let xy = [xy[0] + self.hand_offset_x as f64, xy[1]];
        self.world
            .move_hand(Vector3::new(xy[0] as f32, xy[1] as f32, z));
        if !job.grasped && t >= p.grasp_s {
            match self.world.hand_grasp(job.object) {
                Ok(()) => job.grasped = true,
                Err(_) => {
                    // The object is gone or held: the worker gives this action up.
                    let a = job.action;
                    self.hand = None;
                    let _ = self.progress.abandon(&self.setup.tree, a);
                    happened.human_conflict = true;
                    return;
                }
            }
        }
        if job.grasped && !job.released && t >= p.release_s {
            self.world.hand_release();
            job.released = true;
        }
    }

    /// After letting go and withdrawing: done if the object rests in its area.
    fn hand_finishes(&mut self, happened: &mut Happened) {
        let t = self.world.time;
        let Some(job) = &self.hand else { return };
        if !(job.released && t >= job.perf.end_s + WITHDRAW_S) {
            return;
        }
        let (a, start_s) = (job.action, job.perf.path.start_s());
        let placed = self
            .world
            .rests_in(job.object, &self.setup.layout.area[a.0]);
        // Still settling: give it a moment.
        let settling = self.world.object_speed(job.object) > tandem_sim::world::REST_SPEED;
        if !placed && settling && t < job.perf.end_s + WITHDRAW_S + SETTLE_WAIT_S {
            return;
        }
        self.hand = None;
        let tree = &self.setup.tree;
        self.intervals.push(HumanInterval {
            action: a,
            start_s,
            end_s: t,
        });
        if placed {
            let _ = self.progress.finish(tree, a);
            self.records.push(ActionRecord {
                name: tree.action(a).name.clone(),
                agent: Agent::Human,
                start_s,
                end_s: t,
                estimated_s: None,
                half_width_s: None,
                planned_s: None,
                tracking_error_rad: None,
            });
        } else {
            let _ = self.progress.abandon(tree, a);
            happened.human_failed = true;
        }
    }

    /// The sensors' view of the world after the step.
    pub(crate) fn perceive(&mut self) -> Percepts {
        let robots = self.robot_truths();
        self.sensors
            .sense(&self.world, &self.body, &robots, self.sensed.clone())
    }

    /// Books the contacts still under way at the end of the episode.
    pub(crate) fn close_contacts(&mut self) {
        for slots in &mut self.slots {
            for (i, slot) in slots.iter_mut().enumerate() {
                let region = Region::ALL.get(i).copied().unwrap_or(Region::Hand);
                if let Some(e) = slot.close(region) {
                    self.tally.book_contact(&e);
                }
            }
        }
    }

    /// What really happened: who did what when, and the human's actions as performed.
    pub(crate) fn into_history(self) -> (World, Vec<ActionRecord>, Vec<HumanInterval>) {
        (self.world, self.records, self.intervals)
    }
}

/// Fault injection and hidden-state changes for the tests of the loop.
#[cfg(test)]
impl Truth<'_> {
    /// The body as it is now (the tests check the speeds the safety layer assumes).
    pub(crate) fn body(&self) -> tandem_sim::body::Keypoints {
        self.body
    }

    /// If object `object` is asleep (at rest, the physics leaves it be), it weighs `factor`
    /// times what it did from now on, and stays asleep: no sensor sees the mass until
    /// something moves it. Whether it was.
    pub(crate) fn scale_mass_if_asleep(&mut self, object: usize, factor: f32) -> bool {
        let body = &mut self.world.bodies[self.world.objects[object].body];
        if !body.is_sleeping() {
            return false;
        }
        body.set_additional_mass(body.mass() * (factor - 1.0), false);
        true
    }

    /// Object `object` falls off the table: it is put 1 m below it.
    pub(crate) fn drop_off_the_table(&mut self, object: usize) {
        let body = &mut self.world.bodies[self.world.objects[object].body];
        let mut p = *body.position();
        p.translation.z = -1.0;
        body.set_position(p, true);
    }

    /// The vacuum sensors read `kpa` from now on, whatever the cups hold.
    pub(crate) fn break_vacuum_sensor(&mut self, kpa: f64) {
        self.sensors.vacuum_stuck_kpa = Some(kpa);
    }

    /// The camera sees object `object` `offset` off from now on (the truth is unchanged).
    pub(crate) fn bias_camera(&mut self, object: usize, offset: [f64; 3]) {
        self.sensors.camera_bias = Some((object, offset));
    }

    /// Shifts the hand by `dx` along x from now on (the sensors do see this).
    pub(crate) fn shift_hand(&mut self, dx: f32) {
        self.hand_offset_x = dx;
    }

    /// The robot's gripper lets go of what it carries; true if it held something.
    pub(crate) fn drop_robot_grasp(&mut self) -> bool {
        for job in self.robots.iter_mut().flatten() {
            if job.pick.holding() {
                job.pick.drop_object(&mut self.world);
                return true;
            }
        }
        false
    }
}

fn as_vectors(seen: &[[f64; 3]]) -> Vec<Vector3> {
    seen.iter()
        .map(|p| Vector3::new(p[0] as f32, p[1] as f32, p[2] as f32))
        .collect()
}

/// A robot's knowledge of itself: its geometry, its plan, what it holds.
pub(crate) struct RobotView<'a> {
    world: &'a World,
    arm: usize,
    pick: Option<&'a PickPlace>,
    /// The object its controller believes the cup holds (while it does, the part moves with
    /// the cup).
    carried: Option<usize>,
    payload_kg: f64,
}

impl RobotView<'_> {
    fn carried_collider(&self) -> Option<tandem_sim::world::ColliderHandle> {
        self.carried.map(|o| self.world.objects[o].collider)
    }
}

impl RobotSelf for RobotView<'_> {
    fn busy(&self) -> bool {
        self.pick.is_some()
    }

    fn clearances(&self, regions: &[Capsule], enough: f64) -> Vec<f64> {
        let parts: Vec<BodyPart> = regions.iter().map(BodyPart::Region).collect();
        let enough = vec![enough as f32; parts.len()];
        self.world
            .body_clearances_carrying(self.arm, self.carried_collider(), &parts, &enough)
            .into_iter()
            .map(f64::from)
            .collect()
    }

    fn full_speed_motions(&self) -> Vec<SphereMotion> {
        let Some(pick) = self.pick.filter(|p| p.moving()) else {
            return Vec::new();
        };
        let w = self.world;
        // The present segment and the next: a corner may turn the arm toward the person
        // faster than the override can fall, so the monitor looks at both from here.
        let arm = &w.arms[self.arm];
        let motions = |qdot: &[f32]| {
            arm.predicted_sphere_motions(
                &w.bodies,
                &w.multibody_joints,
                &w.colliders,
                qdot,
                self.carried_collider(),
            )
        };
        let mut all = motions(&pick.segment_peak_velocity());
        if let Some(next) = pick.next_segment_peak_velocity() {
            all.extend(motions(&next));
        }
        all
    }

    fn measured_motions(&self) -> Vec<SphereMotion> {
        let w = self.world;
        w.arms[self.arm].measured_sphere_motions(&w.bodies, &w.colliders, self.carried_collider())
    }

    fn payload_kg(&self) -> f64 {
        self.payload_kg
    }
}

fn smoothstep(x: f64) -> f64 {
    let x = x.clamp(0.0, 1.0);
    x * x * (3.0 - 2.0 * x)
}
