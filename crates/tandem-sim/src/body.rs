//! The worker as a body: hand, lower arm, upper arm, chest and head as capsules, posed from
//! where the hand is.
//!
//! The worker sits (or stands) with its working shoulder at `[human] shoulder`. The arm is two
//! links, shoulder–elbow and elbow–hand; the elbow follows from the hand by two-link inverse
//! kinematics, on the circle of elbows that reach it at the point nearest a natural swivel (the
//! elbow hanging down and a little out, as it does when a seated person reaches across a desk).
//! A hand beyond the arm's reach makes the upper body lean toward it (shoulder, neck and head
//! move together; the pelvis stays on the seat), up to [`BodySpec::max_lean_m`]; beyond that the
//! lower arm stretches, so the capsules always join the hand to the body.
//!
//! The regions are those ISO/TS 15066 Table A.2 gives limits for: hands and fingers, lower arm
//! and wrist, upper arm and elbow, chest, skull and forehead.

use rapier3d::prelude::Vector;
use serde::Deserialize;

use crate::capsule::Capsule;

/// A body region of ISO/TS 15066 Table A.2.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Region {
    Hand,
    LowerArm,
    UpperArm,
    Chest,
    Head,
}

impl Region {
    pub const ALL: [Region; 5] = [
        Region::Hand,
        Region::LowerArm,
        Region::UpperArm,
        Region::Chest,
        Region::Head,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Region::Hand => "hand",
            Region::LowerArm => "lower_arm",
            Region::UpperArm => "upper_arm",
            Region::Chest => "chest",
            Region::Head => "head",
        }
    }

    pub fn index(self) -> usize {
        self as usize
    }
}

/// The body's dimensions, from the scene's `[human]` table (the defaults are a seated adult's,
/// roughly the 50th percentile of DIN 33402-2: upper arm 0.30 m, elbow to the palm's centre
/// 0.33 m).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(default)]
pub struct BodySpec {
    /// The working shoulder's joint centre, m. `None`: 15 cm to the right of, 20 cm behind
    /// and 20 cm above the hand's rest (a person seated at the desk, resting the hand there).
    pub shoulder: Option<[f64; 3]>,
    pub upper_arm_m: f64,
    pub forearm_m: f64,
    /// The shoulder's offset from the neck's base, toward the working side, m.
    pub shoulder_width_m: f64,
    /// Neck base to pelvis, m (a seated torso).
    pub torso_m: f64,
    /// The head's centre above the neck's base, m.
    pub head_height_m: f64,
    pub lower_arm_radius_m: f64,
    pub upper_arm_radius_m: f64,
    pub chest_radius_m: f64,
    pub head_radius_m: f64,
    /// The farthest the upper body leans toward a hand out of reach, m, and the fastest it
    /// leans, m/s (a seated trunk leans and straightens slowly: the hand gets ahead of it, and
    /// the lower arm reaches the rest of the way).
    pub max_lean_m: f64,
    pub lean_speed_mps: f64,
    /// The table's half extents in x and y (its top at z = 0), from the scene: an elbow over
    /// the table stays above it.
    #[serde(skip)]
    pub table_half_m: [f64; 2],
}

impl Default for BodySpec {
    fn default() -> BodySpec {
        BodySpec {
            shoulder: None,
            upper_arm_m: 0.30,
            forearm_m: 0.33,
            shoulder_width_m: 0.18,
            torso_m: 0.50,
            head_height_m: 0.22,
            lower_arm_radius_m: 0.045,
            upper_arm_radius_m: 0.055,
            chest_radius_m: 0.16,
            head_radius_m: 0.11,
            max_lean_m: 0.6,
            lean_speed_mps: 0.5,
            table_half_m: [0.0, 0.0],
        }
    }
}

/// The fastest an elbow moves, m/s (under ISO 13855's 2.0 m/s for hands and arms).
pub const ELBOW_SPEED_MPS: f32 = 1.9;

/// The body's keypoints, as a skeleton tracker names them, m.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Keypoints {
    pub hand: Vector,
    pub elbow: Vector,
    pub shoulder: Vector,
    pub neck: Vector,
    pub head: Vector,
    pub pelvis: Vector,
}

impl Keypoints {
    pub const COUNT: usize = 6;

    pub fn to_array(&self) -> [Vector; Keypoints::COUNT] {
        [
            self.hand,
            self.elbow,
            self.shoulder,
            self.neck,
            self.head,
            self.pelvis,
        ]
    }

    pub fn from_array(p: [Vector; Keypoints::COUNT]) -> Keypoints {
        Keypoints {
            hand: p[0],
            elbow: p[1],
            shoulder: p[2],
            neck: p[3],
            head: p[4],
            pelvis: p[5],
        }
    }

    /// Each region as a capsule (the hand a ball of `hand_radius`, the head a ball).
    pub fn capsules(&self, spec: &BodySpec, hand_radius: f32) -> [(Region, Capsule); 5] {
        let capsule = |a: Vector, b: Vector, r: f64| Capsule {
            a,
            b,
            radius: r as f32,
        };
        [
            (
                Region::Hand,
                capsule(self.hand, self.hand, hand_radius as f64),
            ),
            (
                Region::LowerArm,
                capsule(self.elbow, self.hand, spec.lower_arm_radius_m),
            ),
            (
                Region::UpperArm,
                capsule(self.shoulder, self.elbow, spec.upper_arm_radius_m),
            ),
            (
                Region::Chest,
                capsule(self.pelvis, self.neck, spec.chest_radius_m),
            ),
            (
                Region::Head,
                capsule(self.head, self.head, spec.head_radius_m),
            ),
        ]
    }
}

fn v(a: [f64; 3]) -> Vector {
    Vector::new(a[0] as f32, a[1] as f32, a[2] as f32)
}

impl BodySpec {
    /// The shoulder at rest, for a hand resting at `hand_rest`.
    pub fn rest_shoulder(&self, hand_rest: [f64; 3]) -> Vector {
        match self.shoulder {
            Some(s) => v(s),
            None => v(hand_rest) + Vector::new(0.15, -0.20, 0.20),
        }
    }

    /// Checks the numbers, naming the field.
    pub fn check(&self) -> Result<(), String> {
        let positive = [
            ("upper_arm_m", self.upper_arm_m),
            ("forearm_m", self.forearm_m),
            ("torso_m", self.torso_m),
            ("head_height_m", self.head_height_m),
            ("lower_arm_radius_m", self.lower_arm_radius_m),
            ("upper_arm_radius_m", self.upper_arm_radius_m),
            ("chest_radius_m", self.chest_radius_m),
            ("head_radius_m", self.head_radius_m),
        ];
        for (field, value) in positive {
            if !(value.is_finite() && value > 0.0) {
                return Err(format!("[human] {field} must be a number > 0, got {value}"));
            }
        }
        for (field, value) in [
            ("shoulder_width_m", self.shoulder_width_m),
            ("max_lean_m", self.max_lean_m),
            ("lean_speed_mps", self.lean_speed_mps),
        ] {
            if !(value.is_finite() && value >= 0.0) {
                return Err(format!(
                    "[human] {field} must be a number >= 0, got {value}"
                ));
            }
        }
        if let Some(s) = self.shoulder {
            if s.iter().any(|x| !x.is_finite()) {
                return Err(format!(
                    "[human] shoulder must be finite numbers, got {s:?}"
                ));
            }
        }
        Ok(())
    }

    /// The lean that would bring a hand at `hand` within the reach of a shoulder at rest at
    /// `shoulder` (zero within reach), m.
    pub fn wanted_lean(&self, shoulder: Vector, hand: Vector) -> Vector {
        let reach = (self.upper_arm_m + self.forearm_m) as f32;
        let to_hand = hand - shoulder;
        let d = to_hand.length();
        let lean = (d - 0.999 * reach).clamp(0.0, self.max_lean_m as f32);
        if d > 1e-6 {
            to_hand / d * lean
        } else {
            Vector::ZERO
        }
    }

    /// The lean moved from `lean` toward `wanted` by at most `dt` of the lean speed.
    pub fn lean_toward(&self, lean: Vector, wanted: Vector, dt: f32) -> Vector {
        step_toward(lean, wanted, self.lean_speed_mps as f32 * dt)
    }

    /// The body posed for the hand at `hand` with its upper body leant by `lean` from the
    /// shoulder at rest at `shoulder` (shoulder, neck and head move with the lean; the
    /// pelvis stays on the seat).
    pub fn pose(&self, shoulder: Vector, lean: Vector, hand: Vector) -> Keypoints {
        let (l1, l2) = (self.upper_arm_m as f32, self.forearm_m as f32);
        let s = shoulder + lean;
        let neck = shoulder - Vector::X * self.shoulder_width_m as f32 + lean;
        let head = neck + Vector::Z * self.head_height_m as f32;
        let pelvis =
            shoulder - Vector::X * self.shoulder_width_m as f32 - Vector::Z * self.torso_m as f32;
        Keypoints {
            hand,
            elbow: elbow(s, hand, l1, l2, |p| {
                self.inside_table(p, self.lower_arm_radius_m)
            }),
            shoulder: s,
            neck,
            head,
            pelvis,
        }
    }

    /// Whether a ball of `radius` at `p` would reach into the table (over it, and lower than
    /// its radius above the top).
    pub fn inside_table(&self, p: Vector, radius: f64) -> bool {
        let [hx, hy] = self.table_half_m;
        (p.x as f64).abs() <= hx && (p.y as f64).abs() <= hy && (p.z as f64) < radius
    }

    /// Whether a point is over the table.
    pub fn over_table(&self, p: Vector) -> bool {
        let [hx, hy] = self.table_half_m;
        (p.x as f64).abs() <= hx && (p.y as f64).abs() <= hy
    }

    /// The elbow moved from `elbow` toward where the arm's inverse kinematics puts it
    /// (`wanted`), by at most [`ELBOW_SPEED_MPS`] × `dt`: an elbow does not jump where the
    /// swivel turns it out of the table or the hand passes below the shoulder.
    pub fn follow_elbow(&self, elbow: Vector, wanted: Vector, dt: f32) -> Vector {
        step_toward(elbow, wanted, ELBOW_SPEED_MPS * dt)
    }

    /// The body at rest with the hand at `hand`: leant as far as the hand needs.
    pub fn pose_settled(&self, shoulder: Vector, hand: Vector) -> Keypoints {
        self.pose(shoulder, self.wanted_lean(shoulder, hand), hand)
    }
}

/// `from` moved toward `to` by at most `most`.
fn step_toward(from: Vector, to: Vector, most: f32) -> Vector {
    let step = to - from;
    if step.length() <= most {
        to
    } else {
        from + step.normalize() * most
    }
}

/// The elbow of a two-link arm from `s` to `h` (links `l1`, `l2`): on the circle of elbows that
/// reach h, the point nearest the natural swivel (down and out, +x being the working side),
/// turned up as far as it takes to keep it out of the table (`blocked`). A hand beyond reach
/// gets the elbow on the line to it, `l1` from the shoulder.
fn elbow(s: Vector, h: Vector, l1: f32, l2: f32, blocked: impl Fn(Vector) -> bool) -> Vector {
    let to_hand = h - s;
    let d = to_hand.length();
    if d < 1e-6 {
        return s - Vector::Z * l1;
    }
    let axis = to_hand / d;
    let d = d.clamp((l1 - l2).abs() + 1e-4, l1 + l2);
    // Along the axis to the elbow's circle, and its radius.
    let along = (l1 * l1 - l2 * l2 + d * d) / (2.0 * d);
    let radius = (l1 * l1 - along * along).max(0.0).sqrt();
    let natural = Vector::new(0.35, 0.0, -1.0);
    let mut w = natural - axis * natural.dot(axis);
    if w.length() < 1e-4 {
        // The hand straight below the shoulder: swivel outward.
        w = Vector::X - axis * axis.x;
    }
    let (w, u) = (w.normalize(), axis.cross(w.normalize()));
    let centre = s + axis * along;
    // Swivel up from the natural elbow, both ways, in steps of 15°, until it clears.
    for step in 0..=12 {
        for sign in [1.0f32, -1.0] {
            let angle = sign * step as f32 * std::f32::consts::PI / 12.0;
            let e = centre + (w * angle.cos() + u * angle.sin()) * radius;
            if !blocked(e) {
                return e;
            }
        }
    }
    centre + w * radius
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_elbow_over_the_table_stays_above_it() {
        let spec = BodySpec {
            table_half_m: [0.7, 0.5],
            ..BodySpec::default()
        };
        let s = Vector::new(0.05, -0.62, 0.30);
        for hand in [Vector::new(0.1, -0.1, 0.05), Vector::new(-0.2, 0.0, 0.05)] {
            let k = spec.pose_settled(s, hand);
            assert!(
                !spec.inside_table(k.elbow, spec.lower_arm_radius_m),
                "{:?}",
                k.elbow
            );
            assert!(((k.elbow - k.shoulder).length() - 0.30).abs() < 1e-3);
        }
    }

    #[test]
    fn the_arm_keeps_its_lengths_and_the_elbow_hangs() {
        let spec = BodySpec::default();
        let s = Vector::new(0.05, -0.62, 0.30);
        for hand in [
            Vector::new(-0.1, -0.42, 0.1),
            Vector::new(0.2, -0.3, 0.05),
            Vector::new(-0.3, -0.2, 0.05),
        ] {
            let k = spec.pose_settled(s, hand);
            assert!((k.shoulder - s).length() < 1e-6, "no lean within reach");
            assert!(((k.elbow - k.shoulder).length() - 0.30).abs() < 1e-4);
            assert!(((k.hand - k.elbow).length() - 0.33).abs() < 1e-4);
            // The elbow hangs below the line from shoulder to hand.
            let mid = (k.shoulder + k.hand) / 2.0;
            assert!(k.elbow.z < mid.z, "{:?}", k.elbow);
        }
    }

    #[test]
    fn a_hand_out_of_reach_makes_the_body_lean_and_the_capsules_join() {
        let spec = BodySpec::default();
        let s = Vector::new(0.05, -0.62, 0.30);
        let hand = Vector::new(0.34, 0.24, 0.08);
        let k = spec.pose_settled(s, hand);
        assert!(k.shoulder.y > s.y + 0.2, "leans forward: {:?}", k.shoulder);
        assert!(((k.elbow - k.shoulder).length() - 0.30).abs() < 1e-3);
        assert!(((k.hand - k.elbow).length() - 0.33).abs() < 1e-3);
        let rest = spec.pose_settled(s, Vector::new(-0.1, -0.42, 0.1));
        assert_eq!(k.pelvis, rest.pelvis, "the pelvis stays on the seat");
        let c = k.capsules(&spec, 0.04);
        assert_eq!(c[1].1.b, hand);
        assert_eq!(c[1].1.a, c[2].1.b, "lower and upper arm meet at the elbow");
        // Leaning takes time: a step's lean is at most the lean speed's worth.
        let dt = 1.0 / 240.0;
        let first = spec.lean_toward(Vector::ZERO, spec.wanted_lean(s, hand), dt);
        assert!((first.length() - 0.5 * dt).abs() < 1e-6);
        let k = spec.pose(s, first, hand);
        assert!(
            (k.hand - k.elbow).length() > 0.33 + 0.1,
            "the lower arm reaches the rest"
        );
    }
}
