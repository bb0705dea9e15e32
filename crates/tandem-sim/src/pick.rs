//! A robot pick-and-place: Cartesian waypoints → IK → joint segments within the limits →
//! tracked by the joint motors, step by step, with grasp and release in between.
//!
//! Waypoints of the tool centre point, tool pointing down: above the object (pre-grasp), on its
//! top face (grasp), back up (lift), above the area (pre-place), the object just clear of the
//! table (place; release), back up (retreat). The grasp is a fixed joint between the end
//! effector and the object, made only if the tool is within [`GRASP_TOLERANCE`] of the top
//! face; the action succeeds when the object comes to rest inside its area, on what is below
//! it ([`World::rests_in`]).
//!
//! **The executor does not judge.** It moves, makes the cup's seal when physics lets it (the
//! cup on the top face, no hand gripping the part), loses it when the load exceeds what the
//! cup holds, and lets go at the place: the outcome is for whoever watches its sensors. At the
//! grasp it waits, vacuum on, until told to go on ([`PickPlace::proceed`]) or to stop
//! ([`PickPlace::halt`]); its [`Status`] says where it is. In the co-simulation the robot's
//! controller decides from its vacuum sensor and camera; [`PickPlace::step`] and
//! [`PickPlace::run`] judge by the world's truth instead, for tools and tests
//! ([`Outcome`]).
//!
//! The motion is planned from where the robot's camera saw the objects, not from the world's
//! truth. A speed override in [0, 1] (safety monitoring sets it) scales the time law's clock:
//! the path stays, and since the velocities scale by k and the accelerations by k² (plus the
//! change of k, which the monitor bounds), the joint limits still hold. While the gripper holds
//! the part, its load m (a − g) is checked against the suction cup each step: a part the cup
//! cannot hold falls, and the action fails ([`Outcome::Dropped`]).

use rapier3d::prelude::*;

use crate::arm::{Unreachable, Why};
use crate::clearance::PathPoint;
use crate::scene::AreaSpec;
use crate::trajectory::Segment;
use crate::world::{World, REST_SPEED};

/// Height of the approach and retreat above the grasp and place points, metres.
pub const APPROACH: f32 = 0.10;
/// How far the tool may be from the object's top face to take it, metres.
pub const GRASP_TOLERANCE: f32 = 0.01;
/// How far from its planned pick pose the target must be seen to count as taken, metres: far
/// beyond a camera's few millimetres of noise, well within the 6 cm a carried part is lifted.
pub const TAKEN_DISTANCE: f32 = 0.03;
/// Gap between the object and the table when it is let go, metres.
const DROP: f32 = 0.003;
/// Longest wait for the object to settle after release, seconds.
const SETTLE_LIMIT: f32 = 1.0;
/// Slack on top of the planned motion before an action is declared stuck, seconds of the
/// motion's own clock (time spent slowed or stopped by the override does not count).
const SLACK: f32 = 3.0;
/// However the override holds it back, an action ends after this long, seconds.
const HELD_BACK_LIMIT: f64 = 60.0;
/// An arm held back this long gives its action up, seconds: one held beside a person who
/// stays (a latched contact stop, SSM's distance) reports it, so that the plan can give the
/// action to someone else. Held back: less than [`HELD_PROGRESS_S`] of its motion done in that
/// time, so an arm stopped and released many times a second (SSM's override at the edge of
/// the protective distance) is held as much as one stopped throughout.
pub const STOPPED_LIMIT: f32 = 10.0;
/// Seconds of its motion's own clock an arm must do within [`STOPPED_LIMIT`] to count as
/// moving on: 2.5 % of its speed on average.
pub const HELD_PROGRESS_S: f32 = 0.25;
/// How far the tool may sag below the lower end of the transit, metres; the samples that
/// check it, and the via-points of a Cartesian transit.
const TRANSIT_SAG: f32 = 0.02;
const TRANSIT_SAMPLES: usize = 32;
const TRANSIT_VIAS: usize = 12;

/// Whether the joint line `a` → `b` takes the tool below `floor` (z, metres).
fn dips(world: &World, arm: usize, a: &[f32], b: &[f32], floor: f32) -> bool {
    let arm = &world.arms[arm];
    (1..TRANSIT_SAMPLES).any(|i| {
        let s = i as f32 / TRANSIT_SAMPLES as f32;
        let q: Vec<f32> = a.iter().zip(b).map(|(x, y)| x + (y - x) * s).collect();
        arm.tool_position_at(&world.bodies, &world.multibody_joints, &q)
            .z
            < floor
    })
}

/// Joints along the straight line `from` → `to` at the higher end's height, each solved
/// from the last, none of the short moves between them below `floor`.
fn cartesian_transit(
    world: &World,
    arm_index: usize,
    from_q: &[f32],
    from: Vector,
    to: Vector,
    floor: f32,
) -> Result<Vec<Vec<f32>>, Report> {
    let arm = &world.arms[arm_index];
    let high = from.z.max(to.z);
    let mut vias = Vec::with_capacity(TRANSIT_VIAS);
    let mut seed = from_q.to_vec();
    for i in 1..=TRANSIT_VIAS {
        let mut p = from + (to - from) * (i as f32 / TRANSIT_VIAS as f32);
        p.z = high;
        let unreachable = |error| {
            unplanned(Outcome::Unreachable {
                waypoint: "transit",
                error,
            })
        };
        let q = arm
            .solve_ik(&world.bodies, &world.multibody_joints, p, &seed)
            .map_err(unreachable)?;
        if dips(world, arm_index, &seed, &q, floor) {
            return Err(unreachable(Unreachable {
                position_error: 0.0,
                tilt_error: 0.0,
                why: Why::DipsBelowSurface,
            }));
        }
        seed = q.clone();
        vias.push(q);
    }
    Ok(vias)
}

/// How a pick-and-place ended, as the world's truth has it (tools and tests; the
/// co-simulation's robot judges from its sensors).
#[derive(Debug, Clone, PartialEq)]
pub enum Outcome {
    /// The object rests inside its area.
    Placed,
    /// The motion ran, but the object did not come to rest inside its area.
    Missed { center: [f32; 3] },
    /// Someone else has the target: at the grasp the cup met the hand on it and could not
    /// seal. The robot stopped without taking it.
    Conflict,
    /// A waypoint the arm cannot reach (which one, and how close IK got).
    Unreachable {
        waypoint: &'static str,
        error: Unreachable,
    },
    /// The tool was too far from the object to take it.
    GraspFailed { distance: f32 },
    /// The gripper could not hold the part: its load exceeded what the cup holds, newtons.
    Dropped { load_n: f32 },
    /// A joint's gravity torque exceeded its effort limit (joint name, torque / limit), and
    /// the motion could not be followed.
    EffortLimited { joint: String, ratio: f32 },
    /// The motion did not finish in the time it was planned for plus slack.
    TimedOut,
}

impl std::fmt::Display for Outcome {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Outcome::Placed => write!(f, "placed"),
            Outcome::Missed { center } => write!(
                f,
                "not resting in its area (ended at x {:.3}, y {:.3}, z {:.3})",
                center[0], center[1], center[2]
            ),
            Outcome::Conflict => write!(f, "stopped: a hand holds the object"),
            Outcome::Unreachable { waypoint, error } => write!(f, "{waypoint} {error}"),
            Outcome::GraspFailed { distance } => {
                write!(f, "grasp failed (tool {distance:.3} m from the object)")
            }
            Outcome::Dropped { load_n } => write!(f, "dropped: a {load_n:.1} N load on the cup"),
            Outcome::EffortLimited { joint, ratio } => write!(
                f,
                "{joint} cannot carry its gravity torque ({ratio:.2} x its effort limit)"
            ),
            Outcome::TimedOut => write!(f, "timed out"),
        }
    }
}

/// The result of one action: what happened and how long it took in simulated time.
#[derive(Debug, Clone, PartialEq)]
pub struct Report {
    pub outcome: Outcome,
    pub duration_s: f64,
    /// The planned motion's length at full speed (IK and the time law), seconds.
    pub planned_s: f64,
    /// The largest joint tracking error while moving, radians (or metres).
    pub tracking_error: f32,
}

impl Report {
    pub fn placed(&self) -> bool {
        self.outcome == Outcome::Placed
    }
}

/// Which part of a pick-and-place a motion is in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Phase {
    /// To the part and down onto it.
    Approach,
    /// From the grasp to the place (the cup lets go at its end).
    Carry,
    /// Back up from the place.
    Retreat,
}

/// Where the executor is.
#[derive(Debug, Clone, PartialEq)]
pub enum Status {
    /// Moving, in this phase.
    Moving(Phase),
    /// At the grasp pose, vacuum on, waiting to go on or stop.
    AtGrasp,
    /// The motion is done: the arm holds still at its end.
    Done,
    /// Stopped where it was on its controller's word (the vacuum off).
    Halted,
    /// The drives gave up: [`Outcome::TimedOut`] or [`Outcome::EffortLimited`].
    Fault(Outcome),
}

/// What happens at the end of a segment.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Then {
    Continue,
    Grasp,
    Release,
}

/// A configuration of a planned motion at a time of its clock, with the peak joint
/// velocities of its segment and of the next (what a safety monitor looks at).
#[derive(Debug, Clone, PartialEq)]
pub struct TimedPoint {
    pub t: f32,
    pub point: PathPoint,
    pub peak_velocity: Vec<f32>,
    pub next_peak_velocity: Option<Vec<f32>>,
}

/// A pick-and-place in progress.
#[derive(Debug, Clone)]
pub struct PickPlace {
    /// Which of the world's arms does it.
    arm: usize,
    object: usize,
    area: AreaSpec,
    segments: Vec<(Segment, Then)>,
    current: usize,
    clock: f32,
    started: f64,
    held: Option<ImpulseJointHandle>,
    /// Limits on the motion's own clock and on the time since the start.
    motion_limit: f32,
    motion_clock: f32,
    /// When the motion last made [`HELD_PROGRESS_S`] of progress, and its clock then.
    progress_mark: (f64, f32),
    deadline: f64,
    position: Vec<f32>,
    velocity: Vec<f32>,
    /// The speed override for the coming steps, and the part's velocity at the last step.
    speed_override: f32,
    part_velocity: Option<Vector>,
    tracking_error: f32,
    effort_shortfall: Option<(usize, f32)>,
    /// At the grasp, waiting for the word; told to stop; a drive fault.
    at_grasp: bool,
    halted: bool,
    fault: Option<Outcome>,
    /// The load at which the cup lost the part before the place, newtons.
    lost_at_n: Option<f32>,
    /// Tools' judge: how long the part has been settling after the motion.
    settling: Option<f32>,
}

/// An action that cannot even be planned, as a report (nothing moved).
fn unplanned(outcome: Outcome) -> Report {
    Report {
        outcome,
        duration_s: 0.0,
        planned_s: 0.0,
        tracking_error: 0.0,
    }
}

impl PickPlace {
    /// Plans the motion from the arm's present state and the objects' centres as seen
    /// (`seen`, by object index). An unreachable waypoint is reported before anything moves.
    pub fn plan(
        world: &World,
        arm_index: usize,
        object: usize,
        area: &AreaSpec,
        seen: &[Vector],
    ) -> Result<PickPlace, Report> {
        let start = world.arms[arm_index].joint_positions(&world.multibody_joints);
        PickPlace::plan_from(world, arm_index, &start, object, area, seen)
    }

    /// As [`PickPlace::plan`], the motion starting from joints `start` instead (where the arm
    /// will be when it starts: home, for an arm busy now in a world of several).
    pub fn plan_from(
        world: &World,
        arm_index: usize,
        start: &[f32],
        object: usize,
        area: &AreaSpec,
        seen: &[Vector],
    ) -> Result<PickPlace, Report> {
        let arm = &world.arms[arm_index];
        let Some(&o) = seen.get(object) else {
            return Err(unplanned(Outcome::Unreachable {
                waypoint: "unseen object",
                error: Unreachable {
                    position_error: f32::INFINITY,
                    tilt_error: f32::INFINITY,
                    why: Why::NotSeen,
                },
            }));
        };
        let h = world.objects[object].half_extents.z;
        let top = o + Vector::Z * h;
        // What the object will rest on: the table, or the tops of objects already in the area
        // (the hood goes over the parts).
        let (cx, cy) = (area.center[0] as f32, area.center[1] as f32);
        let support = world.support_among(|j| seen.get(j).copied(), object, cx, cy, f32::INFINITY);
        let place = Vector::new(cx, cy, support + 2.0 * h + DROP);
        let up = Vector::Z * APPROACH;
        let targets: [(&'static str, Vector); 4] = [
            ("pre-grasp", top + up),
            ("grasp", top),
            ("pre-place", place + up),
            ("place", place),
        ];
        let mut q = Vec::with_capacity(4);
        let mut seed = start.to_vec();
        for (name, target) in targets {
            let solution = arm
                .solve_ik(&world.bodies, &world.multibody_joints, target, &seed)
                .map_err(|error| {
                    unplanned(Outcome::Unreachable {
                        waypoint: name,
                        error,
                    })
                })?;
            seed = solution.clone();
            q.push(solution);
        }
        // The transit from above the part to above the place is one line in joint space.
        // Between IK branches it can sweep the tool, and the part it carries, through the
        // table (on a generated line the part was dragged under it and fell for good) and
        // across parts already placed: where it would dip, it follows the Cartesian line at
        // the higher end's height instead, through IK via-points.
        let mut transit = vec![q[2].clone()];
        let floor = (top + up).z.min((place + up).z) - TRANSIT_SAG;
        if dips(world, arm_index, &q[0], &q[2], floor) {
            transit = cartesian_transit(world, arm_index, &q[0], top + up, place + up, floor)?;
            let pre_place = transit.last().cloned().unwrap_or_else(|| q[2].clone());
            q[3] = arm
                .solve_ik(&world.bodies, &world.multibody_joints, place, &pre_place)
                .map_err(|error| {
                    unplanned(Outcome::Unreachable {
                        waypoint: "place",
                        error,
                    })
                })?;
            q[2] = pre_place;
        }
        let (v, a) = arm.limits();
        let seg = |from: &[f32], to: &[f32]| Segment::fastest(from, to, &v, &a);
        let mut segments = vec![
            (seg(start, &q[0]), Then::Continue),
            (seg(&q[0], &q[1]), Then::Grasp),
            (seg(&q[1], &q[0]), Then::Continue),
        ];
        let mut from = q[0].clone();
        for via in &transit {
            segments.push((seg(&from, via), Then::Continue));
            from = via.clone();
        }
        segments.push((seg(&q[2], &q[3]), Then::Release));
        segments.push((seg(&q[3], &q[2]), Then::Continue));

        let planned: f32 = segments.iter().map(|s| s.0.duration).sum();
        Ok(PickPlace {
            arm: arm_index,
            object,
            area: area.clone(),
            segments,
            current: 0,
            clock: 0.0,
            started: world.time,
            held: None,
            motion_limit: planned + SETTLE_LIMIT + SLACK,
            motion_clock: 0.0,
            progress_mark: (world.time, 0.0),
            deadline: world.time + (planned + SETTLE_LIMIT + SLACK) as f64 + HELD_BACK_LIMIT,
            position: Vec::new(),
            velocity: Vec::new(),
            speed_override: 1.0,
            part_velocity: None,
            tracking_error: 0.0,
            effort_shortfall: None,
            at_grasp: false,
            halted: false,
            fault: None,
            lost_at_n: None,
            settling: None,
        })
    }

    /// Where the executor is.
    pub fn status(&self) -> Status {
        if let Some(f) = &self.fault {
            Status::Fault(f.clone())
        } else if self.halted {
            Status::Halted
        } else if self.at_grasp {
            Status::AtGrasp
        } else if self.current < self.segments.len() {
            Status::Moving(self.phase())
        } else {
            Status::Done
        }
    }

    /// At the grasp: go on (lift what the cup holds, if anything).
    pub fn proceed(&mut self) {
        if self.at_grasp {
            self.at_grasp = false;
            self.current += 1;
            self.clock = 0.0;
        }
    }

    /// Stops where the arm is and turns the vacuum off: the action is over.
    pub fn halt(&mut self, world: &mut World) {
        if !self.halted {
            self.halted = true;
            self.at_grasp = false;
            self.drop_object(world);
            world.arms[self.arm].hold(&mut world.multibody_joints);
        }
    }

    /// Whether the cup holds a seal (physics: the vacuum sensor reads it).
    pub fn sealed(&self) -> bool {
        self.held.is_some()
    }

    /// Seconds since the action started.
    pub fn elapsed_s(&self, world: &World) -> f64 {
        world.time - self.started
    }

    /// Sets the speed override in [0, 1] for the coming steps.
    pub fn set_speed_override(&mut self, k: f32) {
        self.speed_override = k.clamp(0.0, 1.0);
    }

    /// The peak joint velocities of the present segment at full speed.
    pub fn segment_peak_velocity(&self) -> Vec<f32> {
        self.segments
            .get(self.current)
            .map(|(s, _)| s.peak_velocity())
            .unwrap_or_default()
    }

    /// The peak joint velocities of the segment after the present one at full speed (none
    /// at the last).
    pub fn next_segment_peak_velocity(&self) -> Option<Vec<f32>> {
        self.segments
            .get(self.current + 1)
            .map(|(s, _)| s.peak_velocity())
    }

    /// Whether the arm is moving along a segment (not waiting, stopped, faulted or done).
    pub fn moving(&self) -> bool {
        matches!(self.status(), Status::Moving(_))
    }

    /// The phase of the segment under way: past a release, retreating; past a grasp,
    /// carrying; else approaching.
    fn phase(&self) -> Phase {
        let past = &self.segments[..self.current.min(self.segments.len())];
        if past.iter().any(|s| s.1 == Then::Release) {
            Phase::Retreat
        } else if past.iter().any(|s| s.1 == Then::Grasp) {
            Phase::Carry
        } else {
            Phase::Approach
        }
    }

    /// The gripper lets go now, wherever the arm is (a release, or a grasp that did not
    /// hold).
    pub fn drop_object(&mut self, world: &mut World) {
        if let Some(j) = self.held.take() {
            world.impulse_joints.remove(j, true);
            world.held_by_robot[self.arm] = None;
            world.bodies[world.objects[self.object].body].wake_up(true);
        }
    }

    /// The path the arm has still to follow, from its joints now through the end of every
    /// segment to come, with the part where it carries it (for [`crate::clearance`]).
    pub fn remaining_path(&self, world: &World) -> Vec<PathPoint> {
        let now = world.arms[self.arm].joint_positions(&world.multibody_joints);
        let mut path = vec![PathPoint {
            q: now,
            carrying: self.held.map(|_| self.object),
        }];
        let mut holding = false;
        for (i, (segment, then)) in self.segments.iter().enumerate() {
            if i >= self.current {
                path.push(PathPoint {
                    q: segment.to.clone(),
                    carrying: holding.then_some(self.object),
                });
            }
            match then {
                Then::Grasp => holding = true,
                Then::Release => holding = false,
                Then::Continue => {}
            }
        }
        path
    }

    /// Where the motion ends: the joints of its last segment's end.
    pub fn final_joints(&self) -> Option<&[f32]> {
        self.segments.last().map(|s| s.0.to.as_slice())
    }

    /// The segment under way (the number of segments once the motion is done).
    pub fn segment(&self) -> usize {
        self.current
    }

    /// Which of the world's arms does it.
    pub fn arm(&self) -> usize {
        self.arm
    }

    /// Whether the gripper holds the object.
    pub fn holding(&self) -> bool {
        self.held.is_some()
    }

    /// The planned motion at full speed, sampled every `step_s` of its clock or closer (each
    /// segment in equal steps), its end last. The waits at the grasp and after the place are
    /// not in it. For forecasts: nothing is stepped.
    pub fn timed_path(&self, step_s: f32) -> Vec<TimedPoint> {
        let step = step_s.max(1e-3);
        let (mut position, mut velocity) = (Vec::new(), Vec::new());
        let mut out = Vec::new();
        let (mut start, mut holding) = (0.0f32, false);
        let peaks: Vec<Vec<f32>> = self.segments.iter().map(|s| s.0.peak_velocity()).collect();
        for (i, (segment, then)) in self.segments.iter().enumerate() {
            let n = (segment.duration / step).ceil().max(1.0) as usize;
            for k in 0..n {
                let t = segment.duration * k as f32 / n as f32;
                segment.sample(t, &mut position, &mut velocity);
                out.push(TimedPoint {
                    t: start + t,
                    point: PathPoint {
                        q: position.clone(),
                        carrying: holding.then_some(self.object),
                    },
                    peak_velocity: peaks[i].clone(),
                    next_peak_velocity: peaks.get(i + 1).cloned(),
                });
            }
            start += segment.duration;
            match then {
                Then::Grasp => holding = true,
                Then::Release => holding = false,
                Then::Continue => {}
            }
        }
        if let Some(q) = self.final_joints() {
            out.push(TimedPoint {
                t: start,
                point: PathPoint {
                    q: q.to_vec(),
                    carrying: None,
                },
                peak_velocity: vec![0.0; q.len()],
                next_peak_velocity: None,
            });
        }
        out
    }

    /// The planned motion's length (without the settling at the end), seconds.
    pub fn planned_s(&self) -> f32 {
        self.segments.iter().map(|s| s.0.duration).sum()
    }

    /// Advances the action by one physics step, stepping the world, judged by the world's
    /// truth (tools and tests): for a world with one arm. Returns the report when the action
    /// has ended.
    pub fn step(&mut self, world: &mut World) -> Option<Report> {
        if let Some(r) = self.before_step(world) {
            return Some(r);
        }
        world.step();
        if let Some(r) = self.after_step(world) {
            return Some(r);
        }
        self.truth_verdict(world)
    }

    /// Sets the arm's motors for the coming step. Returns the report if the drives give up
    /// before it (the motion has run out of time).
    pub fn before_step(&mut self, world: &mut World) -> Option<Report> {
        if self.halted || self.fault.is_some() {
            return None;
        }
        // Held at override 0 and put to rest (`World::rest_arm`), the arm stays asleep: its
        // motors would only hold it where it is.
        let resting = self.speed_override <= 0.0 && world.arms[self.arm].asleep(&world.bodies);
        if !resting {
            world.wake_arm(self.arm);
        }
        if self.motion_clock - self.progress_mark.1 >= HELD_PROGRESS_S {
            self.progress_mark = (world.time, self.motion_clock);
        }
        let stopped_too_long = world.time - self.progress_mark.0 > STOPPED_LIMIT as f64;
        if self.motion_clock > self.motion_limit || world.time > self.deadline || stopped_too_long {
            self.drop_object(world);
            world.arms[self.arm].hold(&mut world.multibody_joints);
            let outcome = match self.effort_shortfall {
                Some((k, ratio)) => Outcome::EffortLimited {
                    joint: world.arms[self.arm].joints[k].name.clone(),
                    ratio,
                },
                None => Outcome::TimedOut,
            };
            self.fault = Some(outcome.clone());
            return Some(self.report(world, outcome));
        }
        if self.current < self.segments.len() && !resting && !self.at_grasp {
            self.drive(world);
        }
        None
    }

    /// Takes the step's result: the clock, the tracking, the cup's seal. Returns nothing
    /// judged (see [`PickPlace::status`]); kept for the callers' symmetry with
    /// [`PickPlace::before_step`], it never ends the action itself.
    pub fn after_step(&mut self, world: &mut World) -> Option<Report> {
        if self.halted || self.fault.is_some() || self.at_grasp {
            return None;
        }
        if self.current < self.segments.len() {
            self.follow(world);
        }
        None
    }

    /// The world's verdict on the action so far (tools and tests): at the grasp, go on if the
    /// cup sealed, else a conflict (the hand has the part) or a failed grasp; a part lost
    /// before the place, dropped; once done and settled, placed or missed.
    fn truth_verdict(&mut self, world: &mut World) -> Option<Report> {
        if let Some(load_n) = self.lost_at_n.take() {
            self.halt(world);
            return Some(self.report(world, Outcome::Dropped { load_n }));
        }
        match self.status() {
            Status::AtGrasp if self.sealed() => {
                self.proceed();
                None
            }
            Status::AtGrasp => {
                let outcome = if world.hand.holding.map(|h| h.0) == Some(self.object) {
                    Outcome::Conflict
                } else {
                    Outcome::GraspFailed {
                        distance: self.tool_to_top(world),
                    }
                };
                self.halt(world);
                Some(self.report(world, outcome))
            }
            Status::Done => {
                let waited = self.settling.get_or_insert(0.0);
                *waited += world.dt;
                if world.object_speed(self.object) > REST_SPEED && *waited < SETTLE_LIMIT {
                    return None;
                }
                let c = world.object_position(self.object);
                let outcome = if world.rests_in(self.object, &self.area) {
                    Outcome::Placed
                } else {
                    Outcome::Missed {
                        center: [c.x, c.y, c.z],
                    }
                };
                Some(self.report(world, outcome))
            }
            _ => None,
        }
    }

    /// The distance from the tool to the object's top face, m.
    fn tool_to_top(&self, world: &World) -> f32 {
        let tool = world.arms[self.arm].tool_pose(&world.bodies).translation;
        let o = &world.objects[self.object];
        let top = world.object_position(self.object) + Vector::Z * o.half_extents.z;
        (tool - top).length()
    }

    /// A report of the action so far, ending as `outcome`.
    pub fn report(&self, world: &World, outcome: Outcome) -> Report {
        Report {
            outcome,
            duration_s: world.time - self.started,
            planned_s: self.planned_s() as f64,
            tracking_error: self.tracking_error,
        }
    }

    /// Sets the motors to the present segment's sample, on the override's clock.
    fn drive(&mut self, world: &mut World) {
        let k = self.speed_override;
        self.segments[self.current]
            .0
            .sample(self.clock, &mut self.position, &mut self.velocity);
        for v in &mut self.velocity {
            *v *= k;
        }
        let dt = world.dt;
        world.arms[self.arm].track(
            &mut world.multibody_joints,
            &self.position,
            &self.velocity,
            dt,
        );
    }

    /// After a step along the present segment: the clock advances, the tracking and the grasp
    /// are checked, and a segment whose end is reached does what comes next.
    fn follow(&mut self, world: &mut World) {
        let (duration, then) = (
            self.segments[self.current].0.duration,
            self.segments[self.current].1,
        );
        let k = self.speed_override;
        self.clock += world.dt * k;
        self.motion_clock += world.dt * k;
        let reached = world.arms[self.arm].joint_positions(&world.multibody_joints);
        let lag = reached
            .iter()
            .zip(&self.position)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f32::max);
        self.tracking_error = self.tracking_error.max(lag);
        if let Some(short) = world.arms[self.arm].effort_shortfall() {
            self.effort_shortfall = Some(short);
        }
        if let Some(load_n) = self.grasp_lost(world) {
            // The part leaves the cup moving as the cup does (not with the solver's impulse
            // from whatever it struck). The arm goes on: only the vacuum sensor can tell.
            let ee = &world.bodies[world.arms[self.arm].ee_body];
            let part = world.objects[self.object].body;
            let v = ee.velocity_at_point(world.bodies[part].center_of_mass());
            let w = ee.angvel();
            self.drop_object(world);
            world.bodies[part].set_linvel(v, true);
            world.bodies[part].set_angvel(w, true);
            self.lost_at_n = Some(load_n);
        }
        // A segment is over when its time is up and the arm has caught up with its end.
        if self.clock < duration {
            return;
        }
        // Caught up: every joint within 2 mrad of the segment's end, or the tool within 1 mm
        // of where that end puts it (a redundant arm may still drift in its null space).
        let end = &self.segments[self.current].0.to;
        let end_lag = reached
            .iter()
            .zip(end)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f32::max);
        if end_lag > 2e-3 {
            let arm = &world.arms[self.arm];
            let want = arm.tool_position_at(&world.bodies, &world.multibody_joints, end);
            if (arm.tool_pose(&world.bodies).translation - want).length() > 1e-3 {
                return;
            }
        }
        match then {
            Then::Continue => {}
            Then::Grasp => {
                // The cup seals on the top face, unless a hand grips the part (it moves under
                // the cup, and fingers are in the way); then it waits for the word.
                let gripped = world.hand.holding.map(|h| h.0) == Some(self.object);
                if self.tool_to_top(world) <= GRASP_TOLERANCE && !gripped {
                    let body = world.objects[self.object].body;
                    self.held = Some(world.fix_together(world.arms[self.arm].ee_body, body));
                    world.held_by_robot[self.arm] = Some(self.object);
                    self.part_velocity = None;
                }
                self.at_grasp = true;
                return;
            }
            Then::Release => self.drop_object(world),
        }
        self.current += 1;
        self.clock = 0.0;
    }

    /// The load on the cup if it exceeds what the cup holds. The part's acceleration is the
    /// gripper's at the part's centre (the end effector's velocity there, one step apart): the
    /// rigid grasp's own solver jitter is not a load.
    fn grasp_lost(&mut self, world: &World) -> Option<f32> {
        self.held?;
        let body = &world.bodies[world.objects[self.object].body];
        let ee = &world.bodies[world.arms[self.arm].ee_body];
        let v = ee.velocity_at_point(body.center_of_mass());
        let previous = self.part_velocity.replace(v)?;
        let a = (v - previous) / world.dt;
        let (load, holds) = world.arms[self.arm].grasp_holds(body.mass(), a, world.gravity());
        (!holds).then_some(load)
    }

    /// Runs the action to its end in `world`.
    pub fn run(mut self, world: &mut World) -> Report {
        // The deadline bounds the loop; the step count is a second, independent bound.
        let limit = ((self.deadline - world.time) / world.dt as f64) as u64 + 10;
        for _ in 0..limit {
            if let Some(r) = self.step(world) {
                return r;
            }
        }
        self.report(world, Outcome::TimedOut)
    }
}

/// Estimated and executed duration of a pick-and-place.
#[derive(Debug, Clone, PartialEq)]
pub struct Executed {
    /// From a dry run in a copy of the world, before the real one.
    pub estimate: Report,
    pub executed: Report,
}

/// Every object's centre as the world has it (for callers that may use the truth: tools and
/// tests, not the co-simulation's robot).
pub fn true_positions(world: &World) -> Vec<Vector> {
    (0..world.objects.len())
        .map(|i| world.object_position(i))
        .collect()
}

/// The duration the robot would take for this action from its present state, the objects
/// where `seen` puts them: a dry run in a copy of the world (measured, not assumed).
pub fn estimate(
    world: &World,
    arm: usize,
    object: usize,
    area: &AreaSpec,
    seen: &[Vector],
) -> Report {
    let mut copy = world.clone();
    match PickPlace::plan(&copy, arm, object, area, seen) {
        Ok(action) => action.run(&mut copy),
        Err(report) => report,
    }
}

/// Estimates (a dry run), then executes, the action of arm `arm` in `world`, with the objects where they
/// are.
pub fn estimate_and_execute(
    world: &mut World,
    arm: usize,
    object: usize,
    area: &AreaSpec,
) -> Executed {
    let seen = true_positions(world);
    let estimate = estimate(world, arm, object, area, &seen);
    let executed = match PickPlace::plan(world, arm, object, area, &seen) {
        Ok(action) => action.run(world),
        Err(report) => report,
    };
    Executed { estimate, executed }
}
