//! A movable joint of an arm as the simulation uses it: its multibody link, its kind, limits
//! and drive, and whether it moves the tool.

use rapier3d::prelude::JointAxis;

/// A movable joint of the arm.
#[derive(Debug, Clone)]
pub struct ArmJoint {
    pub name: String,
    /// The multibody link this joint moves.
    pub link_id: usize,
    pub prismatic: bool,
    pub lower: f32,
    pub upper: f32,
    pub max_velocity: f32,
    /// The URDF effort limit, N·m or N (unbounded when the URDF gives none).
    pub max_effort: f32,
    /// For a `<mimic>` joint: the joint it copies (index into `Arm::joints`), multiplier, offset.
    pub mimic: Option<(usize, f32, f32)>,
    /// Whether it moves the end effector (and so takes part in IK).
    pub moves_tool: bool,
}

impl ArmJoint {
    pub(crate) fn axis(&self) -> JointAxis {
        if self.prismatic {
            JointAxis::LinX
        } else {
            JointAxis::AngX
        }
    }
}
