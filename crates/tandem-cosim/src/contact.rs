//! What really happened between the person's body and the arms (truth, for the result and the
//! robot's collision detection; it decides no override itself).
//!
//! **A contact's force comes from its dynamics.** The hand and the arm do not push each other
//! in the physics, so each contact is integrated here as ISO/TS 15066 Annex A models it: a
//! spring of the region's stiffness k (Table A.2) between the arm and the body part, along the
//! contact normal at the onset. Its compression δ starts at 0 with the closing speed of the
//! arm's point and the body part; after that it follows
//!
//! ```text
//! δ̈ = a(t) − k δ / m,    F = k δ
//! ```
//!
//! a(t) the closing acceleration the arm's drive and the person's motion impose (measured from
//! the physics and the worker's path, step by step: a protective stop's braking shows here), and
//! m the reduced mass of the region (Table A.3) and the robot (M/2 + payload) for a transient
//! contact, or the robot's alone for a region clamped against the table (a part beneath is not
//! checked: a region pressed onto a part counts as free). Each physics
//! step is integrated exactly (a harmonic oscillator under constant forcing) and its peak force
//! sampled; the contact ends when the spring is relaxed and opening. A contact is the robot's
//! when its arm moved (faster than 5 mm/s) at the onset and closed on the body part at least as
//! fast as the body part closed on it, over the contact; otherwise the person walked or reached
//! into the arm, and it is counted apart.

use tandem_sim::body::Region;
use tandem_sim::separation::Touch;
use tandem_sim::world::Vector3;

use crate::monitor::{SafetyDecision, StopCause};
use crate::result::{RegionReport, SafetyReport};
use crate::safety::{ContactKind, RegionLimits, SafetyMode};

/// Below this speed the arm counts as standing still, m/s.
pub const STILL_MPS: f64 = 0.005;
/// Above this speed the arm counts as moving in the S ≥ S_p check, m/s.
pub const MOVING_MPS: f64 = 0.01;

/// One contact under way.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Contact {
    kind: ContactKind,
    limit_n: f64,
    stiffness: f64,
    mass: f64,
    normal: Vector3,
    delta: f64,
    delta_dot: f64,
    closing: f64,
    peak_n: f64,
    /// Whether the arm moved at the onset, and the fastest the arm and the body part closed
    /// along the normal during the contact: the robot caused it if its arm moved and closed
    /// at least as fast as the person did (otherwise the person walked or reached into it).
    arm_moving: bool,
    arm_closing: f64,
    body_closing: f64,
    relaxed: bool,
}

/// The state of one contact slot (an arm and a body region, or the part the hand carries).
#[derive(Debug, Clone, Default)]
pub(crate) struct Slot {
    contact: Option<Contact>,
}

/// A body part touching an arm this step, as the truth measured it.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Touching {
    pub touch: Touch,
    /// The body part's velocity at the contact, m/s.
    pub body_velocity: Vector3,
    pub clamped: bool,
    pub arm_speed_mps: f64,
    /// The robot's effective mass, kg.
    pub robot_kg: f64,
}

/// A contact that ended: its region, kind, peak force, limit and whether the robot caused it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Ended {
    pub region: Region,
    pub kind: ContactKind,
    pub peak_n: f64,
    pub limit_n: f64,
    pub robot_caused: bool,
}

impl Slot {
    /// Advances the slot by one step of `dt`: starts, integrates or ends its contact. Returns
    /// the largest force of the step (N) and the contact if one ended. A contact whose spring
    /// has relaxed ends when the shapes part; if the arm drives on into the body part instead
    /// (still touching, closing, the arm moving toward it), that is a new contact.
    pub(crate) fn step(
        &mut self,
        region: Region,
        touching: Option<&Touching>,
        dt: f64,
    ) -> (f64, Option<Ended>) {
        let mut ended = None;
        if let Some(c) = self.contact.filter(|c| c.relaxed) {
            // The arm driving on into the body part: a new contact. (A body part that rests
            // across a standing arm and shifts makes none.)
            let pressing = touching.is_some_and(|t| {
                closing_speed(t, c.normal) > 0.0
                    && t.touch.arm_velocity.dot(c.normal) as f64 > STILL_MPS
            });
            if touching.is_none() || pressing {
                self.contact = None;
                ended = Some(c.ended(region));
            }
        }
        if let (None, Some(t)) = (&self.contact, touching) {
            let kind = if t.clamped {
                ContactKind::Clamped
            } else {
                ContactKind::Transient
            };
            let limits = RegionLimits::of(region);
            let n = t.touch.normal;
            let closing = closing_speed(t, n);
            self.contact = Some(Contact {
                kind,
                limit_n: limits.limit_n(kind),
                stiffness: limits.stiffness_n_per_m,
                mass: limits.contact_mass(kind, t.robot_kg),
                normal: n,
                delta: 0.0,
                delta_dot: closing.max(0.0),
                closing,
                peak_n: 0.0,
                arm_moving: t.arm_speed_mps > STILL_MPS,
                arm_closing: 0.0,
                body_closing: 0.0,
                relaxed: false,
            });
        }
        (self.integrate(touching, dt), ended)
    }

    /// One step of the spring: exact for the step's constant closing acceleration.
    fn integrate(&mut self, touching: Option<&Touching>, dt: f64) -> f64 {
        let Some(c) = self.contact.as_mut() else {
            return 0.0;
        };
        if c.relaxed {
            return 0.0;
        }
        let closing = touching.map_or(c.closing, |t| closing_speed(t, c.normal));
        if let Some(t) = touching {
            c.arm_closing = c.arm_closing.max(t.touch.arm_velocity.dot(c.normal) as f64);
            c.body_closing = c.body_closing.max(-t.body_velocity.dot(c.normal) as f64);
        }
        let a = (closing - c.closing) / dt;
        c.closing = closing;
        let w = (c.stiffness / c.mass).sqrt();
        let eq = a / (w * w);
        let (d0, v0) = (c.delta - eq, c.delta_dot);
        const SAMPLES: usize = 8;
        let mut step_peak: f64 = 0.0;
        for i in 1..=SAMPLES {
            let s = dt * i as f64 / SAMPLES as f64;
            let d = eq + d0 * (w * s).cos() + v0 / w * (w * s).sin();
            step_peak = step_peak.max(c.stiffness * d);
        }
        c.peak_n = c.peak_n.max(step_peak);
        c.delta = eq + d0 * (w * dt).cos() + v0 / w * (w * dt).sin();
        c.delta_dot = -d0 * w * (w * dt).sin() + v0 * (w * dt).cos();
        if c.delta <= 0.0 && c.delta_dot <= 0.0 {
            c.relaxed = true;
            c.delta = 0.0;
        }
        step_peak
    }

    /// The contact under way, ended now (the episode is over).
    pub(crate) fn close(&mut self, region: Region) -> Option<Ended> {
        self.contact.take().map(|c| c.ended(region))
    }
}

/// How fast the arm's point and the body part close along `n` (from the arm into the body).
fn closing_speed(t: &Touching, n: Vector3) -> f64 {
    (t.touch.arm_velocity - t.body_velocity).dot(n) as f64
}

impl Contact {
    fn ended(&self, region: Region) -> Ended {
        Ended {
            region,
            kind: self.kind,
            peak_n: self.peak_n,
            limit_n: self.limit_n,
            robot_caused: self.arm_moving && self.arm_closing >= self.body_closing,
        }
    }
}

/// The episode's safety figures as they accrue.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct SafetyTally {
    pub(crate) figures: SafetyReport,
    /// Per arm: the stop in force at the last step.
    stopped: Vec<Option<StopCause>>,
}

impl SafetyTally {
    pub(crate) fn new(mode: SafetyMode, arms: usize) -> SafetyTally {
        SafetyTally {
            figures: SafetyReport {
                mode: mode.name(),
                regions: Region::ALL.map(RegionReport::new).to_vec(),
                min_separation_m: f64::INFINITY,
                below_protective_s: 0.0,
                separation_stops: 0,
                contact_stops: 0,
                slowdown_s: 0.0,
                min_arm_separation_m: None,
                arm_path_waits: 0,
            },
            stopped: vec![None; arms],
        }
    }

    /// Books one step of arm `arm`: the true separation of each region (by index), the arm's
    /// fastest point speed, and the monitor's decision. Slow-down time adds up over the arms
    /// (arm-seconds); so does the time below S_p.
    pub(crate) fn book_step(
        &mut self,
        arm: usize,
        dt: f64,
        separations: &[f64; 5],
        robot_speed_mps: f64,
        decision: &SafetyDecision,
    ) {
        let ssm = self.figures.mode == SafetyMode::Ssm.name();
        let f = &mut self.figures;
        for s in separations {
            f.min_separation_m = f.min_separation_m.min(*s);
        }
        if decision.state != crate::monitor::RobotState::Idle {
            f.slowdown_s += dt * (1.0 - decision.speed_override);
        }
        let below = separations
            .iter()
            .zip(&decision.protective_m)
            .any(|(s, p)| *p > 0.0 && *s < *p - 1e-3);
        // S ≥ S_p is SSM's promise (PFL's is on the forces).
        if below && robot_speed_mps > MOVING_MPS && ssm {
            f.below_protective_s += dt;
        }
        let stop = decision.stop;
        if stop.is_some() && stop != self.stopped[arm] {
            match stop {
                Some(StopCause::Separation) => f.separation_stops += 1,
                Some(StopCause::Contact) => f.contact_stops += 1,
                None => {}
            }
        }
        self.stopped[arm] = stop;
    }

    /// Books a contact that ended.
    pub(crate) fn book_contact(&mut self, e: &Ended) {
        let r = &mut self.figures.regions[e.region.index()];
        if !e.robot_caused {
            r.person_contacts += 1;
            r.max_person_force_n = r.max_person_force_n.max(e.peak_n);
            return;
        }
        r.contacts += 1;
        if e.kind == ContactKind::Clamped {
            r.clamped += 1;
        }
        if e.peak_n > e.limit_n {
            r.exceedances += 1;
        }
        if r.contacts == 1 || e.peak_n / e.limit_n > r.max_force_n / r.limit_n {
            r.max_force_n = e.peak_n;
            r.limit_n = e.limit_n;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use tandem_sim::world::Vector3;

    fn touching(arm_speed: f32, clamped: bool) -> Touching {
        Touching {
            touch: Touch {
                depth: 0.0,
                normal: Vector3::X,
                point: Vector3::ZERO,
                arm_velocity: Vector3::X * arm_speed,
            },
            body_velocity: Vector3::ZERO,
            clamped,
            arm_speed_mps: arm_speed as f64,
            robot_kg: 9.0,
        }
    }

    /// Drives a contact at a constant closing speed until it ends; its peak force.
    fn peak(region: Region, speed: f32, clamped: bool) -> f64 {
        let mut slot = Slot::default();
        let t = touching(speed, clamped);
        let dt = 1.0 / 240.0;
        for _ in 0..2400 {
            // The arm keeps its speed (no stop): the free body part recoils off the spring.
            if let (_, Some(e)) = slot.step(region, Some(&t), dt) {
                return e.peak_n;
            }
        }
        slot.close(region).map_or(0.0, |e| e.peak_n)
    }

    #[test]
    fn a_free_contact_at_constant_speed_peaks_at_annex_a_force() {
        // With no forcing, the spring takes all the relative kinetic energy: F = v √(μ k).
        let hand = RegionLimits::of(Region::Hand);
        let mu = hand.contact_mass(ContactKind::Transient, 9.0);
        let v: f64 = 1.0;
        let e_peak = peak(Region::Hand, v as f32, false);
        let expected = v * (mu * hand.stiffness_n_per_m).sqrt();
        assert!(
            (e_peak - expected).abs() < 0.01 * expected,
            "{e_peak} vs {expected}"
        );
    }

    #[test]
    fn a_contact_at_the_permissible_speed_stays_under_the_limit_in_every_region() {
        for region in Region::ALL {
            let limits = RegionLimits::of(region);
            for kind in [ContactKind::Transient, ContactKind::Clamped] {
                let v = limits.permissible_speed(kind, 9.0);
                let clamped = kind == ContactKind::Clamped;
                let at = peak(region, v as f32, clamped);
                let limit = limits.limit_n(kind);
                assert!(at <= limit * 1.001, "{region:?} {kind:?}: {at} > {limit}");
                assert!(
                    at > 0.95 * limit,
                    "{region:?} {kind:?}: {at} far under {limit}"
                );
                // 20 % faster exceeds it: the limit is the one that binds.
                let over = peak(region, 1.2 * v as f32, clamped);
                assert!(over > limit, "{region:?} {kind:?}: {over} <= {limit}");
            }
        }
    }

    #[test]
    fn an_arm_that_brakes_during_the_contact_presses_less() {
        let dt = 1.0 / 240.0;
        let run = |brake: f32| {
            let mut slot = Slot::default();
            let mut v = 1.0f32;
            for _ in 0..200 {
                let t = touching(v, true);
                if let (_, Some(e)) = slot.step(Region::Chest, Some(&t), dt) {
                    return e.peak_n;
                }
                v = (v - brake * dt as f32).max(0.0);
            }
            slot.close(Region::Chest).map_or(0.0, |e| e.peak_n)
        };
        // Braking at 6 m/s² over the chest's 30 ms contact takes about a tenth off the speed.
        assert!(run(6.0) < 0.95 * run(0.0), "{} vs {}", run(6.0), run(0.0));
    }
}
