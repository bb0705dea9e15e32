//! Lumping: a link a fixed joint attaches rides on its parent's rigid body.
//!
//! A URDF names many frames that never move relative to their parents: `world`, `base`,
//! `tool0`, a flange, a gripper housing. As links of a reduced-coordinate multibody each costs
//! the solver a body every substep (its Jacobian, its share of the mass matrix) while adding no
//! degree of freedom. Merged into the link above them (their inertia added to it, their
//! geometry attached to it at their frame), the dynamics are the same, exactly: a fixed joint in
//! reduced coordinates is already a rigid attachment. Gazebo lumps fixed joints the same way.

use rapier3d::prelude::*;

use crate::robot::urdf_pose;

/// Which body carries each link of a description, and the description rapier builds.
#[derive(Debug, Clone)]
pub(crate) struct Lumped {
    /// The links that keep a body (in file order), without geometry or inertia, and the
    /// movable joints, each re-attached to the body its parent rides on.
    pub bare: urdf_rs::Robot,
    /// For every link of the original, in file order: the index in `bare.links` of the body
    /// that carries it, and the link's frame in that body's frame.
    pub carrier: Vec<(usize, Pose)>,
}

/// Lumps every fixed joint of `urdf`: see the module's documentation.
pub(crate) fn lump(urdf: &urdf_rs::Robot) -> Lumped {
    let index = |name: &str| urdf.links.iter().position(|l| l.name == name);
    // The joint that attaches each link to its parent, if any.
    let mut attach: Vec<Option<&urdf_rs::Joint>> = vec![None; urdf.links.len()];
    for j in &urdf.joints {
        if let Some(c) = index(&j.child.link) {
            attach[c] = Some(j);
        }
    }
    // Walk up from each link over fixed joints to the first link that keeps its body.
    // The walk is bounded by the link count (a valid description has no cycles).
    let mut top = Vec::with_capacity(urdf.links.len());
    for start in 0..urdf.links.len() {
        let (mut at, mut frame) = (start, Pose::IDENTITY);
        for _ in 0..urdf.links.len() {
            let Some(j) = attach[at].filter(|j| matches!(j.joint_type, urdf_rs::JointType::Fixed))
            else {
                break;
            };
            let Some(parent) = index(&j.parent.link) else {
                break;
            };
            frame = urdf_pose(&j.origin) * frame;
            at = parent;
        }
        top.push((at, frame));
    }
    let kept: Vec<usize> = (0..urdf.links.len()).filter(|&i| top[i].0 == i).collect();
    let slot = |i: usize| kept.iter().position(|&k| k == i).unwrap_or(0);
    let carrier = top.iter().map(|&(at, frame)| (slot(at), frame)).collect();

    let mut bare = urdf.clone();
    bare.links = kept
        .iter()
        .map(|&i| urdf_rs::Link {
            name: urdf.links[i].name.clone(),
            inertial: urdf_rs::Inertial::default(),
            visual: Vec::new(),
            collision: Vec::new(),
        })
        .collect();
    bare.joints = urdf
        .joints
        .iter()
        .filter(|j| !matches!(j.joint_type, urdf_rs::JointType::Fixed))
        .map(|j| {
            let mut j = j.clone();
            if let Some(p) = index(&j.parent.link) {
                let (at, frame) = top[p];
                j.parent.link = urdf.links[at].name.clone();
                if frame != Pose::IDENTITY {
                    j.origin = to_urdf_pose(&(frame * urdf_pose(&j.origin)));
                }
            }
            j
        })
        .collect();
    Lumped { bare, carrier }
}

/// A pose as a URDF `<origin>` (xyz, fixed-axis roll–pitch–yaw).
fn to_urdf_pose(p: &Pose) -> urdf_rs::Pose {
    let (yaw, pitch, roll) = p.rotation.to_euler(rapier3d::math::glamx::EulerRot::ZYX);
    let t = p.translation;
    urdf_rs::Pose {
        xyz: urdf_rs::Vec3([t.x as f64, t.y as f64, t.z as f64]),
        rpy: urdf_rs::Vec3([roll as f64, pitch as f64, yaw as f64]),
    }
}

/// The mass properties of a URDF `<inertial>` in its link's frame (none for a zero mass).
pub(crate) fn inertial_mass(inertial: &urdf_rs::Inertial) -> Option<MassProperties> {
    if inertial.mass.value <= 0.0 {
        return None;
    }
    let i = &inertial.inertia;
    let tensor = [
        [i.ixx, i.ixy, i.ixz],
        [i.ixy, i.iyy, i.iyz],
        [i.ixz, i.iyz, i.izz],
    ]
    .map(|row| row.map(|v| v as f32));
    let local = MassProperties::with_inertia_matrix(
        Vector::ZERO,
        inertial.mass.value as f32,
        rapier3d::math::glamx::Mat3::from_cols_array_2d(&tensor),
    );
    // The tensor is given in the inertial frame, which `origin` places in the link's.
    Some(local.transform_by(&urdf_pose(&inertial.origin)))
}
