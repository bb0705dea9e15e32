//! The robot's controller: it judges its own actions from its own sensors — the vacuum sensor
//! on its cup, where its executor is, and the camera's sightings of the parts and the hand —
//! and tells the executor to go on or to stop. Its verdict ([`RobotEvent`]) is what the
//! planner's side learns of the robot's work; nothing in it comes from the simulator.
//!
//! - Before the cup has the part, a sighting of the target more than [`TAKEN_DISTANCE_M`]
//!   from where the motion was planned stops the robot: a conflict (someone has it).
//! - At the grasp it waits up to [`SEAL_WAIT_S`] for the vacuum to pass [`SEAL_MADE_KPA`];
//!   if it does not, it stops: a conflict when the camera shows the hand at the part or the
//!   part moved, else no seal.
//! - Carrying, a vacuum below [`SEAL_LOST_KPA`] means the part is lost: dropped.
//! - Once the motion is done, the part is judged as the human's set-down is: seen still
//!   ([`STILL_FRAMES`] frames within [`STILL_M`]), inside its area and low, it is placed;
//!   still anywhere else, or not still within [`SETTLE_WAIT_S`], missed.

use tandem_sim::pick::Phase;
use tandem_task::ActionId;

use crate::perception::{ExecutorStatus, HandSample, RobotReading, SEALED_KPA};
use crate::setup::Setup;

/// A target seen this far from where the motion was planned is taken, m: far beyond the
/// camera's few millimetres of noise, well within the 6 cm a carried part is lifted.
pub const TAKEN_DISTANCE_M: f64 = 0.03;
/// The vacuum that counts as a seal, and as a seal lost, kPa below ambient.
pub const SEAL_MADE_KPA: f64 = 0.6 * SEALED_KPA;
pub const SEAL_LOST_KPA: f64 = 0.3 * SEALED_KPA;
/// How long the cup may take to seal, s (five of the sensor's time constants).
pub const SEAL_WAIT_S: f64 = 0.15;
/// The hand is at the part when seen this close to it in the table plane, m.
pub const HAND_AT_PART_M: f64 = 0.08;
/// A part is still when consecutive sightings agree within this, m, this many frames running.
pub const STILL_M: f64 = 0.01;
pub const STILL_FRAMES: usize = 3;
/// The longest wait for the placed part to be seen still, s.
pub const SETTLE_WAIT_S: f64 = 1.0;

/// How a robot judged its action.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum RobotOutcome {
    /// The part was seen still in its area.
    Placed,
    /// The part was seen still elsewhere, or never still.
    Missed,
    /// Someone has the part: it moved before the cup had it, or the cup found the hand on it.
    Conflict,
    /// The cup did not seal, and nobody was seen at the part.
    NoSeal,
    /// The vacuum was lost while carrying.
    Dropped,
    /// The motion ran out of time.
    TimedOut,
    /// A joint could not follow.
    EffortLimited { joint: String },
}

impl RobotOutcome {
    pub fn name(&self) -> &'static str {
        match self {
            RobotOutcome::Placed => "placed",
            RobotOutcome::Missed => "missed",
            RobotOutcome::Conflict => "conflict",
            RobotOutcome::NoSeal => "no_seal",
            RobotOutcome::Dropped => "dropped",
            RobotOutcome::TimedOut => "timed_out",
            RobotOutcome::EffortLimited { .. } => "effort_limited",
        }
    }
}

/// A robot's verdict on one of its actions.
#[derive(Debug, Clone, PartialEq)]
pub struct RobotEvent {
    pub t: f64,
    pub robot: usize,
    pub action: ActionId,
    pub outcome: RobotOutcome,
    /// From its start to the verdict, s (the controller's own clock).
    pub duration_s: f64,
    /// The motion's planned length at full speed (its own plan), s.
    pub planned_s: f64,
}

/// What the controller tells its executor.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RobotCommand {
    /// At the grasp, sealed: lift.
    Proceed,
    /// Stop where you are, vacuum off: the action is over.
    Stop,
}

/// What the controller saw this step besides its own reading.
pub(crate) struct Sight<'a> {
    pub t: f64,
    /// Every object where the camera last saw it, and whether a frame arrived this step.
    pub seen: &'a [[f64; 3]],
    pub new_frame: bool,
    pub hand: &'a HandSample,
}

/// One action under way.
#[derive(Debug, Clone)]
struct Job {
    action: ActionId,
    object: usize,
    /// Where the target was seen when the motion was planned.
    planned_at: [f64; 3],
    started_s: f64,
    planned_s: f64,
    /// The cup sealed and the executor was told to lift.
    lifted: bool,
    at_grasp_since: Option<f64>,
    done_since: Option<f64>,
    /// The target's last sighting after the motion, and how many frames it has been still.
    last: Option<[f64; 3]>,
    still: usize,
}

/// One robot's controller.
#[derive(Debug, Clone, Default)]
pub(crate) struct RobotController {
    job: Option<Job>,
}

impl RobotController {
    /// The object the cup holds, as far as the controller knows (sealed and lifted).
    pub(crate) fn carrying(&self) -> Option<usize> {
        self.job.as_ref().filter(|j| j.lifted).map(|j| j.object)
    }

    /// An action starts, its motion planned from the target seen at `planned_at`.
    pub(crate) fn start(
        &mut self,
        setup: &Setup,
        action: ActionId,
        planned_at: [f64; 3],
        t: f64,
        planned_s: f64,
    ) {
        self.job = Some(Job {
            action,
            object: setup.layout.object[action.0],
            planned_at,
            started_s: t,
            planned_s,
            lifted: false,
            at_grasp_since: None,
            done_since: None,
            last: None,
            still: 0,
        });
    }

    /// Judges one step: what to tell the executor, and the verdict if the action is over.
    pub(crate) fn judge(
        &mut self,
        setup: &Setup,
        reading: &RobotReading,
        sight: &Sight,
    ) -> (Option<RobotCommand>, Option<RobotEvent>) {
        let Some(job) = self.job.as_mut() else {
            return (None, None);
        };
        let (command, outcome) = verdict(setup, job, reading, sight);
        let Some(outcome) = outcome else {
            return (command, None);
        };
        let event = RobotEvent {
            t: sight.t,
            robot: reading.robot,
            action: job.action,
            outcome,
            duration_s: sight.t - job.started_s,
            planned_s: job.planned_s,
        };
        self.job = None;
        (Some(RobotCommand::Stop), Some(event))
    }
}

/// The rules of the module's documentation, for one step.
fn verdict(
    setup: &Setup,
    job: &mut Job,
    reading: &RobotReading,
    sight: &Sight,
) -> (Option<RobotCommand>, Option<RobotOutcome>) {
    let seen = sight
        .seen
        .get(job.object)
        .copied()
        .unwrap_or(job.planned_at);
    let moved = dist3(seen, job.planned_at) > TAKEN_DISTANCE_M;
    match &reading.status {
        ExecutorStatus::TimedOut => (None, Some(RobotOutcome::TimedOut)),
        ExecutorStatus::EffortLimited { joint } => (
            None,
            Some(RobotOutcome::EffortLimited {
                joint: joint.clone(),
            }),
        ),
        // Never read: a stop ends the job before the executor reports it halted.
        ExecutorStatus::Halted => (None, None),
        ExecutorStatus::Moving(Phase::Approach) if !job.lifted && moved => {
            (None, Some(RobotOutcome::Conflict))
        }
        ExecutorStatus::AtGrasp => {
            let since = *job.at_grasp_since.get_or_insert(sight.t);
            if reading.vacuum_kpa >= SEAL_MADE_KPA {
                job.lifted = true;
                return (Some(RobotCommand::Proceed), None);
            }
            if sight.t - since < SEAL_WAIT_S {
                return (None, None);
            }
            let h = sight.hand.position;
            let hand_there = (h[0] - seen[0]).hypot(h[1] - seen[1]) < HAND_AT_PART_M;
            let outcome = if hand_there || moved {
                RobotOutcome::Conflict
            } else {
                RobotOutcome::NoSeal
            };
            (None, Some(outcome))
        }
        ExecutorStatus::Moving(Phase::Carry)
            if job.lifted && reading.vacuum_kpa < SEAL_LOST_KPA =>
        {
            (None, Some(RobotOutcome::Dropped))
        }
        ExecutorStatus::Done => (None, placement(setup, job, sight)),
        ExecutorStatus::Moving(_) => (None, None),
    }
}

/// After the motion: the part's sightings until it is seen still, then where.
fn placement(setup: &Setup, job: &mut Job, sight: &Sight) -> Option<RobotOutcome> {
    let since = *job.done_since.get_or_insert(sight.t);
    let p = sight.seen.get(job.object).copied()?;
    if sight.new_frame {
        let steady = job.last.is_some_and(|q| dist3(p, q) < STILL_M);
        job.still = if steady { job.still + 1 } else { 0 };
        job.last = Some(p);
    }
    let still = job.still >= STILL_FRAMES;
    if !still && sight.t - since < SETTLE_WAIT_S {
        return None;
    }
    Some(if still && set_down_in_area(setup, job.action, p) {
        RobotOutcome::Placed
    } else {
        RobotOutcome::Missed
    })
}

/// Whether a part seen at `p` lies inside the area of `a`, low (no higher than resting on the
/// tallest object of the scene): the test the belief applies to the human's set-down.
pub(crate) fn set_down_in_area(setup: &Setup, a: ActionId, p: [f64; 3]) -> bool {
    let (layout, spec) = (&setup.layout, &setup.scene.spec);
    let o = layout.object[a.0];
    let inside =
        (0..2).all(|i| (p[i] - layout.area[a.0].center[i]).abs() <= layout.area_half(a)[i]);
    let tallest = spec.objects.iter().map(|x| x.size[2]).fold(0.0, f64::max);
    let low = p[2] <= tallest + spec.objects[o].size[2] / 2.0 + 0.01;
    inside && low
}

fn dist3(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

#[cfg(test)]
mod tests {
    //! The controller judges from its readings and sightings alone: these tests hand it
    //! readings, with no world anywhere.
    use super::*;

    fn setup() -> Setup {
        crate::setup::scene("desktop_assembly.toml")
    }

    struct Bench {
        setup: Setup,
        controller: RobotController,
        action: ActionId,
        /// Where the target rests; every object where the camera sees it.
        start: [f64; 3],
        seen: Vec<[f64; 3]>,
        hand: HandSample,
        t: f64,
    }

    impl Bench {
        fn new() -> Bench {
            let setup = setup();
            let action = setup.tree.find("fan").unwrap();
            let seen = setup.objects_at_start();
            let start = seen[setup.layout.object[action.0]];
            let mut controller = RobotController::default();
            controller.start(&setup, action, start, 0.0, 2.0);
            Bench {
                setup,
                controller,
                action,
                start,
                seen,
                hand: HandSample {
                    t: 0.0,
                    position: [-0.4, -0.4],
                    height: 0.2,
                },
                t: 0.0,
            }
        }

        fn object(&self) -> usize {
            self.setup.layout.object[self.action.0]
        }

        /// One step of 1/240 s with this reading; a camera frame every 8th step.
        fn step(
            &mut self,
            status: ExecutorStatus,
            vacuum_kpa: f64,
        ) -> (Option<RobotCommand>, Option<RobotEvent>) {
            self.t += 1.0 / 240.0;
            let frame = ((self.t * 240.0).round() as u64).is_multiple_of(8);
            let reading = RobotReading {
                robot: 0,
                vacuum_kpa,
                status,
            };
            let sight = Sight {
                t: self.t,
                seen: &self.seen,
                new_frame: frame,
                hand: &self.hand,
            };
            self.controller.judge(&self.setup, &reading, &sight)
        }

        /// Steps until a verdict (at most 2 s).
        fn verdict(&mut self, status: ExecutorStatus, vacuum_kpa: f64) -> Option<RobotOutcome> {
            (0..480).find_map(|_| self.step(status.clone(), vacuum_kpa).1.map(|e| e.outcome))
        }
    }

    #[test]
    fn the_cup_must_seal_and_a_hand_at_the_part_makes_it_a_conflict() {
        // Sealed: lift.
        let mut b = Bench::new();
        assert_eq!(
            b.step(ExecutorStatus::AtGrasp, SEALED_KPA).0,
            Some(RobotCommand::Proceed)
        );
        assert_eq!(b.controller.carrying(), Some(b.object()));
        // No vacuum, nobody near: no seal, after the wait and not before.
        let mut b = Bench::new();
        let first = b.step(ExecutorStatus::AtGrasp, 0.5);
        assert_eq!(first, (None, None));
        assert_eq!(
            b.verdict(ExecutorStatus::AtGrasp, 0.5),
            Some(RobotOutcome::NoSeal)
        );
        assert!(b.t >= SEAL_WAIT_S);
        // No vacuum and the camera shows the hand at the part: someone has it.
        let mut b = Bench::new();
        b.hand.position = [b.start[0] + 0.02, b.start[1]];
        assert_eq!(
            b.verdict(ExecutorStatus::AtGrasp, 0.5),
            Some(RobotOutcome::Conflict)
        );
    }

    #[test]
    fn a_target_seen_moved_before_the_grasp_is_taken() {
        let mut b = Bench::new();
        let o = b.object();
        assert_eq!(
            b.step(ExecutorStatus::Moving(Phase::Approach), 0.0),
            (None, None)
        );
        b.seen[o][0] += 2.0 * TAKEN_DISTANCE_M;
        let (_, event) = b.step(ExecutorStatus::Moving(Phase::Approach), 0.0);
        assert_eq!(event.map(|e| e.outcome), Some(RobotOutcome::Conflict));
    }

    #[test]
    fn a_vacuum_lost_while_carrying_is_a_drop_and_after_the_release_is_not() {
        let mut b = Bench::new();
        b.step(ExecutorStatus::AtGrasp, SEALED_KPA);
        assert_eq!(
            b.step(ExecutorStatus::Moving(Phase::Carry), SEALED_KPA),
            (None, None)
        );
        assert_eq!(
            b.verdict(ExecutorStatus::Moving(Phase::Retreat), 0.0),
            None,
            "let go at the place: no drop"
        );
        assert_eq!(
            b.verdict(ExecutorStatus::Moving(Phase::Carry), 0.2 * SEALED_KPA),
            Some(RobotOutcome::Dropped)
        );
    }

    #[test]
    fn a_part_seen_still_in_its_area_is_placed_and_seen_elsewhere_missed() {
        for (offset, expected) in [(0.0, RobotOutcome::Placed), (0.3, RobotOutcome::Missed)] {
            let mut b = Bench::new();
            let o = b.object();
            let area = b.setup.layout.area_center(b.action);
            b.seen[o] = [area[0] + offset, area[1], b.start[2]];
            b.step(ExecutorStatus::AtGrasp, SEALED_KPA);
            let outcome = b.verdict(ExecutorStatus::Done, 0.0);
            assert_eq!(outcome, Some(expected), "offset {offset}");
            // Judged once seen still for the frames it needs, not at the settle limit.
            assert!(b.t < SETTLE_WAIT_S, "{}", b.t);
        }
        // A part that keeps moving is missed at the settle limit.
        let mut b = Bench::new();
        let o = b.object();
        b.step(ExecutorStatus::AtGrasp, SEALED_KPA);
        let mut outcome = None;
        for _ in 0..480 {
            b.seen[o][0] += 0.005; // 1.2 m/s: 4 cm between frames
            if let (_, Some(e)) = b.step(ExecutorStatus::Done, 0.0) {
                outcome = Some(e.outcome);
                break;
            }
        }
        assert_eq!(outcome, Some(RobotOutcome::Missed));
        assert!(b.t >= SETTLE_WAIT_S);
    }
}
