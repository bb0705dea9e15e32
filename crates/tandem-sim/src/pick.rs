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
//! The robot watches its target until it has it: if the object leaves the pose the motion was
//! planned for, or the hand holds it, the robot stops where it is and reports a conflict
//! (someone else is doing this action).

use rapier3d::prelude::*;

use crate::arm::Unreachable;
use crate::scene::AreaSpec;
use crate::trajectory::Segment;
use crate::world::{World, REST_SPEED};

/// Height of the approach and retreat above the grasp and place points, metres.
pub const APPROACH: f32 = 0.10;
/// How far the tool may be from the object's top face to take it, metres.
pub const GRASP_TOLERANCE: f32 = 0.01;
/// Gap between the object and the table when it is let go, metres.
const DROP: f32 = 0.003;
/// Longest wait for the object to settle after release, seconds.
const SETTLE_LIMIT: f32 = 1.0;
/// Slack on top of the planned motion before an action is declared stuck, seconds.
const SLACK: f32 = 3.0;

/// How a pick-and-place ended.
#[derive(Debug, Clone, PartialEq)]
pub enum Outcome {
    /// The object rests inside its area.
    Placed,
    /// The motion ran, but the object did not come to rest inside its area.
    Missed { center: [f32; 3] },
    /// The target left the pose the motion was planned for, or the hand holds it: the robot
    /// stopped before taking it.
    Conflict { moved_m: f32, held_by_hand: bool },
    /// A waypoint the arm cannot reach (which one, and how close IK got).
    Unreachable {
        waypoint: &'static str,
        error: Unreachable,
    },
    /// The tool was too far from the object to take it.
    GraspFailed { distance: f32 },
    /// The motion did not finish in the time it was planned for plus slack.
    TimedOut,
}

/// The result of one action: what happened and how long it took in simulated time.
#[derive(Debug, Clone, PartialEq)]
pub struct Report {
    pub outcome: Outcome,
    pub duration_s: f64,
}

impl Report {
    pub fn placed(&self) -> bool {
        self.outcome == Outcome::Placed
    }
}

/// What happens at the end of a segment.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Then {
    Continue,
    Grasp,
    Release,
}

/// A pick-and-place in progress.
#[derive(Debug, Clone)]
pub struct PickPlace {
    object: usize,
    area: AreaSpec,
    /// Where the object was when the motion was planned.
    pick_at: Vector,
    segments: Vec<(Segment, Then)>,
    current: usize,
    clock: f32,
    started: f64,
    settling: Option<f32>,
    held: Option<ImpulseJointHandle>,
    deadline: f64,
    position: Vec<f32>,
    velocity: Vec<f32>,
}

impl PickPlace {
    /// Plans the motion from the arm's present state. An unreachable waypoint is reported
    /// before anything moves.
    pub fn plan(world: &World, object: usize, area: &AreaSpec) -> Result<PickPlace, Report> {
        let arm = &world.arm;
        let o = world.object_position(object);
        let h = world.objects[object].half_extents.z;
        let top = o + Vector::Z * h;
        // What the object will rest on: the table, or the tops of objects already in the area
        // (the hood goes over the parts).
        let (cx, cy) = (area.center[0] as f32, area.center[1] as f32);
        let support = world.support_at(object, cx, cy, f32::INFINITY);
        let place = Vector::new(cx, cy, support + 2.0 * h + DROP);
        let up = Vector::Z * APPROACH;
        let targets: [(&'static str, Vector); 4] = [
            ("pre-grasp", top + up),
            ("grasp", top),
            ("pre-place", place + up),
            ("place", place),
        ];
        let start = arm.joint_positions(&world.multibody_joints);
        let mut q = Vec::with_capacity(4);
        let mut seed = start.clone();
        for (name, target) in targets {
            let solution = arm
                .solve_ik(&world.bodies, &world.multibody_joints, target, &seed)
                .map_err(|error| Report {
                    outcome: Outcome::Unreachable {
                        waypoint: name,
                        error,
                    },
                    duration_s: 0.0,
                })?;
            seed = solution.clone();
            q.push(solution);
        }
        let (v, a) = arm.limits();
        let seg = |from: &[f32], to: &[f32]| Segment::fastest(from, to, &v, &a);
        let segments = vec![
            (seg(&start, &q[0]), Then::Continue),
            (seg(&q[0], &q[1]), Then::Grasp),
            (seg(&q[1], &q[0]), Then::Continue),
            (seg(&q[0], &q[2]), Then::Continue),
            (seg(&q[2], &q[3]), Then::Release),
            (seg(&q[3], &q[2]), Then::Continue),
        ];
        let planned: f32 = segments.iter().map(|s| s.0.duration).sum();
        Ok(PickPlace {
            object,
            area: area.clone(),
            pick_at: o,
            segments,
            current: 0,
            clock: 0.0,
            started: world.time,
            settling: None,
            held: None,
            deadline: world.time + (planned + SETTLE_LIMIT + SLACK) as f64,
            position: Vec::new(),
            velocity: Vec::new(),
        })
    }

    /// The gripper lets go now, wherever the arm is (a grasp that did not hold).
    pub fn drop_object(&mut self, world: &mut World) {
        if let Some(j) = self.held.take() {
            world.impulse_joints.remove(j, true);
            world.held_by_robot = None;
            world.bodies[world.objects[self.object].body].wake_up(true);
        }
    }

    /// Whether the gripper holds the object.
    pub fn holding(&self) -> bool {
        self.held.is_some()
    }

    /// The planned motion's length (without the settling at the end), seconds.
    pub fn planned_s(&self) -> f32 {
        self.segments.iter().map(|s| s.0.duration).sum()
    }

    /// Advances the action by one physics step (and steps the world). Returns the report
    /// when the action has ended.
    pub fn step(&mut self, world: &mut World) -> Option<Report> {
        let report = |world: &World, outcome| {
            Some(Report {
                outcome,
                duration_s: world.time - self.started,
            })
        };
        if world.time > self.deadline {
            if let Some(j) = self.held.take() {
                world.impulse_joints.remove(j, true);
                world.held_by_robot = None;
            }
            return report(world, Outcome::TimedOut);
        }
        if self.held.is_none() && self.current <= 1 {
            let moved_m = (world.object_position(self.object) - self.pick_at).length();
            let held_by_hand = world.hand.holding.map(|h| h.0) == Some(self.object);
            if moved_m > GRASP_TOLERANCE || held_by_hand {
                world.arm.hold(&mut world.multibody_joints);
                world.step();
                return report(
                    world,
                    Outcome::Conflict {
                        moved_m,
                        held_by_hand,
                    },
                );
            }
        }
        if let Some((segment, then)) = self.segments.get(self.current) {
            segment.sample(self.clock, &mut self.position, &mut self.velocity);
            world
                .arm
                .set_targets(&mut world.multibody_joints, &self.position, &self.velocity);
            world.step();
            self.clock += world.dt;
            // A segment is over when its time is up and the arm has caught up with its end.
            let tool = world.arm.tool_pose(&world.bodies).translation;
            if self.clock >= segment.duration {
                let reached = world.arm.joint_positions(&world.multibody_joints);
                let lag = reached
                    .iter()
                    .zip(&segment.to)
                    .map(|(a, b)| (a - b).abs())
                    .fold(0.0, f32::max);
                if lag > 2e-3 {
                    return None;
                }
                match then {
                    Then::Continue => {}
                    Then::Grasp => {
                        let o = &world.objects[self.object];
                        let top = world.object_position(self.object) + Vector::Z * o.half_extents.z;
                        let distance = (tool - top).length();
                        if distance > GRASP_TOLERANCE {
                            return report(world, Outcome::GraspFailed { distance });
                        }
                        self.held = Some(world.fix_together(world.arm.ee_body, o.body));
                        world.held_by_robot = Some(self.object);
                    }
                    Then::Release => {
                        if let Some(j) = self.held.take() {
                            world.impulse_joints.remove(j, true);
                            world.held_by_robot = None;
                            world.bodies[world.objects[self.object].body].wake_up(true);
                        }
                    }
                }
                self.current += 1;
                self.clock = 0.0;
            }
            return None;
        }
        // Motion done: hold still until the object rests, then judge.
        world.step();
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
        report(world, outcome)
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
        Report {
            outcome: Outcome::TimedOut,
            duration_s: world.time - self.started,
        }
    }
}

/// Estimated and executed duration of a pick-and-place.
#[derive(Debug, Clone, PartialEq)]
pub struct Executed {
    /// From a dry run in a copy of the world, before the real one.
    pub estimate: Report,
    pub executed: Report,
}

/// The duration the robot would take for this action from its present state: a dry run in
/// a copy of the world (measured, not assumed).
pub fn estimate(world: &World, object: usize, area: &AreaSpec) -> Report {
    let mut copy = world.clone();
    match PickPlace::plan(&copy, object, area) {
        Ok(action) => action.run(&mut copy),
        Err(report) => report,
    }
}

/// Estimates, then executes, the action in `world`.
pub fn estimate_and_execute(world: &mut World, object: usize, area: &AreaSpec) -> Executed {
    let estimate = estimate(world, object, area);
    let executed = match PickPlace::plan(world, object, area) {
        Ok(action) => action.run(world),
        Err(report) => report,
    };
    Executed { estimate, executed }
}
