//! The safety monitor: the robot's speed override from what its own sensors tell it — the
//! skeleton tracker's keypoints (late and noisy), the camera's sightings of the parts, its
//! encoders and its collision detection.
//!
//! **One rule for both modes.** For every body region i the monitor keeps the separation S_i
//! at or above a protective distance S_p,i while the arm moves. An override decided now reaches
//! the drives `command_delay_s` later, from a frame up to one interval plus the tracker's
//! latency old, so the monitor looks ahead: it takes the largest override k whose worst case at
//! the moment it lands still satisfies
//!
//! ```text
//! S_i − Z_d − v_h (τ + T_c + dt) − Σ_in flight max(k_j V_i, v_i,now) dt − k V_i dt  ≥  S_p,i(k)
//! S_p,i(k) = v_h (T_r + T_s) + k V_i T_r + S_s + C + Z_d + Z_r        (ISO/TS 15066, 5.5.4)
//! ```
//!
//! (so that the true separation, not only the one seen, stays above S_p) with τ the frame's age, T_c the command delay, T_r = 1/f + latency + T_c, V_i the fastest
//! any point of the arm moves toward region i at full speed on the present segment (the
//! directed speed of the standard), v_i,now the same measured from the encoders, and T_s, S_s
//! from the arm's stopping tests ([`tandem_sim::stopping`]). Braking keeps up with the
//! look-ahead: S_p falls at least as fast as the worst case closes.
//!
//! - **SSM** stops the arm before any region can be reached: S_s and T_s are those of a stop
//!   from k.
//! - **PFL** lets the arm reach region i at most at the speed whose contact stays under the
//!   region's limit (Annex A, less the person's tracked speed and a margin): the same rule with
//!   a stop from k down to that speed. A region that may be clamped against the table (a hand
//!   or arm anywhere over it: it can be pressed onto it before the arm stops) gets the
//!   quasi-static limit.
//!
//! The override falls no faster than the arm brakes (1/T_b per second) and rises over
//! `resume_s`. A contact sensed by the robot's collision detection is a protective stop that
//! holds (a latch) until every region is seen `release_m` away from the arm.

use std::collections::VecDeque;

use tandem_sim::body::{BodySpec, Keypoints, Region};
use tandem_sim::capsule::Capsule;
use tandem_sim::drive::SphereMotion;
use tandem_sim::stopping::StoppingModel;

use crate::perception::BodyFrame;
use crate::safety::{robot_effective_mass, ContactKind, RegionLimits, SafetyMode, SafetySpec};

/// What the robot knows of itself that safety needs: its own geometry (from its encoders),
/// its plan and its load; never the world's truth about the person.
pub trait RobotSelf {
    /// Whether an action is under way.
    fn busy(&self) -> bool;
    /// The distances from capsules to the arm and what it carries, m: each exact below
    /// `enough`, else a lower bound of at least `enough` (with `enough` 0, the capsules'
    /// lower bounds alone).
    fn clearances(&self, regions: &[Capsule], enough: f64) -> Vec<f64>;
    /// How each of its bounding spheres would move at full speed on the present segment
    /// (none when it is not moving along one).
    fn full_speed_motions(&self) -> Vec<SphereMotion>;
    /// How each of its bounding spheres moves now (from the encoders).
    fn measured_motions(&self) -> Vec<SphereMotion>;
    /// The payload the gripper holds, kg.
    fn payload_kg(&self) -> f64;
}

/// The robot's state as safety sees it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RobotState {
    Idle,
    Moving,
    Slowed,
    Stopped,
}

impl RobotState {
    pub fn name(self) -> &'static str {
        match self {
            RobotState::Idle => "idle",
            RobotState::Moving => "moving",
            RobotState::Slowed => "slowed",
            RobotState::Stopped => "stopped",
        }
    }
}

/// Why the arm is stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StopCause {
    /// SSM: a region within the protective distance of a stopped arm (category 2, resumes by
    /// itself).
    Separation,
    /// A contact sensed: category 2, latched until the person has moved away.
    Contact,
}

/// One step of the monitor's reasoning.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SafetyDecision {
    /// The override the drives apply in this step (decided `command_delay_s` ago), and the one
    /// decided now.
    pub speed_override: f64,
    pub command: f64,
    /// Per region (by [`Region::index`]): S_p at the applied override as the monitor computes
    /// it now, m (0 outside SSM and PFL, and where no region is seen).
    pub protective_m: [f64; 5],
    /// The separation the monitor measured to the nearest seen region, m.
    pub separation_m: Option<f64>,
    pub state: RobotState,
    /// A stop in force, and why.
    pub stop: Option<StopCause>,
}

/// A body region as the monitor sees it: its capsule, and how fast it was seen to move.
#[derive(Debug, Clone, Copy)]
struct SeenRegion {
    region: Region,
    capsule: Capsule,
    speed_mps: f64,
}

/// What the rule needs of a region besides its separation: the arm's directed speed toward
/// it at full speed and now, the override it may be reached at, and its v_h.
#[derive(Debug, Clone, Copy)]
struct Terms {
    v_full: f64,
    v_now: f64,
    allowed: f64,
    vh: f64,
}

/// The monitor of one arm.
#[derive(Debug, Clone)]
pub struct SafetyMonitor {
    spec: SafetySpec,
    body: BodySpec,
    hand_radius_m: f32,
    stopping: StoppingModel,
    arm_mass_kg: f64,
    /// The last override decided, and those on their way to the drives (front: applies next).
    k: f64,
    in_flight: VecDeque<f64>,
    delay_steps: usize,
    dt: f64,
    /// Recent tracker frames (capture time, keypoints), newest last.
    frames: VecDeque<BodyFrame>,
    /// The separations measured at the newest frame, and how far the arm's fastest point has
    /// moved since (the body as seen does not move between frames, so each separation less
    /// that travel bounds the present one from below).
    measured: Option<Measured>,
    latched: bool,
    was_busy: bool,
}

/// Separations measured at one frame.
#[derive(Debug, Clone)]
struct Measured {
    frame_t: f64,
    separations: Vec<f64>,
    travel_m: f64,
}

/// Frames this far apart give a region's tracked speed, s.
const SPEED_BASELINE_S: f64 = 0.1;

impl SafetyMonitor {
    /// A monitor for an arm of moving mass `arm_mass_kg` that stops as `stopping` says,
    /// stepped every `dt` seconds, watching a body of `body`'s dimensions.
    pub fn new(
        spec: SafetySpec,
        body: BodySpec,
        hand_radius_m: f64,
        stopping: StoppingModel,
        arm_mass_kg: f64,
        dt: f64,
    ) -> SafetyMonitor {
        let delay_steps = (spec.command_delay_s / dt - 1e-9).ceil().max(0.0) as usize;
        // Monitored, the arm may not move before the monitor has seen the person.
        let k = if spec.mode == SafetyMode::Off {
            1.0
        } else {
            0.0
        };
        SafetyMonitor {
            spec,
            body,
            hand_radius_m: hand_radius_m as f32,
            stopping,
            arm_mass_kg,
            k,
            in_flight: std::iter::repeat_n(k, delay_steps).collect(),
            delay_steps,
            dt,
            frames: VecDeque::new(),
            measured: None,
            latched: false,
            was_busy: false,
        }
    }

    /// A tracker frame arrived.
    pub fn observe(&mut self, frame: &BodyFrame) {
        self.frames.push_back(*frame);
        while self.frames.len() > 2 && frame.t - self.frames[1].t >= SPEED_BASELINE_S {
            self.frames.pop_front();
        }
    }

    /// The override for the coming step at time `t`: from the newest frame, the parts as the
    /// camera last saw them (`parts`: centre and half extents), the robot's knowledge of
    /// itself, and whether its collision detection senses a contact.
    pub fn decide(
        &mut self,
        t: f64,
        parts: &[([f64; 3], [f64; 3])],
        robot: &dyn RobotSelf,
        contact_sensed: bool,
        dt: f64,
    ) -> SafetyDecision {
        let busy = robot.busy();
        let seen = self.seen_regions(parts);
        let full = robot.full_speed_motions();
        let now = robot.measured_motions();
        let robot_kg = robot_effective_mass(self.arm_mass_kg, robot.payload_kg());
        let terms: Vec<Terms> = seen
            .iter()
            .map(|r| {
                let v_full = fastest_toward(&full, &r.capsule);
                Terms {
                    v_full,
                    v_now: fastest_toward(&now, &r.capsule),
                    allowed: self.allowed_contact_override(r, v_full, robot_kg),
                    vh: self.spec.approach_speed(r.region),
                }
            })
            .collect();
        // The capsules' lower bounds first (cheap, and conservative); exact separations only
        // where a bound would hold the arm back.
        let capsules: Vec<Capsule> = seen.iter().map(|r| r.capsule).collect();
        let mut separations = self.bounds(&capsules, robot, &now, dt);
        let nearest = separations.iter().copied().reduce(f64::min);
        if self.spec.mode != SafetyMode::Off && contact_sensed {
            self.latched = true;
        }
        let stop_cause;
        let wanted = if self.spec.mode == SafetyMode::Off {
            stop_cause = None;
            (1.0, Vec::new())
        } else if self.latched {
            if nearest.is_some_and(|s| s >= self.spec.release_m) && !contact_sensed {
                self.latched = false;
            }
            stop_cause = Some(StopCause::Contact);
            (0.0, Vec::new())
        } else if self.frames.is_empty() {
            // Nobody seen yet: the tracker has not delivered a frame, so nothing may move.
            stop_cause = Some(StopCause::Separation);
            (0.0, Vec::new())
        } else {
            let age = t - self.frames.back().map_or(t, |f| f.t);
            let override_for = |s: f64, x: &Terms| {
                largest(|k| self.holds(k, s, age, x.v_full, x.v_now, x.allowed, x.vh, dt))
            };
            let mut ks: Vec<f64> = separations
                .iter()
                .zip(&terms)
                .map(|(s, x)| override_for(*s, x))
                .collect();
            // Once per frame, the regions the bounds hold back are measured exactly; between
            // frames, that less the arm's travel.
            let fresh = self.measured.as_ref().is_some_and(|m| m.travel_m == 0.0);
            let mut refined = Vec::new();
            let held: Vec<usize> = (0..ks.len()).filter(|&i| ks[i] < 1.0 && fresh).collect();
            if !held.is_empty() {
                let exact = robot.clearances(
                    &held.iter().map(|&i| capsules[i]).collect::<Vec<_>>(),
                    f64::INFINITY,
                );
                for (&i, s) in held.iter().zip(exact) {
                    separations[i] = s;
                    ks[i] = override_for(s, &terms[i]);
                }
                refined = held;
            }
            let k = ks.into_iter().fold(1.0, f64::min);
            stop_cause = (k <= 0.0 && busy).then_some(StopCause::Separation);
            (k, refined)
        };
        let (wanted, refined) = wanted;
        if let Some(m) = self.measured.as_mut() {
            for i in refined {
                m.separations[i] = separations[i];
            }
        }
        let nearest = separations.iter().copied().reduce(f64::min);
        let down = dt / self.stopping.braking_s.max(1e-3);
        let up = dt / self.spec.resume_s;
        let starting = busy && !self.was_busy;
        let mut command = wanted.clamp(self.k - down, self.k + up).clamp(0.0, 1.0);
        if !busy {
            // An idle arm does not move; the override it would get is kept for its start.
            command = wanted.clamp(0.0, 1.0).min(self.k + up);
        } else if starting {
            // A standing arm needs no braking: its start may take any override at or below
            // what the rule allows, and travels to the drives with it.
            command = wanted.clamp(0.0, 1.0).min(self.k + up);
            self.in_flight.iter_mut().for_each(|k| *k = command);
        }
        self.k = command;
        self.was_busy = busy;
        self.in_flight.push_back(command);
        let applied = if self.in_flight.len() > self.delay_steps {
            self.in_flight.pop_front().unwrap_or(command)
        } else {
            command
        };
        let mut protective_m = [0.0f64; 5];
        if self.spec.mode != SafetyMode::Off {
            for (r, x) in seen.iter().zip(&terms) {
                let p = self.protective(applied, x.v_full, x.allowed, x.vh);
                let slot = &mut protective_m[r.region.index()];
                *slot = slot.max(p);
            }
        }
        let state = if !busy {
            RobotState::Idle
        } else if applied <= 0.0 {
            RobotState::Stopped
        } else if applied < 0.999 {
            RobotState::Slowed
        } else {
            RobotState::Moving
        };
        SafetyDecision {
            speed_override: applied,
            command,
            protective_m,
            separation_m: nearest,
            state,
            // A stop is counted where the drives are stopped, with the cause in force.
            stop: if state == RobotState::Stopped {
                stop_cause.or(Some(StopCause::Separation))
            } else {
                None
            },
        }
    }

    /// Lower bounds on the separations now: the capsules' at each new frame, and between
    /// frames those less the arm's travel since.
    fn bounds(
        &mut self,
        capsules: &[Capsule],
        robot: &dyn RobotSelf,
        now: &[SphereMotion],
        dt: f64,
    ) -> Vec<f64> {
        let frame_t = self.frames.back().map_or(f64::NAN, |f| f.t);
        let speed = now
            .iter()
            .map(|m| (m.velocity.length() + m.angular_speed * m.radius) as f64)
            .fold(0.0, f64::max);
        match &mut self.measured {
            Some(m) if m.frame_t == frame_t && m.separations.len() == capsules.len() => {
                // The arm moves on in the coming step too: count it before it happens.
                m.travel_m += speed * dt;
                m.separations.iter().map(|s| s - m.travel_m).collect()
            }
            _ => {
                let separations = robot.clearances(capsules, 0.0);
                self.measured = Some(Measured {
                    frame_t,
                    separations: separations.clone(),
                    travel_m: 0.0,
                });
                separations
            }
        }
    }

    /// The regions as the newest frame puts them, each with its tracked speed; a part seen
    /// lifted beside the hand counts as the hand.
    fn seen_regions(&self, parts: &[([f64; 3], [f64; 3])]) -> Vec<SeenRegion> {
        let Some(newest) = self.frames.back() else {
            return Vec::new();
        };
        let oldest = self.frames.front().unwrap_or(newest);
        let kp = keypoints(newest);
        let before = keypoints(oldest);
        let span = newest.t - oldest.t;
        let speed = |a: [tandem_sim::world::Vector3; 2], b: [tandem_sim::world::Vector3; 2]| {
            if span <= 0.0 {
                return 0.0;
            }
            a.iter()
                .zip(&b)
                .map(|(p, q)| (*p - *q).length() as f64 / span)
                .fold(0.0, f64::max)
        };
        let mut regions: Vec<SeenRegion> = kp
            .capsules(&self.body, self.hand_radius_m)
            .into_iter()
            .map(|(region, capsule)| {
                let ends = |k: &Keypoints| match region {
                    Region::Hand => [k.hand, k.hand],
                    Region::LowerArm => [k.elbow, k.hand],
                    Region::UpperArm => [k.shoulder, k.elbow],
                    Region::Chest => [k.pelvis, k.neck],
                    Region::Head => [k.head, k.head],
                };
                SeenRegion {
                    region,
                    capsule,
                    speed_mps: speed(ends(&kp), ends(&before)),
                }
            })
            .collect();
        let hand_speed = regions[0].speed_mps;
        for (c, half) in parts {
            let centre = tandem_sim::world::Vector3::new(c[0] as f32, c[1] as f32, c[2] as f32);
            let radius = (half[0].powi(2) + half[1].powi(2) + half[2].powi(2)).sqrt() as f32;
            let lifted = c[2] - half[2] > 0.015;
            let near = (centre - kp.hand).length() < radius + self.hand_radius_m + 0.05;
            if lifted && near {
                regions.push(SeenRegion {
                    region: Region::Hand,
                    capsule: Capsule {
                        a: centre,
                        b: centre,
                        radius,
                    },
                    speed_mps: hand_speed,
                });
            }
        }
        regions
    }

    /// The override at which the arm may reach region `r` (0 in SSM): PFL's permissible
    /// relative speed, less the person's tracked speed and the margin, over the arm's speed
    /// toward it at full speed. A region that may get low over the table before the arm stops
    /// may be clamped.
    fn allowed_contact_override(&self, r: &SeenRegion, v_full: f64, robot_kg: f64) -> f64 {
        if self.spec.mode != SafetyMode::Pfl {
            return 0.0;
        }
        let limits = RegionLimits::of(r.region);
        // A free region may come at the arm as fast as it was seen to move, and a margin
        // faster.
        let free = PFL_SPEED_SHARE * limits.permissible_speed(ContactKind::Transient, robot_kg)
            - r.speed_mps
            - self.spec.pfl_human_margin_mps;
        // One that may be clamped (low over the table, or about to be) is pinned by the arm's
        // own speed, and may still move sideways into it: the smaller of the two. "About to
        // be": within the tracker's uncertainty of it, or as far over the table as the region
        // comes down at its bound speed while the arm, told now, stops from full speed. A
        // person reaching down for a part beside the arm presses a hand onto the table or the
        // part faster than the arm brakes, so a hand or arm at any height over the table may be
        // clamped (the chest and head, slower, within 0.4 m of it).
        let coming_s = self.spec.reaction_time_s() + self.stopping.time(1.0);
        let height = CLAMP_HEIGHT_M
            + self.spec.tracker_uncertainty_m
            + self.spec.approach_speed(r.region) * coming_s;
        let v = if may_be_clamped(&self.body, &r.capsule, height) {
            free.min(PFL_SPEED_SHARE * limits.permissible_speed(ContactKind::Clamped, robot_kg))
        } else {
            free
        };
        if v <= 0.0 {
            0.0
        } else if v_full <= 1e-9 {
            1.0
        } else {
            (v / v_full).min(1.0)
        }
    }

    /// S_p at override k for a region the arm moves toward at `v_full` at full speed, which
    /// it may reach at override `allowed` (the stop is from k down to it).
    fn protective(&self, k: f64, v_full: f64, allowed: f64, vh: f64) -> f64 {
        if k <= allowed && allowed > 0.0 {
            return 0.0;
        }
        let s = &self.spec;
        let brake = (k - allowed).max(0.0);
        // What the delay line really makes of the command delay (whole steps, rounded up).
        let t_r = s.reaction_time_s() - s.command_delay_s + self.delay_steps as f64 * self.dt;
        let t_s = self.stopping.time(brake);
        let s_s = self.stopping.distance(brake, v_full) + allowed * v_full * t_s;
        vh * (t_r + t_s)
            + k * v_full * t_r
            + s_s
            + s.intrusion_m
            + s.tracker_uncertainty_m
            + s.robot_uncertainty_m
    }

    /// Whether override k, landing after the commands in flight, keeps the worst-case
    /// separation then at or above S_p(k).
    #[allow(clippy::too_many_arguments)]
    fn holds(
        &self,
        k: f64,
        separation: f64,
        age: f64,
        v_full: f64,
        v_now: f64,
        allowed: f64,
        vh: f64,
        dt: f64,
    ) -> bool {
        let flight = Flight {
            lands_s: (self.in_flight.len() + 1) as f64 * dt,
            robot_m: self
                .in_flight
                .iter()
                .map(|kj| (kj * v_full).max(v_now) * dt)
                .sum(),
        };
        self.holds_after(k, separation, age, v_full, allowed, vh, dt, flight)
    }

    /// [`Self::holds`] with what happens while the command travels given.
    #[allow(clippy::too_many_arguments)]
    fn holds_after(
        &self,
        k: f64,
        separation: f64,
        age: f64,
        v_full: f64,
        allowed: f64,
        vh: f64,
        dt: f64,
        flight: Flight,
    ) -> bool {
        if k <= allowed && allowed > 0.0 {
            return true; // PFL: the region may be reached at this speed.
        }
        // The tracker may have seen the person up to Z_d farther than they were.
        let worst = separation
            - self.spec.tracker_uncertainty_m
            - vh * (age + flight.lands_s)
            - flight.robot_m
            - k * v_full * dt;
        worst >= self.protective(k, v_full, allowed, vh)
    }

    /// The override the rule settles at for a region (its capsule, moving at
    /// `region_speed_mps`) at `separation` from the arm, which moves toward it at `v_full` at
    /// full speed carrying `payload_kg`: the frame as old as it gets (1/f + latency) and the
    /// commands in flight at that same override. For forecasts of the arm's progress beside
    /// a predicted person ([`crate::forecast`]); the monitor itself decides from its frames
    /// and its own commands.
    pub fn steady_override(
        &self,
        region: Region,
        capsule: &Capsule,
        region_speed_mps: f64,
        separation: f64,
        v_full: f64,
        payload_kg: f64,
    ) -> f64 {
        if self.spec.mode == SafetyMode::Off {
            return 1.0;
        }
        let seen = SeenRegion {
            region,
            capsule: *capsule,
            speed_mps: region_speed_mps,
        };
        let robot_kg = robot_effective_mass(self.arm_mass_kg, payload_kg);
        let allowed = self.allowed_contact_override(&seen, v_full, robot_kg);
        let vh = self.spec.approach_speed(region);
        let age = 1.0 / self.spec.tracker_hz + self.spec.tracker_latency_s;
        let n = self.delay_steps as f64;
        largest(|k| {
            let flight = Flight {
                lands_s: (n + 1.0) * self.dt,
                robot_m: n * k * v_full * self.dt,
            };
            self.holds_after(k, separation, age, v_full, allowed, vh, self.dt, flight)
        })
    }

    /// What the monitor's settings say of the arm: how fast the override may fall and rise
    /// per second, and the release distance of a contact stop.
    pub fn rates(&self) -> (f64, f64, f64) {
        (
            1.0 / self.stopping.braking_s.max(1e-3),
            1.0 / self.spec.resume_s,
            self.spec.release_m,
        )
    }
}

/// What happens between deciding an override and its landing at the drives.
#[derive(Debug, Clone, Copy)]
struct Flight {
    /// How long until it lands, s.
    lands_s: f64,
    /// How far the arm moves toward the region meanwhile, m.
    robot_m: f64,
}

/// PFL aims at this share of a region's permissible speed: the rest covers the errors of the
/// effective masses and of the arm's speed toward the region.
pub const PFL_SPEED_SHARE: f64 = 0.9;

/// A region whose lowest point is this close to the table top may be clamped against it, m
/// (the monitor adds the tracker's uncertainty and how far the region may come down before
/// the arm stops).
pub const CLAMP_HEIGHT_M: f64 = 0.03;

/// Whether some point of a capsule's axis over the table lies within `height` (plus its
/// radius) of the table top: there the arm could press it against the table.
pub(crate) fn may_be_clamped(body: &BodySpec, c: &Capsule, height: f64) -> bool {
    (0..=8).any(|i| {
        let p = c.a + (c.b - c.a) * (i as f32 / 8.0);
        body.over_table(p) && (p.z as f64) < c.radius as f64 + height
    })
}

/// The keypoints of a frame.
fn keypoints(f: &BodyFrame) -> Keypoints {
    Keypoints::from_array(
        f.keypoints
            .map(|p| tandem_sim::world::Vector3::new(p[0] as f32, p[1] as f32, p[2] as f32)),
    )
}

/// The fastest any sphere moves toward the capsule, m/s.
fn fastest_toward(motions: &[SphereMotion], target: &Capsule) -> f64 {
    motions
        .iter()
        .map(|m| m.speed_toward(target) as f64)
        .fold(0.0, f64::max)
}

/// The largest k in [0, 1] for which `holds` (monotone: true up to some k) is true; 0 when
/// it is false even at 0.
fn largest(holds: impl Fn(f64) -> bool) -> f64 {
    if holds(1.0) {
        return 1.0;
    }
    if !holds(0.0) {
        return 0.0;
    }
    let (mut lo, mut hi) = (0.0, 1.0);
    // 2⁻¹⁶ of full speed: far finer than the override's own rate limit per step.
    for _ in 0..16 {
        let mid = 0.5 * (lo + hi);
        if holds(mid) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    lo
}

#[cfg(test)]
mod tests {
    //! The safety layer's promises, tested as promises, in the spirit of the SaRA shield's ISO
    //! verification tests: a synthetic arm (one ball) moves along a line at the override the
    //! monitor applies; a person comes at it; the tracker sees them late and noisily.
    use super::*;
    use crate::contact::{Slot, Touching};
    use proptest::prelude::*;
    use rand::rngs::ChaCha8Rng;
    use rand::SeedableRng;
    use rand_distr::{Distribution, Normal};
    use tandem_sim::separation::Touch;
    use tandem_sim::world::Vector3;

    const DT: f64 = 1.0 / 240.0;
    const BRAKING_S: f64 = 0.5;
    const ROBOT_RADIUS: f32 = 0.05;
    /// Keypoints that play no part: far behind the person.
    const FAR: Vector3 = Vector3::new(0.0, -50.0, 0.0);

    /// One ball moving along `dir` at override × `full` m/s.
    struct BallRobot {
        at: Vector3,
        dir: Vector3,
        full: f32,
        speed: f32,
    }

    impl RobotSelf for BallRobot {
        fn busy(&self) -> bool {
            true
        }
        fn clearances(&self, regions: &[Capsule], _enough: f64) -> Vec<f64> {
            let me = Capsule {
                a: self.at,
                b: self.at,
                radius: ROBOT_RADIUS,
            };
            regions.iter().map(|c| c.distance(&me) as f64).collect()
        }
        fn full_speed_motions(&self) -> Vec<SphereMotion> {
            vec![self.motion(self.full)]
        }
        fn measured_motions(&self) -> Vec<SphereMotion> {
            vec![self.motion(self.speed)]
        }
        fn payload_kg(&self) -> f64 {
            0.0
        }
    }

    impl BallRobot {
        fn motion(&self, speed: f32) -> SphereMotion {
            SphereMotion {
                center: self.at,
                velocity: self.dir * speed,
                angular_speed: 0.0,
                radius: ROBOT_RADIUS,
            }
        }
    }

    /// The tracker: frames every 1/f s with noise, delivered `latency` late.
    struct Tracker {
        noise: Normal<f64>,
        rng: ChaCha8Rng,
        next: f64,
        period: f64,
        latency: f64,
        in_transit: VecDeque<BodyFrame>,
    }

    impl Tracker {
        fn new(spec: &SafetySpec, seed: u64) -> Tracker {
            Tracker {
                noise: Normal::new(0.0, spec.tracker_noise_m).unwrap(),
                rng: ChaCha8Rng::seed_from_u64(seed),
                next: 0.0,
                period: 1.0 / spec.tracker_hz,
                latency: spec.tracker_latency_s,
                in_transit: VecDeque::new(),
            }
        }

        fn sense(&mut self, t: f64, body: &Keypoints) -> Option<BodyFrame> {
            if t >= self.next - 1e-9 {
                self.next = t + self.period;
                let keypoints = body
                    .to_array()
                    .map(|p| [p.x, p.y, p.z].map(|v| v as f64 + self.noise.sample(&mut self.rng)));
                self.in_transit.push_back(BodyFrame { t, keypoints });
            }
            let mut out = None;
            while self
                .in_transit
                .front()
                .is_some_and(|f| f.t + self.latency <= t + 1e-9)
            {
                out = self.in_transit.pop_front();
            }
            out
        }
    }

    /// A hand alone (the other keypoints far away).
    fn hand_at(p: Vector3) -> Keypoints {
        Keypoints {
            hand: p,
            elbow: p,
            shoulder: p,
            neck: FAR,
            head: FAR,
            pelvis: FAR,
        }
    }

    fn monitor(spec: SafetySpec) -> SafetyMonitor {
        SafetyMonitor::new(
            spec,
            BodySpec::default(),
            0.04,
            StoppingModel::ideal(BRAKING_S),
            17.0,
            DT,
        )
    }

    /// What one approach did: the worst margin S − S_p over the steps the arm moved (m),
    /// whether the arm touched the person while moving, and whether it ever moved.
    struct Approach {
        worst_margin: f64,
        touched_moving: bool,
        moved_steps: usize,
    }

    /// A hand coming straight at the arm at `vh` m/s from `from` (relative to the arm), the
    /// arm moving along `dir` at up to `full` m/s.
    fn approach(spec: &SafetySpec, from: Vector3, dir: Vector3, full: f32, seed: u64) -> Approach {
        let mut m = monitor(spec.clone());
        let mut tracker = Tracker::new(spec, seed);
        let mut robot = BallRobot {
            at: Vector3::ZERO,
            dir,
            full,
            speed: 0.0,
        };
        let mut hand = from;
        let vh = spec.human_speed_mps as f32;
        let body = BodySpec::default();
        let mut out = Approach {
            worst_margin: f64::INFINITY,
            touched_moving: false,
            moved_steps: 0,
        };
        for i in 0..(4.0 / DT) as usize {
            let t = i as f64 * DT;
            if let Some(f) = tracker.sense(t, &hand_at(hand)) {
                m.observe(&f);
            }
            let d = m.decide(t, &[], &robot, false, DT);
            // The arm moves at the applied override; then the hand closes in.
            robot.speed = (d.speed_override as f32) * full;
            robot.at += dir * robot.speed * DT as f32;
            let to_arm = robot.at - hand;
            let gap = to_arm.length();
            if gap > 0.0 {
                hand += to_arm / gap * (vh * DT as f32).min(gap);
            }
            // Every region's true separation against its S_p at the applied override.
            if robot.speed as f64 > crate::contact::MOVING_MPS {
                out.moved_steps += 1;
                let truth = hand_at(hand).capsules(&body, 0.04);
                let seps = robot.clearances(&truth.map(|(_, c)| c), f64::INFINITY);
                for ((region, _), s) in truth.iter().zip(seps) {
                    let p = d.protective_m[region.index()];
                    out.worst_margin = out.worst_margin.min(s - p);
                    out.touched_moving |= s <= 0.0;
                }
            }
        }
        out
    }

    fn unit(theta: f64, phi: f64) -> Vector3 {
        Vector3::new(
            (theta.cos() * phi.cos()) as f32,
            (theta.sin() * phi.cos()) as f32,
            phi.sin() as f32,
        )
    }

    fn ssm() -> SafetySpec {
        SafetySpec {
            mode: SafetyMode::Ssm,
            ..SafetySpec::default()
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

        /// SSM: a hand at the bound speed, from any direction and distance, coming at an arm
        /// that moves any way, never finds the arm moving within S_p of any region.
        #[test]
        fn an_approaching_hand_never_finds_the_moving_arm_within_s_p(
            theta in 0.0..std::f64::consts::TAU,
            phi in -1.2..1.2f64,
            arm_theta in 0.0..std::f64::consts::TAU,
            distance in 0.6..3.0f32,
            full in 0.2..2.0f32,
            seed in 0u64..1000,
        ) {
            let spec = ssm();
            let a = approach(&spec, unit(theta, phi) * distance, unit(arm_theta, 0.0), full, seed);
            prop_assert!(!a.touched_moving);
            prop_assert!(a.worst_margin > -1e-3, "S fell {} m below S_p", -a.worst_margin);
        }
    }

    #[test]
    fn the_arm_moves_while_the_hand_is_far_then_stops_in_time() {
        // Not vacuous: from 3 m off, the arm runs (slowing) for a good while before it stops.
        let a = approach(&ssm(), Vector3::new(3.0, 0.0, 0.0), Vector3::X, 1.0, 1);
        assert!(a.moved_steps > 100, "{} steps", a.moved_steps);
        assert!(a.worst_margin > -1e-3 && !a.touched_moving);
    }

    #[test]
    fn a_monitor_that_does_not_know_the_latency_breaks_the_promise() {
        // The same approach against a monitor that believes its tracker and drives are
        // instant (as Tandem's first SSM did), while the frames still come late: it falls
        // below S_p. Knowing the latency, and looking ahead over it, is what keeps it.
        let spec = ssm();
        let a = approach(&spec, Vector3::new(2.5, 0.0, 0.0), Vector3::X, 1.5, 3);
        assert!(a.worst_margin > -1e-3);
        let late = SafetySpec {
            tracker_latency_s: 0.0,
            command_delay_s: 0.0,
            tracker_hz: 240.0,
            ..spec.clone()
        };
        // The monitor believes the tracker is instant, but the frames come late.
        let mut m = monitor(late);
        let mut tracker = Tracker::new(&spec, 3);
        let mut robot = BallRobot {
            at: Vector3::ZERO,
            dir: Vector3::X,
            full: 1.5,
            speed: 0.0,
        };
        let mut hand = Vector3::new(2.5, 0.0, 0.0);
        let mut worst = f64::INFINITY;
        for i in 0..(4.0 / DT) as usize {
            let t = i as f64 * DT;
            if let Some(mut f) = tracker.sense(t, &hand_at(hand)) {
                f.t = t; // stamped on arrival: its age unknown to the monitor
                m.observe(&f);
            }
            let d = m.decide(t, &[], &robot, false, DT);
            robot.speed = d.speed_override as f32 * 1.5;
            robot.at += Vector3::X * robot.speed * DT as f32;
            hand.x -= (2.0 * DT) as f32;
            if robot.speed > 0.01 {
                let s = (hand - robot.at).length() as f64 - 0.055 - ROBOT_RADIUS as f64;
                worst = worst.min(s - d.protective_m[Region::UpperArm.index()]);
            }
        }
        assert!(worst < -0.01, "{worst}");
    }

    #[test]
    fn the_latency_really_delays_the_reaction() {
        // The arm runs with nobody near; at t0 a hand appears 10 cm away. The override cannot
        // change before the frame arrives (latency) and the command reaches the drives.
        let spec = ssm();
        let react = |spec: &SafetySpec| {
            let mut m = monitor(spec.clone());
            let mut tracker = Tracker::new(spec, 0);
            let robot = BallRobot {
                at: Vector3::ZERO,
                dir: Vector3::X,
                full: 0.01,
                speed: 0.0,
            };
            let t0 = 1.0;
            for i in 0..(2.0 / DT) as usize {
                let t = i as f64 * DT;
                let hand = if t < t0 {
                    Vector3::new(5.0, 0.0, 0.0)
                } else {
                    Vector3::new(0.1, 0.0, 0.0)
                };
                if let Some(f) = tracker.sense(t, &hand_at(hand)) {
                    m.observe(&f);
                }
                let d = m.decide(t, &[], &robot, false, DT);
                if t >= t0 && d.speed_override < 0.999 {
                    return t - t0;
                }
            }
            f64::INFINITY
        };
        let delay = react(&spec);
        let floor = spec.tracker_latency_s + spec.command_delay_s;
        assert!(delay >= floor - 1e-9, "{delay} < {floor}");
        assert!(delay <= spec.reaction_time_s() + 2.0 * DT, "{delay}");
        let instant = SafetySpec {
            tracker_latency_s: 0.0,
            command_delay_s: 0.0,
            tracker_hz: 240.0,
            ..spec
        };
        assert!(react(&instant) < 2.0 * DT, "{}", react(&instant));
    }

    /// A tool (a ball) coming down at `speed` onto a hand resting on the table at height
    /// `hand_z`, under PFL: the arm's speed at the contact, the contact's peak force and
    /// kind, and whether the arm was held after it.
    fn tool_onto_hand(hand_z: f32, speed: f32) -> (f32, f64, ContactKind, bool) {
        tool_onto_hand_at(0.0, hand_z, speed)
    }

    /// [`tool_onto_hand`] with the hand at `x` (the table ends at ±0.7 m).
    fn tool_onto_hand_at(x: f32, hand_z: f32, speed: f32) -> (f32, f64, ContactKind, bool) {
        let spec = SafetySpec::default();
        assert_eq!(spec.mode, SafetyMode::Pfl);
        let mut m = SafetyMonitor::new(
            spec.clone(),
            BodySpec {
                table_half_m: [0.7, 0.5],
                ..BodySpec::default()
            },
            0.04,
            StoppingModel::ideal(BRAKING_S),
            17.0,
            DT,
        );
        let mut tracker = Tracker::new(&spec, 7);
        let hand = Vector3::new(x, 0.0, hand_z);
        let mut robot = BallRobot {
            at: Vector3::new(x, 0.0, hand_z + 0.5),
            dir: -Vector3::Z,
            full: speed,
            speed: 0.0,
        };
        let body = hand_at(hand);
        let mut slot = Slot::default();
        let (mut at_contact, mut peak, mut kind) = (None, 0.0f64, ContactKind::Transient);
        let mut sensed = false;
        let mut held_after = true;
        for i in 0..(6.0 / DT) as usize {
            let t = i as f64 * DT;
            if let Some(f) = tracker.sense(t, &body) {
                m.observe(&f);
            }
            let d = m.decide(t, &[], &robot, sensed, DT);
            robot.speed = d.speed_override as f32 * speed;
            robot.at += robot.dir * robot.speed * DT as f32;
            let me = Capsule {
                a: robot.at,
                b: robot.at,
                radius: ROBOT_RADIUS,
            };
            let gap = me.distance(&Capsule {
                a: hand,
                b: hand,
                radius: 0.04,
            });
            let touching = (gap <= 0.0).then(|| Touching {
                touch: Touch {
                    depth: -gap,
                    normal: -Vector3::Z,
                    point: robot.at,
                    arm_velocity: robot.dir * robot.speed,
                },
                body_velocity: Vector3::ZERO,
                clamped: hand_z < 0.04 + 0.02,
                arm_speed_mps: robot.speed as f64,
                robot_kg: 8.5,
            });
            if touching.is_some() && at_contact.is_none() {
                at_contact = Some(robot.speed);
                kind = if hand_z < 0.06 {
                    ContactKind::Clamped
                } else {
                    ContactKind::Transient
                };
            }
            let (f, ended) = slot.step(Region::Hand, touching.as_ref(), DT);
            sensed = f > spec.contact_detection_n;
            peak = peak.max(f);
            if let Some(e) = ended {
                peak = peak.max(e.peak_n);
            }
            if at_contact.is_some() && t > 5.0 {
                held_after &= d.speed_override == 0.0;
            }
        }
        (at_contact.unwrap_or(f32::NAN), peak, kind, held_after)
    }

    #[test]
    fn a_hand_on_the_table_under_a_descending_tool_is_clamped_and_the_arm_stops_under_the_quasi_static_limit(
    ) {
        let limits = RegionLimits::of(Region::Hand);
        let (v, peak, kind, held) = tool_onto_hand(0.04, 1.0);
        assert_eq!(kind, ContactKind::Clamped);
        assert!(
            peak <= limits.limit_n(ContactKind::Clamped),
            "{peak} N at {v} m/s"
        );
        assert!(peak > 0.0, "it did touch");
        // The contact latches the stop: the hand stays, so the arm stays stopped.
        assert!(held, "resumed with the hand still there");
        // Raised 30 cm over the table, the same hand is held to the same speed: it could be
        // pressed onto the table before the arm stops. Beyond the table's edge it is a
        // transient case: the arm may come faster.
        let (v_over, _, _, _) = tool_onto_hand(0.3, 1.0);
        assert!((v_over - v).abs() < 0.02, "{v_over} vs {v}");
        let (v_free, _, _, _) = tool_onto_hand_at(1.0, 0.3, 1.0);
        assert!(v_free > 2.0 * v, "{v_free} vs {v}");
        // Had the clamped hand been treated as free, the arm would have pressed it over its
        // quasi-static limit at that speed.
        let mut slot = Slot::default();
        let t = Touching {
            touch: Touch {
                depth: 0.0,
                normal: -Vector3::Z,
                point: Vector3::ZERO,
                arm_velocity: -Vector3::Z * v_free,
            },
            body_velocity: Vector3::ZERO,
            clamped: true,
            arm_speed_mps: v_free as f64,
            robot_kg: 8.5,
        };
        let mut worst = 0.0f64;
        for _ in 0..100 {
            let (f, _) = slot.step(Region::Hand, Some(&t), DT);
            worst = worst.max(f);
        }
        assert!(worst > limits.limit_n(ContactKind::Clamped), "{worst}");
    }

    #[test]
    fn a_sensed_contact_latches_the_stop_until_the_person_has_moved_away() {
        let spec = SafetySpec::default();
        let mut m = monitor(spec.clone());
        let robot = BallRobot {
            at: Vector3::ZERO,
            dir: Vector3::X,
            full: 0.2,
            speed: 0.0,
        };
        let mut tracker = Tracker::new(&spec, 2);
        let mut overrides = Vec::new();
        for i in 0..(6.0 / DT) as usize {
            let t = i as f64 * DT;
            // Near (5 cm) until 3 s, then 0.5 m away.
            let hand = Vector3::new(if t < 3.0 { 0.14 } else { 0.6 }, 0.0, 0.0);
            if let Some(f) = tracker.sense(t, &hand_at(hand)) {
                m.observe(&f);
            }
            let contact = (1.0..1.05).contains(&t);
            let d = m.decide(t, &[], &robot, contact, DT);
            overrides.push((t, d.speed_override, d.stop));
        }
        let at = |t: f64| overrides.iter().find(|o| o.0 >= t).copied().unwrap();
        // PFL lets this slow arm work beside the hand...
        assert!(at(0.9).1 > 0.99, "{:?}", at(0.9));
        // ...until a contact: then it stops and stays stopped while the hand stays,
        assert_eq!(at(2.9).1, 0.0);
        assert_eq!(at(2.9).2, Some(StopCause::Contact));
        // and resumes once the hand is away.
        assert!(at(5.9).1 > 0.99, "{:?}", at(5.9));
    }

    #[test]
    fn every_body_region_counts_not_only_the_hand() {
        // The hand is 1 m off; the elbow is 12 cm from the arm. SSM stops for the elbow.
        let spec = ssm();
        let mut m = monitor(spec.clone());
        let robot = BallRobot {
            at: Vector3::ZERO,
            dir: Vector3::X,
            full: 1.0,
            speed: 0.0,
        };
        let body = Keypoints {
            hand: Vector3::new(0.0, -1.0, 0.0),
            elbow: Vector3::new(0.0, -0.12 - 0.05 - 0.055, 0.0),
            shoulder: Vector3::new(0.0, -0.5, 0.0),
            neck: FAR,
            head: FAR,
            pelvis: FAR,
        };
        let mut tracker = Tracker::new(&spec, 4);
        let mut k = 1.0;
        for i in 0..240 {
            let t = i as f64 * DT;
            if let Some(f) = tracker.sense(t, &body) {
                m.observe(&f);
            }
            k = m.decide(t, &[], &robot, false, DT).speed_override;
        }
        assert_eq!(k, 0.0);
        // With the hand alone where the elbow is now 1 m off, it runs.
        let mut m = monitor(spec.clone());
        let hand_only = hand_at(Vector3::new(0.0, -2.0, 0.0));
        let mut tracker = Tracker::new(&spec, 4);
        for i in 0..480 {
            let t = i as f64 * DT;
            if let Some(f) = tracker.sense(t, &hand_only) {
                m.observe(&f);
            }
            k = m.decide(t, &[], &robot, false, DT).speed_override;
        }
        assert!(k > 0.3, "{k}");
    }
}
