//! Safety settings and the numbers of ISO/TS 15066 they use: the scene's `[safety]` table, the
//! body regions' limits (Annex A), and the reaction time the sensors and the controller make.
//!
//! The monitor that decides the speed override is in [`crate::monitor`]; what really happened
//! between the body and the arms (contacts and their forces) in [`crate::contact`].

use serde::Deserialize;
use tandem_sim::body::Region;

/// How the robot keeps the person safe.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SafetyMode {
    /// Speed and separation monitoring: stop before the person can be reached.
    Ssm,
    /// Power and force limiting: slow enough near each body region that a contact stays
    /// under that region's limit; any contact stops the arm.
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

/// The scene's `[safety]` table. Every field has a default; the sources are in the comments.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SafetySpec {
    pub mode: SafetyMode,
    /// v_h: the speed the person's body parts are assumed to approach at, m/s. ISO 13855
    /// (5.3.1) gives K = 2000 mm/s for an approach of the hands and arms within 500 mm of the
    /// hazard (1600 mm/s beyond); the simulated workers' hands stay below it (a test checks
    /// every step of every preset worker).
    pub human_speed_mps: f64,
    /// The speed the trunk and head are assumed to approach at, m/s: a seated worker leans,
    /// and the simulated body leans at most 0.5 m/s (`[human] lean_speed_mps`; a test checks
    /// that the assumption covers it).
    pub trunk_speed_mps: f64,
    /// The skeleton tracker: its frame rate, its latency (capture to delivery) and its noise
    /// on each keypoint coordinate (one standard deviation), m.
    pub tracker_hz: f64,
    pub tracker_latency_s: f64,
    pub tracker_noise_m: f64,
    /// The controller: how long an override takes from the monitor to the drives, s.
    pub command_delay_s: f64,
    /// C: how far a body part reaches past where it is detected, m. The capsules are the body
    /// parts' extent already.
    pub intrusion_m: f64,
    /// Z_d: the tracker's position uncertainty, m (four standard deviations by default).
    pub tracker_uncertainty_m: f64,
    /// Z_r: the robot's position uncertainty (tracking error, encoders), m.
    pub robot_uncertainty_m: f64,
    /// How long the override takes to rise from 0 to 1 once clear, s.
    pub resume_s: f64,
    /// After a contact stop, the arm resumes only once every body region is seen this far
    /// from it, m.
    pub release_m: f64,
    /// The robot's collision detection (joint torque monitoring) senses a contact force
    /// above this, N.
    pub contact_detection_n: f64,
    /// PFL: the person's own approach speed is the tracked one plus this margin, m/s.
    pub pfl_human_margin_mps: f64,
}

impl Default for SafetySpec {
    fn default() -> SafetySpec {
        SafetySpec {
            mode: SafetyMode::Pfl,
            human_speed_mps: SafetySpec::ISO_13855_HAND_SPEED_MPS,
            trunk_speed_mps: 0.5,
            tracker_hz: 30.0,
            tracker_latency_s: 0.05,
            tracker_noise_m: 0.005,
            command_delay_s: 0.0125,
            intrusion_m: 0.0,
            tracker_uncertainty_m: 0.02,
            robot_uncertainty_m: 0.01,
            resume_s: 0.5,
            release_m: 0.1,
            contact_detection_n: 25.0,
            pfl_human_margin_mps: 0.25,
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
    /// ISO 13855's approach speed of hands and arms within 500 mm, m/s.
    pub const ISO_13855_HAND_SPEED_MPS: f64 = 2.0;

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
            ("tracker_latency_s", self.tracker_latency_s),
            ("tracker_noise_m", self.tracker_noise_m),
            ("command_delay_s", self.command_delay_s),
            ("intrusion_m", self.intrusion_m),
            ("tracker_uncertainty_m", self.tracker_uncertainty_m),
            ("robot_uncertainty_m", self.robot_uncertainty_m),
            ("release_m", self.release_m),
            ("pfl_human_margin_mps", self.pfl_human_margin_mps),
        ];
        for (field, value) in non_negative {
            if !(value.is_finite() && value >= 0.0) {
                return Err(SafetyError::Negative { field, value });
            }
        }
        let positive = [
            ("human_speed_mps", self.human_speed_mps),
            ("trunk_speed_mps", self.trunk_speed_mps),
            ("tracker_hz", self.tracker_hz),
            ("resume_s", self.resume_s),
            ("contact_detection_n", self.contact_detection_n),
        ];
        for (field, value) in positive {
            if !(value.is_finite() && value > 0.0) {
                return Err(SafetyError::NotPositive { field, value });
            }
        }
        Ok(self)
    }

    /// v_h for a body region, m/s.
    pub fn approach_speed(&self, region: Region) -> f64 {
        match region {
            Region::Chest | Region::Head => self.trunk_speed_mps,
            _ => self.human_speed_mps,
        }
    }

    /// T_r: the oldest a tracker frame can be when the monitor decides (one frame interval
    /// plus the latency), plus the command's way to the drives, s.
    pub fn reaction_time_s(&self) -> f64 {
        1.0 / self.tracker_hz + self.tracker_latency_s + self.command_delay_s
    }
}

/// A body region's limits and biomechanics (ISO/TS 15066 Table A.2: the region's
/// quasi-static force limit and effective spring constant; Table A.3: its effective mass).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RegionLimits {
    pub quasi_static_n: f64,
    pub stiffness_n_per_m: f64,
    pub mass_kg: f64,
    /// Whether a transient contact may reach twice the quasi-static limit (Table A.2). The
    /// specification does not allow transient contact with the skull, forehead or face:
    /// Tandem holds the head to the quasi-static limit of the skull in every contact.
    pub transient_doubles: bool,
}

/// The kind of a contact.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ContactKind {
    /// The body part is free to recoil.
    Transient,
    /// The body part is caught between the arm and the table.
    Clamped,
}

impl RegionLimits {
    pub fn of(region: Region) -> RegionLimits {
        let (quasi_static_n, k_n_per_mm, mass_kg, transient_doubles) = match region {
            Region::Hand => (140.0, 75.0, 0.6, true),
            Region::LowerArm => (160.0, 40.0, 2.0, true),
            Region::UpperArm => (150.0, 30.0, 3.0, true),
            Region::Chest => (140.0, 25.0, 40.0, true),
            Region::Head => (130.0, 150.0, 4.4, false),
        };
        RegionLimits {
            quasi_static_n,
            stiffness_n_per_m: k_n_per_mm * 1000.0,
            mass_kg,
            transient_doubles,
        }
    }

    /// The force limit of a contact of this kind, N.
    pub fn limit_n(&self, kind: ContactKind) -> f64 {
        match kind {
            ContactKind::Transient if self.transient_doubles => 2.0 * self.quasi_static_n,
            _ => self.quasi_static_n,
        }
    }

    /// The mass the contact's spring works against, kg: the reduced mass of the region and the
    /// robot for a transient contact; the robot's alone when the region cannot recoil.
    pub fn contact_mass(&self, kind: ContactKind, robot_kg: f64) -> f64 {
        match kind {
            ContactKind::Transient => 1.0 / (1.0 / self.mass_kg + 1.0 / robot_kg.max(1e-6)),
            ContactKind::Clamped => robot_kg.max(1e-6),
        }
    }

    /// The highest relative speed at which a contact of this kind stays under its limit,
    /// m/s (Annex A: all the kinetic energy ½ μ v² stored in the region's spring, F²/(2k)).
    pub fn permissible_speed(&self, kind: ContactKind, robot_kg: f64) -> f64 {
        self.limit_n(kind) / (self.contact_mass(kind, robot_kg) * self.stiffness_n_per_m).sqrt()
    }
}

/// The robot's effective mass in a contact, kg: M/2 + payload (ISO/TS 15066 A.3.2 allows it
/// for an arm of moving mass M).
pub fn robot_effective_mass(moving_mass_kg: f64, payload_kg: f64) -> f64 {
    moving_mass_kg / 2.0 + payload_kg
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_scene_table_parses_checks_and_defaults() {
        let d = SafetySpec::from_scene("[table]\nsize = [1, 1, 1]\n").unwrap();
        assert_eq!(d, SafetySpec::default());
        let s = SafetySpec::from_scene("[safety]\nmode = \"ssm\"\n").unwrap();
        assert_eq!(s.mode, SafetyMode::Ssm);
        let e = SafetySpec::from_scene("[safety]\ncommand_delay_s = -1\n").unwrap_err();
        assert!(e.to_string().contains("command_delay_s"), "{e}");
        let e = SafetySpec::from_scene("[safety]\nmode = \"fast\"\n").unwrap_err();
        assert!(e.to_string().contains("[safety]"), "{e}");
        // T_r is what the sensors and the controller make of it.
        assert!((d.reaction_time_s() - (1.0 / 30.0 + 0.05 + 0.0125)).abs() < 1e-12);
    }

    #[test]
    fn the_permissible_speeds_follow_annex_a() {
        // A UR5-like arm, 18 kg moving: m_R = 9 kg. Hand, transient: μ = (1/0.6 + 1/9)⁻¹ =
        // 0.5625 kg, v = 280 / √(0.5625 × 75000) = 1.363 m/s.
        let hand = RegionLimits::of(Region::Hand);
        let m_r = robot_effective_mass(18.0, 0.0);
        let v = hand.permissible_speed(ContactKind::Transient, m_r);
        assert!((v - 1.363).abs() < 0.001, "{v}");
        // Clamped, the hand gets the quasi-static 140 N against the robot's 9 kg.
        let c = hand.permissible_speed(ContactKind::Clamped, m_r);
        assert!((c - 140.0 / (9.0f64 * 75000.0).sqrt()).abs() < 1e-9, "{c}");
        // The head is held to its quasi-static limit in a transient contact too.
        let head = RegionLimits::of(Region::Head);
        assert_eq!(head.limit_n(ContactKind::Transient), 130.0);
        assert_eq!(
            RegionLimits::of(Region::Chest).limit_n(ContactKind::Transient),
            280.0
        );
    }
}
