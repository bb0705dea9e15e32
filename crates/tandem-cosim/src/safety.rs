//! Safety: the robot's speed override from what its sensors see, and the tally of what
//! really happened between the hand and the arm.
//!
//! **Speed and separation monitoring** (ISO/TS 15066, 5.5.4). Each step the protective
//! separation distance
//!
//! ```text
//! S_p(k) = v_h (T_r + T_s) + k V T_r + k V T_s / 2 + C + Z_d + Z_r,   T_s = k T_b
//! ```
//!
//! is compared with the separation S between the hand (where the tracker saw it) and the
//! nearest arm link or carried part. k is the speed override, V the fastest point speed the
//! present segment's time law reaches at full speed (from the arm's Jacobians), T_b the time
//! the time law takes to brake from top speed at the acceleration limit (so stopping from
//! override k takes k·T_b and covers k V k T_b / 2), T_r the reaction time, C the intrusion
//! distance, Z_d and Z_r the hand's and the robot's position uncertainties, and v_h the hand's
//! speed: the ISO 13855 constant 1.6 m/s, or the tracker's estimate (a least-squares slope over
//! the last 0.1 s) with a floor. The override is the largest k with S ≥ S_p(k); it falls no
//! faster than the arm brakes (1/T_b per second, so the extra joint acceleration k̇ q̇ stays
//! within the limit) and rises over `resume_s`. k = 0 is a protective stop.
//!
//! **Power and force limiting** (ISO/TS 15066, Annex A). The transient contact of the arm
//! with a hand must stay under the hand's force limit F: with the hand's stiffness k_H and
//! the reduced mass μ = (1/m_H + 1/m_R)⁻¹ (m_R = M/2 + payload, M the arm's moving mass), the
//! relative speed may reach v = F / √(μ k_H). The override caps the arm's fastest point at v
//! less the tracked hand's speed (the closing speed is the sum of the two).

use std::collections::VecDeque;

use serde::Deserialize;

use crate::result::SafetyReport;

/// How the robot keeps the hand safe.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SafetyMode {
    /// Speed and separation monitoring: slow down and stop before the hand is reached.
    Ssm,
    /// Power and force limiting: always slow enough that a contact is harmless.
    Pfl,
    /// No monitoring (to measure what safety costs; no real cell may run so).
    Off,
}

impl SafetyMode {
    pub const ALL: [SafetyMode; 3] = [SafetyMode::Ssm, SafetyMode::Pfl, SafetyMode::Off];

    pub fn named(name: &str) -> Option<SafetyMode> {
        SafetyMode::ALL.into_iter().find(|m| m.name() == name)
    }

    pub fn name(self) -> &'static str {
        match self {
            SafetyMode::Ssm => "ssm",
            SafetyMode::Pfl => "pfl",
            SafetyMode::Off => "off",
        }
    }
}

/// Which hand speed v_h speed and separation monitoring assumes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum HumanSpeed {
    /// ISO 13855's constant for hand and arm approach, 1.6 m/s.
    Iso,
    /// The tracked hand's speed, never below `human_speed_floor_mps`.
    Observed,
}

/// The scene's `[safety]` table. Every field has a default; the sources are in the comments.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SafetySpec {
    pub mode: SafetyMode,
    pub human_speed: HumanSpeed,
    /// Floor of the observed hand speed, m/s (a still hand may start moving at once).
    pub human_speed_floor_mps: f64,
    /// T_r: sensing, processing and the robot controller's cycle, seconds.
    pub reaction_time_s: f64,
    /// C: how far a body part reaches past where it is detected, metres. The hand proxy's
    /// radius is already the hand's extent; ISO 13855 gives C = 8 (d − 14) mm for a sensor of
    /// detection capability d mm.
    pub intrusion_m: f64,
    /// Z_d: the hand tracker's position uncertainty, metres.
    pub hand_uncertainty_m: f64,
    /// Z_r: the robot's position uncertainty (tracking error, encoders), metres.
    pub robot_uncertainty_m: f64,
    /// How long the override takes to rise from 0 to 1 once clear, seconds.
    pub resume_s: f64,
    /// PFL: the hand's transient contact force limit, N (ISO/TS 15066 Table A.2: 140 N
    /// quasi-static for the hand and fingers, twice that for a transient contact).
    pub hand_force_limit_n: f64,
    /// PFL: the hand's effective spring constant, N/m (Table A.2: 75 N/mm).
    pub hand_stiffness_n_per_m: f64,
    /// PFL: the hand's effective mass, kg (Table A.3: 0.6 kg).
    pub hand_mass_kg: f64,
}

impl Default for SafetySpec {
    fn default() -> SafetySpec {
        SafetySpec {
            mode: SafetyMode::Ssm,
            human_speed: HumanSpeed::Iso,
            human_speed_floor_mps: 0.2,
            reaction_time_s: 0.1,
            intrusion_m: 0.0,
            hand_uncertainty_m: 0.01,
            robot_uncertainty_m: 0.01,
            resume_s: 0.5,
            hand_force_limit_n: 280.0,
            hand_stiffness_n_per_m: 75_000.0,
            hand_mass_kg: 0.6,
        }
    }
}

/// A `[safety]` table that cannot be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SafetyError {
    #[error("[safety]: {0}")]
    Toml(String),
    #[error("[safety] {field} must be a finite number >= 0, got {value}")]
    Negative { field: &'static str, value: f64 },
    #[error("[safety] {field} must be a finite number > 0, got {value}")]
    NotPositive { field: &'static str, value: f64 },
}

impl SafetySpec {
    /// The `[safety]` table of a scene file (defaults when there is none).
    pub fn from_scene(text: &str) -> Result<SafetySpec, SafetyError> {
        #[derive(Deserialize)]
        struct File {
            #[serde(default)]
            safety: SafetySpec,
        }
        let file: File = toml::from_str(text).map_err(|e| SafetyError::Toml(e.to_string()))?;
        file.safety.validated()
    }

    fn validated(self) -> Result<SafetySpec, SafetyError> {
        let non_negative = [
            ("human_speed_floor_mps", self.human_speed_floor_mps),
            ("reaction_time_s", self.reaction_time_s),
            ("intrusion_m", self.intrusion_m),
            ("hand_uncertainty_m", self.hand_uncertainty_m),
            ("robot_uncertainty_m", self.robot_uncertainty_m),
        ];
        for (field, value) in non_negative {
            if !(value.is_finite() && value >= 0.0) {
                return Err(SafetyError::Negative { field, value });
            }
        }
        let positive = [
            ("resume_s", self.resume_s),
            ("hand_force_limit_n", self.hand_force_limit_n),
            ("hand_stiffness_n_per_m", self.hand_stiffness_n_per_m),
            ("hand_mass_kg", self.hand_mass_kg),
        ];
        for (field, value) in positive {
            if !(value.is_finite() && value > 0.0) {
                return Err(SafetyError::NotPositive { field, value });
            }
        }
        Ok(self)
    }

    /// The hand speed ISO 13855 assumes for hand and arm approach, m/s.
    pub const ISO_HAND_SPEED_MPS: f64 = 1.6;

    /// The peak force of a transient contact with the hand at relative speed `v` (m/s), for an
    /// arm of moving mass `arm_mass` (plus `payload`), kg: the energy ½ μ v² stored in the
    /// hand's spring, F = v √(μ k_H) (ISO/TS 15066 Annex A).
    pub fn transient_force(&self, v: f64, arm_mass: f64, payload: f64) -> f64 {
        let robot = arm_mass / 2.0 + payload;
        let mu = 1.0 / (1.0 / self.hand_mass_kg + 1.0 / robot.max(1e-6));
        v * (mu * self.hand_stiffness_n_per_m).sqrt()
    }

    /// PFL's cap on the relative speed for an arm of moving mass `arm_mass` kg (plus
    /// `payload` kg): F / √(μ k_H).
    pub fn pfl_speed_limit(&self, arm_mass: f64, payload: f64) -> f64 {
        let robot = arm_mass / 2.0 + payload;
        let mu = 1.0 / (1.0 / self.hand_mass_kg + 1.0 / robot.max(1e-6));
        self.hand_force_limit_n / (mu * self.hand_stiffness_n_per_m).sqrt()
    }
}

/// What the robot knows of itself that safety needs (its own geometry and plan; never the
/// world's truth about the hand).
pub trait RobotSelf {
    /// Whether an action is under way.
    fn busy(&self) -> bool;
    /// The distance from a ball at `center` of `radius` to the arm and what it carries, m.
    fn separation_from(&self, center: [f64; 3], radius: f64) -> f64;
    /// The fastest point speed the present segment reaches at full speed, m/s.
    fn full_speed_mps(&self) -> f64;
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

/// One step of the monitor's reasoning.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SafetyDecision {
    /// The separation the monitor measured (hand as seen), m: SSM only (PFL and off decide
    /// without it).
    pub separation_m: Option<f64>,
    /// S_p at the override chosen, m (0 outside SSM).
    pub protective_distance_m: f64,
    pub speed_override: f64,
    pub state: RobotState,
}

/// The monitor: seen hand samples in, the speed override out.
#[derive(Debug, Clone)]
pub struct SafetyMonitor {
    spec: SafetySpec,
    braking_s: f64,
    hand_radius_m: f64,
    arm_mass_kg: f64,
    k: f64,
    recent: VecDeque<(f64, [f64; 3])>,
}

/// The window of the hand-speed estimate, seconds.
const SPEED_WINDOW_S: f64 = 0.1;

impl SafetyMonitor {
    /// A monitor for an arm that brakes from top speed in `braking_s` and whose moving parts
    /// weigh `arm_mass_kg`, watching a hand of radius `hand_radius_m`.
    pub fn new(spec: SafetySpec, braking_s: f64, arm_mass_kg: f64, hand_radius_m: f64) -> Self {
        SafetyMonitor {
            spec,
            braking_s: braking_s.max(1e-3),
            hand_radius_m,
            arm_mass_kg,
            k: 1.0,
            recent: VecDeque::new(),
        }
    }

    /// The override for the coming step, from the hand sample `hand` (seen at time t) and
    /// the robot's knowledge of itself; `dt` is the step.
    pub fn decide(
        &mut self,
        t: f64,
        hand: [f64; 3],
        robot: &dyn RobotSelf,
        dt: f64,
    ) -> SafetyDecision {
        self.recent.push_back((t, hand));
        while self
            .recent
            .front()
            .is_some_and(|(s, _)| t - s > SPEED_WINDOW_S)
        {
            self.recent.pop_front();
        }
        let separation_m = (self.spec.mode == SafetyMode::Ssm)
            .then(|| robot.separation_from(hand, self.hand_radius_m));
        let (wanted, protective) = match self.spec.mode {
            SafetyMode::Off => (1.0, 0.0),
            SafetyMode::Pfl => {
                // The cap is on the closing speed: what the hand brings is taken off the arm's.
                let cap = self
                    .spec
                    .pfl_speed_limit(self.arm_mass_kg, robot.payload_kg());
                let arm_cap = (cap - slope_speed(&self.recent)).max(0.0);
                ((arm_cap / robot.full_speed_mps().max(1e-9)).min(1.0), 0.0)
            }
            SafetyMode::Ssm => {
                let sp = self.protective(robot.full_speed_mps());
                let k = sp.largest_override(separation_m.unwrap_or(f64::INFINITY));
                (k, sp.at(k))
            }
        };
        // The override falls no faster than the arm brakes, and rises over `resume_s`.
        let down = dt / self.braking_s;
        let up = dt / self.spec.resume_s;
        self.k = wanted.clamp(self.k - down, self.k + up).clamp(0.0, 1.0);
        let state = if !robot.busy() {
            RobotState::Idle
        } else if self.k <= 0.0 {
            RobotState::Stopped
        } else if self.k < 0.999 {
            RobotState::Slowed
        } else {
            RobotState::Moving
        };
        SafetyDecision {
            separation_m,
            protective_distance_m: protective,
            speed_override: self.k,
            state,
        }
    }

    /// The hand speed SSM assumes now, m/s.
    fn hand_speed(&self) -> f64 {
        match self.spec.human_speed {
            HumanSpeed::Iso => SafetySpec::ISO_HAND_SPEED_MPS,
            HumanSpeed::Observed => slope_speed(&self.recent).max(self.spec.human_speed_floor_mps),
        }
    }

    /// S_p as a function of the override, for a segment of full speed `full` (m/s) and the
    /// hand speed assumed now.
    pub fn protective(&self, full: f64) -> ProtectiveDistance {
        let s = &self.spec;
        let (tr, tb, vh) = (s.reaction_time_s, self.braking_s, self.hand_speed());
        // S_p(k) = vh (tr + k tb) + k full tr + k full k tb / 2 + C + Z_d + Z_r.
        ProtectiveDistance {
            a: full * tb / 2.0,
            b: vh * tb + full * tr,
            c: vh * tr + s.intrusion_m + s.hand_uncertainty_m + s.robot_uncertainty_m,
        }
    }
}

/// S_p(k) = a k² + b k + c: the protective separation distance at speed override k, metres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ProtectiveDistance {
    a: f64,
    b: f64,
    c: f64,
}

impl ProtectiveDistance {
    pub fn at(&self, k: f64) -> f64 {
        (self.a * k + self.b) * k + self.c
    }

    /// The largest k in [0, 1] with S_p(k) ≤ `separation` (0 when even a stopped arm is too
    /// close: a protective stop).
    pub fn largest_override(&self, separation: f64) -> f64 {
        let (a, b, c) = (self.a, self.b, self.c - separation);
        if c >= 0.0 {
            return 0.0;
        }
        let root = if a > 1e-12 {
            (-b + (b * b - 4.0 * a * c).sqrt()) / (2.0 * a)
        } else if b > 1e-12 {
            -c / b
        } else {
            1.0
        };
        root.clamp(0.0, 1.0)
    }
}

/// The speed of a least-squares line through the samples, m/s (0 with fewer than three).
fn slope_speed(samples: &VecDeque<(f64, [f64; 3])>) -> f64 {
    let n = samples.len();
    if n < 3 {
        return 0.0;
    }
    // Two passes: the means, then the (co)variances. (Each sum runs in sample order, from
    // −0.0 as `Iterator::sum` does.)
    let (mut t_sum, mut p_sum) = (-0.0, [-0.0; 3]);
    for (t, p) in samples {
        t_sum += t;
        for axis in 0..3 {
            p_sum[axis] += p[axis];
        }
    }
    let t_mean = t_sum / n as f64;
    let p_mean = p_sum.map(|s| s / n as f64);
    let (mut var, mut cov) = (-0.0, [-0.0; 3]);
    for (t, p) in samples {
        let dt = t - t_mean;
        var += dt.powi(2);
        for axis in 0..3 {
            cov[axis] += dt * (p[axis] - p_mean[axis]);
        }
    }
    if var <= 0.0 {
        return 0.0;
    }
    cov.iter().map(|c| (c / var).powi(2)).sum::<f64>().sqrt()
}

/// What really happened between the hand and the arm over an episode (from the truth, for
/// the result: it decides nothing).
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct SafetyTally {
    pub(crate) figures: SafetyReport,
    /// Per arm: whether the hand touched it, and whether it was stopped, at the last step.
    touching: Vec<bool>,
    stopped: Vec<bool>,
}

/// Below this speed the arm counts as standing still, m/s.
pub const STILL_MPS: f64 = 0.005;

impl SafetyTally {
    pub(crate) fn new(mode: SafetyMode, arms: usize) -> SafetyTally {
        SafetyTally {
            figures: SafetyReport {
                mode: mode.name(),
                min_separation_m: f64::INFINITY,
                protective_stops: 0,
                slowdown_s: 0.0,
                contacts_while_moving: 0,
                contacts_while_stopped: 0,
                max_contact_force_n: 0.0,
                min_arm_separation_m: None,
                arm_path_waits: 0,
            },
            touching: vec![false; arms],
            stopped: vec![false; arms],
        }
    }

    /// Books one step of arm `arm`: the true separation, the arm's fastest point speed, the
    /// contact force if the hand touched the arm, and the monitor's decision. Slow-down time
    /// adds up over the arms (arm-seconds).
    pub(crate) fn book(
        &mut self,
        arm: usize,
        dt: f64,
        separation_m: f64,
        robot_speed_mps: f64,
        contact_n: Option<f64>,
        decision: &SafetyDecision,
    ) {
        let f = &mut self.figures;
        f.min_separation_m = f.min_separation_m.min(separation_m);
        if decision.state != RobotState::Idle {
            f.slowdown_s += dt * (1.0 - decision.speed_override);
        }
        let stopped = decision.state == RobotState::Stopped;
        if stopped && !self.stopped[arm] {
            f.protective_stops += 1;
        }
        self.stopped[arm] = stopped;
        match contact_n {
            Some(force) => {
                f.max_contact_force_n = f.max_contact_force_n.max(force);
                if !self.touching[arm] {
                    if robot_speed_mps > STILL_MPS {
                        f.contacts_while_moving += 1;
                    } else {
                        f.contacts_while_stopped += 1;
                    }
                }
                self.touching[arm] = true;
            }
            None => self.touching[arm] = false,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_scene_table_parses_checks_and_defaults() {
        let d = SafetySpec::from_scene("[table]\nsize = [1, 1, 1]\n").unwrap();
        assert_eq!(d, SafetySpec::default());
        let s =
            SafetySpec::from_scene("[safety]\nmode = \"pfl\"\nhuman_speed = \"iso\"\n").unwrap();
        assert_eq!((s.mode, s.human_speed), (SafetyMode::Pfl, HumanSpeed::Iso));
        let e = SafetySpec::from_scene("[safety]\nreaction_time_s = -1\n").unwrap_err();
        assert!(e.to_string().contains("reaction_time_s"), "{e}");
        let e = SafetySpec::from_scene("[safety]\nmode = \"fast\"\n").unwrap_err();
        assert!(e.to_string().contains("[safety]"), "{e}");
    }

    /// A robot point moving along +x at k × `full`, toward a hand on the same line.
    struct LineRobot {
        x: f64,
        full: f64,
    }

    impl RobotSelf for LineRobot {
        fn busy(&self) -> bool {
            true
        }
        fn separation_from(&self, c: [f64; 3], radius: f64) -> f64 {
            (c[0] - self.x - radius).max(0.0)
        }
        fn full_speed_mps(&self) -> f64 {
            self.full
        }
        fn payload_kg(&self) -> f64 {
            0.0
        }
    }

    #[test]
    fn ssm_slows_stops_and_resumes_for_an_approaching_hand_and_keeps_s_above_s_p() {
        // The hand comes at the ISO speed from 1.5 m, waits 1 s, and goes back; the arm's
        // point moves toward it at k × 1 m/s. The monitor sees the hand with 1 cm of error.
        let spec = SafetySpec::default();
        let mut m = SafetyMonitor::new(spec.clone(), 0.5, 17.0, 0.04);
        let mut robot = LineRobot { x: 0.0, full: 1.0 };
        let dt = 1.0 / 240.0;
        let (mut states, mut worst) = (Vec::new(), f64::INFINITY);
        for i in 0..(6.0 / dt) as usize {
            let t = i as f64 * dt;
            let hand_x = if t < 0.6 {
                1.5 - 1.6 * t
            } else if t < 1.6 {
                1.5 - 1.6 * 0.6
            } else {
                (1.5 - 1.6 * 0.6 + 1.6 * (t - 1.6)).min(3.0)
            };
            let seen = [hand_x + 0.01 * (i as f64 * 0.7).sin(), 0.0, 0.0];
            let d = m.decide(t, seen, &robot, dt);
            // The true separation stays above S_p at the override the arm runs, less the
            // hand's measurement uncertainty Z_d that S_p holds for exactly this error.
            let true_gap = hand_x - robot.x - 0.04;
            robot.x += d.speed_override * robot.full * dt;
            worst = worst.min(true_gap - (d.protective_distance_m - spec.hand_uncertainty_m));
            states.push(d.state);
        }
        assert!(worst > -1e-3, "S fell {:.4} m below S_p", -worst);
        let first = |s: RobotState| states.iter().position(|x| *x == s);
        let slowed = first(RobotState::Slowed).expect("slows");
        let stopped = first(RobotState::Stopped).expect("stops");
        assert!(slowed < stopped);
        let resumed = states[stopped..]
            .iter()
            .position(|s| *s == RobotState::Moving)
            .expect("resumes when clear");
        assert!(resumed > 0);
        // Without monitoring the arm runs into the hand.
        let mut off = SafetyMonitor::new(
            SafetySpec {
                mode: SafetyMode::Off,
                ..spec
            },
            0.5,
            17.0,
            0.04,
        );
        let d = off.decide(0.0, [0.05, 0.0, 0.0], &LineRobot { x: 0.0, full: 1.0 }, dt);
        assert_eq!(d.speed_override, 1.0);
    }

    #[test]
    fn pfl_slows_only_an_arm_faster_than_its_cap() {
        let spec = SafetySpec {
            mode: SafetyMode::Pfl,
            ..SafetySpec::default()
        };
        let cap = spec.pfl_speed_limit(17.0, 0.0);
        let settle = |full: f64| {
            let mut m = SafetyMonitor::new(spec.clone(), 0.5, 17.0, 0.04);
            let robot = LineRobot { x: 0.0, full };
            let mut k = 1.0;
            for i in 0..480 {
                k = m
                    .decide(i as f64 / 240.0, [2.0, 0.0, 0.0], &robot, 1.0 / 240.0)
                    .speed_override;
            }
            k
        };
        assert_eq!(settle(0.5 * cap), 1.0);
        assert!((settle(2.0 * cap) - 0.5).abs() < 1e-9);
        // A hand coming at 0.5 m/s takes its speed off the arm's cap.
        let mut m = SafetyMonitor::new(spec.clone(), 0.5, 17.0, 0.04);
        let robot = LineRobot { x: 0.0, full: cap };
        let mut k = 1.0;
        for i in 0..480 {
            let t = i as f64 / 240.0;
            k = m
                .decide(t, [2.0 - 0.5 * t, 0.0, 0.0], &robot, 1.0 / 240.0)
                .speed_override;
        }
        assert!((k - (cap - 0.5) / cap).abs() < 1e-6, "{k}");
    }

    #[test]
    fn pfl_follows_iso_ts_15066_annex_a() {
        // A 20 kg arm (m_R = 10 kg) against the hand: μ = (1/0.6 + 1/10)⁻¹ = 0.566 kg, and
        // v = 280 / √(0.566 × 75000) = 1.36 m/s.
        let v = SafetySpec::default().pfl_speed_limit(20.0, 0.0);
        assert!((v - 1.359).abs() < 0.005, "{v}");
    }

    #[test]
    fn the_hand_speed_is_the_slope_of_the_samples() {
        let samples: VecDeque<(f64, [f64; 3])> = (0..24)
            .map(|i| {
                let t = i as f64 / 240.0;
                (t, [0.3 * t, -0.4 * t, 0.0])
            })
            .collect();
        assert!((slope_speed(&samples) - 0.5).abs() < 1e-9);
    }
}
