//! The arm in the world: its joints, motors, forward and inverse kinematics.

use std::f32::consts::PI;
use std::path::Path;

use rand::rngs::ChaCha8Rng;
use rand::{RngExt, SeedableRng};

use rapier3d::prelude::*;
use rapier3d_urdf::{UrdfLoaderOptions, UrdfMultibodyOptions, UrdfRobot};

pub use crate::joint::ArmJoint;
use crate::robot::{RobotError, RobotModel};
use crate::scene::RobotSpec;

/// A robot that cannot be put into the scene as the scene asks.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ArmError {
    #[error(transparent)]
    Robot(#[from] RobotError),
    #[error(
        "robot.home has {got} angles; give one per independent joint of the arm ({}), \
         optionally followed by the gripper's ({}); mimic joints follow their leader",
        .arm.join(", "),
        if .gripper.is_empty() { "none".to_string() } else { .gripper.join(", ") }
    )]
    Home {
        arm: Vec<String>,
        gripper: Vec<String>,
        got: usize,
    },
    #[error("robot.end_effector `{0}` is not a link moved by the arm's joints")]
    EndEffector(String),
}

/// Motor gains (acceleration-based: independent of the links' masses): a critically damped
/// tracking loop of about 8 Hz.
const STIFFNESS: f32 = 2500.0;
const DAMPING: f32 = 100.0;
/// Velocity limit for joints whose URDF gives none, rad/s or m/s.
pub const DEFAULT_VELOCITY: f32 = 1.0;
/// Mass of a body that nothing gives mass to (no link it carries has `<inertial>` or
/// collision geometry), kg.
pub const EMPTY_LINK_MASS: f32 = 0.01;
/// Density that gives mass to links without `<inertial>` from their collision geometry, kg/m³.
pub const LINK_DENSITY: f32 = 1000.0;

/// Why a tool pose cannot be reached.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Unreachable {
    /// How far the best solution leaves the tool from the target, metres (for a target out
    /// of reach: at least this far, by the reach bound).
    pub position_error: f32,
    /// And its tilt from pointing straight down, radians.
    pub tilt_error: f32,
    /// Why: beyond the arm's reach, not found within it, or the waypoint's own reason.
    pub why: Why,
}

/// What kind of miss an [`Unreachable`] is.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Why {
    /// No joint positions at all could put the tool there.
    OutOfReach(OutOfReach),
    /// Within reach, the search found no joint positions.
    NotFound,
    /// Joint positions exist, but the move there takes the tool below the surface.
    DipsBelowSurface,
    /// There is nothing to aim at: the robot has not seen the object.
    NotSeen,
}

/// A target farther from the arm's first joint than the arm can ever reach.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OutOfReach {
    /// From the first joint's origin to the target, metres.
    pub distance: f32,
    /// The most the tool can be from there: the sum of the distances between successive joint
    /// origins and on to the tool, plus every prismatic joint's travel.
    pub reach: f32,
}

impl std::fmt::Display for Unreachable {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.why {
            Why::OutOfReach(o) => write!(
                f,
                "out of reach ({:.3} m from the first joint; the arm reaches {:.3} m at most)",
                o.distance, o.reach
            ),
            Why::NotFound => write!(
                f,
                "not found within reach (best {:.3} m off, tilted {:.2} rad)",
                self.position_error, self.tilt_error
            ),
            Why::DipsBelowSurface => {
                write!(f, "unreachable: the move there dips below the surface")
            }
            Why::NotSeen => write!(f, "unreachable: the object has not been seen"),
        }
    }
}

/// The collision groups of the arm's and the hand's colliders: they touch nothing (their
/// clearance is measured by distance queries, not by the narrow phase).
pub(crate) fn no_contact() -> InteractionGroups {
    InteractionGroups::new(Group::NONE, Group::NONE, InteractionTestMode::And)
}

/// Random starts IK tries when its structured ones (the seed, the home pose and its headings)
/// all fail.
pub const RANDOM_RESTARTS: usize = 24;

/// How far a tool pose's z axis is from pointing straight down, radians.
pub fn tilt(tool: &Pose) -> f32 {
    (tool.rotation * Vector::Z)
        .dot(-Vector::Z)
        .clamp(-1.0, 1.0)
        .acos()
}

/// A configuration whose tool points farther than this from straight down is not projected
/// into a benchmark target ([`Arm::tool_down_targets`]).
pub const MAX_SAMPLED_TILT: f32 = 0.5;

/// An IK solution within this of its seed in every joint (rad or m) is taken without looking
/// for a nearer one.
pub const NEAR_SEED: f32 = 0.5;

/// The largest change of any joint between `a` and `b` (rad or m).
pub fn largest_change(a: &[f32], b: &[f32]) -> f32 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f32::max)
}

/// Tolerances of an IK solution.
pub const IK_POSITION_TOLERANCE: f32 = 0.003;
pub const IK_TILT_TOLERANCE: f32 = 0.03;

#[derive(Debug, Clone)]
pub struct Arm {
    pub name: String,
    pub multibody: MultibodyIndex,
    /// The rigid body that carries each URDF link, in file order: a link a fixed joint
    /// attaches rides on its parent's body (see `crate::lump`).
    pub links: Vec<RigidBodyHandle>,
    /// Each URDF link's frame in the frame of the body that carries it.
    pub link_frames: Vec<Pose>,
    pub colliders: Vec<ColliderHandle>,
    /// Each collider's bounding sphere in its own frame (for speeds and distance culling).
    pub local_spheres: Vec<rapier3d::parry::bounding_volume::BoundingSphere>,
    /// The capsule around each collider, in its link's frame (for cheap distance bounds).
    pub local_capsules: Vec<crate::capsule::Capsule>,
    /// Each collider's hull with its vertex graph, where it is a convex hull (for the exact
    /// distance from the hand, [`crate::hull`]).
    pub hulls: Vec<Option<std::sync::Arc<crate::hull::ClimbingHull>>>,
    /// Movable joints, in file order.
    pub joints: Vec<ArmJoint>,
    pub ee_body: RigidBodyHandle,
    pub ee_link: usize,
    /// The tool centre point in the frame of the end effector's body.
    pub tool_offset: Pose,
    pub max_acceleration: f32,
    pub speed_scale: f32,
    /// The home configuration (every movable joint), a fallback starting point for IK.
    pub home: Vec<f32>,
    /// The gravity torque each joint's motor carries (feed-forward), from the last step.
    pub gravity_torque: Vec<f32>,
    /// The tracking loop's integral correction per joint, rad (see `track`).
    pub integral: Vec<f32>,
    /// The suction gripper: its holding force (N) and the cup's friction coefficient.
    pub grasp_force_n: f32,
    pub grasp_friction: f32,
}

/// The full joint vector of a scene's `robot.home`, which lists the arm's independent joints
/// (those that move the tool), optionally followed by the gripper's; an omitted gripper joint
/// sits at its lower limit (0 when unbounded), and mimic joints follow their leader. Empty:
/// every joint at 0 (or its lower limit when 0 is outside its range).
fn expand_home(joints: &[ArmJoint], given: &[f64]) -> Result<Vec<f32>, ArmError> {
    let independent = |tool: bool| -> Vec<usize> {
        (0..joints.len())
            .filter(|&k| joints[k].mimic.is_none() && joints[k].moves_tool == tool)
            .collect()
    };
    let (arm, gripper) = (independent(true), independent(false));
    let rest = |j: &ArmJoint| {
        if j.lower.is_finite() && j.lower > 0.0 || j.upper.is_finite() && j.upper < 0.0 {
            j.lower
        } else {
            0.0
        }
    };
    let mut q: Vec<f32> = joints.iter().map(rest).collect();
    if !given.is_empty() {
        if given.len() != arm.len() && given.len() != arm.len() + gripper.len() {
            let names = |ks: &[usize]| ks.iter().map(|&k| joints[k].name.clone()).collect();
            return Err(ArmError::Home {
                arm: names(&arm),
                gripper: names(&gripper),
                got: given.len(),
            });
        }
        for (k, v) in arm.iter().chain(&gripper).zip(given) {
            q[*k] = *v as f32;
        }
        if given.len() == arm.len() {
            for &k in &gripper {
                q[k] = if joints[k].lower.is_finite() {
                    joints[k].lower
                } else {
                    0.0
                };
            }
        }
    }
    for k in 0..joints.len() {
        if let Some((leader, mult, off)) = joints[k].mimic {
            q[k] = q[leader] * mult + off;
        }
    }
    Ok(q)
}

impl Arm {
    /// Inserts the robot `spec` places into the sets, holding its home pose.
    pub(crate) fn insert(
        spec: &RobotSpec,
        robot: &RobotModel,
        bodies: &mut RigidBodySet,
        colliders: &mut ColliderSet,
        multibody_joints: &mut MultibodyJointSet,
    ) -> Result<Arm, ArmError> {
        // rapier3d-urdf builds bodies and joints; the collision shapes and the masses are
        // ours (already loaded and checked), so it gets the description without geometry or
        // inertia, and with the links fixed joints attach lumped into their parents.
        let lumped = crate::lump::lump(&robot.urdf);
        let base = Pose::from_parts(
            Vector::new(
                spec.base[0] as f32,
                spec.base[1] as f32,
                spec.base[2] as f32,
            ),
            Rotation::from_rotation_z(spec.base_yaw as f32),
        );
        let options = UrdfLoaderOptions {
            make_roots_fixed: true,
            squeeze_empty_fixed_links: false,
            shift: base,
            // Under gravity (the motors carry it, see `feed_forward`), and asleep only when
            // the world rests it (`World::rest_arm`).
            rigid_body_blueprint: RigidBodyBuilder::dynamic().can_sleep(false),
            ..UrdfLoaderOptions::default()
        };
        let urdf_robot = UrdfRobot::from_robot(&lumped.bare, options, Path::new("/"));
        let handles = urdf_robot.insert_using_multibody_joints(
            bodies,
            colliders,
            multibody_joints,
            UrdfMultibodyOptions::DISABLE_SELF_CONTACTS,
        );
        let body_of: Vec<RigidBodyHandle> = handles.links.iter().map(|l| l.body).collect();
        let links: Vec<RigidBodyHandle> = lumped.carrier.iter().map(|c| body_of[c.0]).collect();
        let link_frames: Vec<Pose> = lumped.carrier.iter().map(|c| c.1).collect();

        let mut arm_colliders = Vec::new();
        let mut masses: Vec<Option<MassProperties>> = vec![None; body_of.len()];
        for (i, link) in robot.urdf.links.iter().enumerate() {
            let frame = link_frames[i];
            // The colliders are the arm's geometry for distance queries only: disabled, they
            // stay out of the broad phase (rapier still moves them with their links).
            for s in &robot.shapes[i] {
                let c = ColliderBuilder::new(s.shape.clone())
                    .position(frame * s.pose)
                    .density(0.0)
                    .enabled(false)
                    .collision_groups(no_contact());
                arm_colliders.push(colliders.insert_with_parent(c, links[i], bodies));
            }
            // The link's mass from its <inertial>, or else from its collision geometry.
            let own = crate::lump::inertial_mass(&link.inertial).or_else(|| {
                (!robot.shapes[i].is_empty()).then(|| {
                    robot.shapes[i]
                        .iter()
                        .map(|s| s.shape.mass_properties(LINK_DENSITY).transform_by(&s.pose))
                        .sum()
                })
            });
            if let Some(m) = own.map(|m| m.transform_by(&frame)) {
                let slot = &mut masses[lumped.carrier[i].0];
                *slot = Some(slot.map_or(m, |sum| sum + m));
            }
        }
        for (body, mass) in body_of.iter().zip(masses) {
            let props = mass.unwrap_or_else(|| {
                MassProperties::new(Vector::ZERO, EMPTY_LINK_MASS, Vector::splat(1e-5))
            });
            bodies[*body].set_additional_mass_properties(props, false);
        }

        let link_of = |name: &str| robot.link_index(name).map(|i| links[i]);
        let multibody_link =
            |body: RigidBodyHandle| multibody_joints.rigid_body_link(body).copied();
        let ee_body = link_of(&spec.end_effector)?;
        let ee_frame = link_frames[robot.link_index(&spec.end_effector)?];
        let ee = multibody_link(ee_body)
            .ok_or_else(|| ArmError::EndEffector(spec.end_effector.clone()))?;
        let branch = multibody_joints[ee.multibody].kinematic_branch(ee.id);

        let movable: Vec<&crate::robot::JointInfo> =
            robot.joints.iter().filter(|j| j.is_movable()).collect();
        let mut joints = Vec::with_capacity(movable.len());
        for j in &movable {
            let child = link_of(&j.child)?;
            let link_id = multibody_link(child)
                .map(|l| l.id)
                .ok_or_else(|| ArmError::EndEffector(j.child.clone()))?;
            let (lower, upper) = j
                .bounds()
                .map_or((f32::NEG_INFINITY, f32::INFINITY), |(l, u)| {
                    (l as f32, u as f32)
                });
            joints.push(ArmJoint {
                name: j.name.clone(),
                link_id,
                prismatic: j.kind == "prismatic",
                lower,
                upper,
                max_velocity: if j.velocity > 0.0 {
                    j.velocity as f32
                } else {
                    DEFAULT_VELOCITY
                },
                max_effort: if j.effort > 0.0 {
                    j.effort as f32
                } else {
                    f32::INFINITY
                },
                mimic: None,
                moves_tool: branch.contains(&link_id),
            });
        }
        for (k, j) in movable.iter().enumerate() {
            if let Some(leader) = &j.mimic {
                let m = robot
                    .urdf
                    .joints
                    .iter()
                    .find(|u| u.name == j.name)
                    .and_then(|u| u.mimic.as_ref());
                let (mult, off) = m.map_or((1.0, 0.0), |m| {
                    (
                        m.multiplier.unwrap_or(1.0) as f32,
                        m.offset.unwrap_or(0.0) as f32,
                    )
                });
                if let Some(li) = joints.iter().position(|x| &x.name == leader) {
                    joints[k].mimic = Some((li, mult, off));
                }
            }
        }
        if !joints.iter().any(|j| j.moves_tool) {
            return Err(ArmError::EndEffector(spec.end_effector.clone()));
        }
        let home = expand_home(&joints, &spec.home)?;
        let t = spec.tool_offset;
        let local_spheres = arm_colliders
            .iter()
            .map(|c| colliders[*c].shape().compute_local_bounding_sphere())
            .collect();
        let local_capsules = arm_colliders
            .iter()
            .map(|c| {
                let c = &colliders[*c];
                let local = c.position_wrt_parent().copied().unwrap_or_default();
                crate::capsule::Capsule::around(c.shape()).moved(&local)
            })
            .collect();
        let hulls = arm_colliders
            .iter()
            .map(|c| {
                colliders[*c]
                    .shape()
                    .as_convex_polyhedron()
                    .map(|h| std::sync::Arc::new(crate::hull::ClimbingHull::new(h)))
            })
            .collect();
        Ok(Arm {
            local_capsules,
            hulls,
            name: robot.name.clone(),
            multibody: ee.multibody,
            links,
            link_frames,
            colliders: arm_colliders,
            local_spheres,
            joints,
            ee_body,
            ee_link: ee.id,
            tool_offset: ee_frame
                * Pose::from_translation(Vector::new(t[0] as f32, t[1] as f32, t[2] as f32)),
            max_acceleration: spec.max_acceleration as f32,
            speed_scale: spec.speed_scale as f32,
            gravity_torque: vec![0.0; home.len()],
            integral: vec![0.0; home.len()],
            grasp_force_n: spec.grasp_force_n as f32,
            grasp_friction: spec.grasp_friction as f32,
            home,
        })
    }

    /// Where URDF link `i` is in the world.
    pub fn link_pose(&self, bodies: &RigidBodySet, i: usize) -> Pose {
        *bodies[self.links[i]].position() * self.link_frames[i]
    }

    /// Whether the arm's links sleep (see `World::rest_arm`).
    pub fn asleep(&self, bodies: &RigidBodySet) -> bool {
        bodies[self.ee_body].is_sleeping()
    }

    /// Joint positions, in `joints` order.
    pub fn joint_positions(&self, mb: &MultibodyJointSet) -> Vec<f32> {
        let multibody = &mb[self.multibody];
        self.joints
            .iter()
            .map(|j| {
                let coords = multibody
                    .link(j.link_id)
                    .map_or([0.0; 6], |l| l.joint().coords());
                if j.prismatic {
                    coords[0]
                } else {
                    coords[3]
                }
            })
            .collect()
    }

    /// Sets every motor to track (position, velocity); `<mimic>` joints follow their leader.
    pub fn set_targets(&self, mb: &mut MultibodyJointSet, position: &[f32], velocity: &[f32]) {
        let Some(multibody) = mb.get_multibody_mut(self.multibody) else {
            return;
        };
        for (k, j) in self.joints.iter().enumerate() {
            let (p, v) = match j.mimic {
                Some((leader, mult, off)) => {
                    (position[leader] * mult + off, velocity[leader] * mult)
                }
                None => (position[k], velocity[k]),
            };
            if let Some(link) = multibody.link_mut(j.link_id) {
                link.joint
                    .data
                    .set_motor(j.axis(), p, v, STIFFNESS, DAMPING);
            }
        }
    }

    /// Puts the arm at `q` at once (no motion): for the start of a scene.
    pub fn teleport(&self, bodies: &mut RigidBodySet, mb: &mut MultibodyJointSet, q: &[f32]) {
        let disp = self.displacement_to(mb, q);
        let Some(multibody) = mb.get_multibody_mut(self.multibody) else {
            return;
        };
        multibody.apply_displacements(&disp);
        multibody.forward_kinematics(bodies, true);
        multibody.update_rigid_bodies(bodies, true);
        self.set_targets(mb, q, &vec![0.0; q.len()]);
    }

    /// Puts the arm at its home pose.
    pub fn go_home(&self, bodies: &mut RigidBodySet, mb: &mut MultibodyJointSet) {
        self.teleport(bodies, mb, &self.home);
    }

    /// Holds the arm where it is (motors track the present joint positions at rest): after
    /// an aborted motion.
    pub fn hold(&self, mb: &mut MultibodyJointSet) {
        let q = self.joint_positions(mb);
        self.set_targets(mb, &q, &vec![0.0; q.len()]);
    }

    /// Where the tool centre point would be with the joints at `q` (forward kinematics, the
    /// arm itself unmoved).
    pub fn tool_position_at(
        &self,
        bodies: &RigidBodySet,
        mb: &MultibodyJointSet,
        q: &[f32],
    ) -> Vector {
        self.tool_pose_at(bodies, mb, q).translation
    }

    /// The tool centre point's pose with the joints at `q` (forward kinematics, the arm itself
    /// unmoved).
    pub fn tool_pose_at(&self, bodies: &RigidBodySet, mb: &MultibodyJointSet, q: &[f32]) -> Pose {
        let multibody = &mb[self.multibody];
        let disp = self.displacement_to(mb, q);
        let branch = multibody.kinematic_branch(self.ee_link);
        multibody.forward_kinematics_single_branch(bodies, &branch, Some(&disp), None)
            * self.tool_offset
    }

    /// Every link's pose (in `links` order) with the joints at `q`, the arm itself unmoved:
    /// one pass from the root, each link placed on its parent (as rapier's forward kinematics
    /// does when the arm is put there, [`Arm::teleport`]).
    pub fn link_poses_at(
        &self,
        bodies: &RigidBodySet,
        mb: &MultibodyJointSet,
        q: &[f32],
    ) -> Vec<Pose> {
        let multibody = &mb[self.multibody];
        let disp = self.displacement_to(mb, q);
        // Links are stored parents first.
        let mut placed: Vec<Pose> = Vec::with_capacity(multibody.num_links());
        for link in multibody.links() {
            let mut joint = link.joint;
            if let Some(d) = disp.get(link.assembly_id()..) {
                joint.apply_displacement(d);
            }
            let local = joint.body_to_parent();
            let pose = match link.parent_id().and_then(|p| placed.get(p)) {
                Some(parent) => *parent * local,
                None => local,
            };
            placed.push(pose);
        }
        self.links
            .iter()
            .map(|body| match mb.rigid_body_link(*body) {
                Some(link) => placed
                    .get(link.id)
                    .copied()
                    .unwrap_or(*bodies[*body].position()),
                None => *bodies[*body].position(),
            })
            .collect()
    }

    /// The multibody's generalised displacement from its present joints to `q`.
    fn displacement_to(&self, mb: &MultibodyJointSet, q: &[f32]) -> Vec<f32> {
        let multibody = &mb[self.multibody];
        let current = self.joint_positions(mb);
        let mut disp = vec![0.0; multibody.ndofs()];
        for (k, j) in self.joints.iter().enumerate() {
            if let (Some(link), Some(target)) = (multibody.link(j.link_id), q.get(k)) {
                if let Some(d) = disp.get_mut(link.assembly_id()) {
                    *d = target - current[k];
                }
            }
        }
        disp
    }

    /// The tool centre point's pose.
    pub fn tool_pose(&self, bodies: &RigidBodySet) -> Pose {
        *bodies[self.ee_body].position() * self.tool_offset
    }

    /// How long the time law takes to stop the arm from its top speed at its acceleration limit
    /// (the longest over the joints), seconds: the braking that speed monitoring counts on.
    pub fn braking_time(&self) -> f32 {
        self.joints
            .iter()
            .filter(|j| j.moves_tool)
            .map(|j| j.max_velocity / self.max_acceleration)
            .fold(0.0, f32::max)
    }

    /// Whether the gripper holds a part of mass `mass` accelerating at `acceleration` under
    /// `gravity`: the cup must supply L = m (a − g); its tension T (along the vertical, the
    /// cup pointing down) and shear S hold while S ≤ μ (F − T). Returns (load |L|, holds).
    pub fn grasp_holds(&self, mass: f32, acceleration: Vector, gravity: Vector) -> (f32, bool) {
        let load = (acceleration - gravity) * mass;
        let tension = load.z;
        let shear = (load.x * load.x + load.y * load.y).sqrt();
        let holds = shear <= self.grasp_friction * (self.grasp_force_n - tension)
            && tension <= self.grasp_force_n;
        (load.length(), holds)
    }

    /// Joint velocity limits × the speed scale, and the acceleration limit × the speed scale.
    pub fn limits(&self) -> (Vec<f32>, Vec<f32>) {
        let v = self
            .joints
            .iter()
            .map(|j| j.max_velocity * self.speed_scale)
            .collect();
        let a = self
            .joints
            .iter()
            .map(|_| self.max_acceleration * self.speed_scale)
            .collect();
        (v, a)
    }

    /// Joint positions within the limits that put the tool at `target` pointing straight down
    /// (any rotation about the vertical), as near `seed` as can be found. The search
    /// ([`crate::ik`]) converges locally, and from a seed far from the target it can settle in
    /// another branch (the elbow flipped, a wrist a turn away): a joint move between branches
    /// sweeps the tool far from both ends. So two searches run: from `seed`, and from the home pose with the first
    /// joint turned to whichever of eight headings puts the tool nearest the target (the home
    /// pose's branch); each solution has its joints of more than a turn's range brought within
    /// half a turn of the seed (the same pose), and the nearer to the seed wins. A first
    /// solution within [`NEAR_SEED`] of the seed in every joint is taken at once. If neither
    /// search succeeds, the home pose and the other headings are tried in turn, then
    /// [`RANDOM_RESTARTS`] random starts within the limits (drawn from the target, so the same
    /// target gets the same starts). A target beyond the arm's reach bound is not searched.
    pub fn solve_ik(
        &self,
        bodies: &RigidBodySet,
        mb: &MultibodyJointSet,
        target: Vector,
        seed: &[f32],
    ) -> Result<Vec<f32>, Unreachable> {
        let (shoulder, reach) = self.reach(bodies, mb);
        let distance = (target - shoulder).length();
        // The IK's own tolerance beyond the bound still counts as reached.
        if distance > reach + IK_POSITION_TOLERANCE {
            return Err(Unreachable {
                position_error: distance - reach,
                tilt_error: 0.0,
                why: Why::OutOfReach(OutOfReach { distance, reach }),
            });
        }
        // The chain is the same for every start.
        let chain = self.chain(mb);
        let mut seeds = vec![seed.to_vec()];
        if self.home.len() == seed.len() {
            // The headings nearest the target first.
            let mut headings: Vec<(f32, Vec<f32>)> = self
                .heading_seeds()
                .into_iter()
                .map(|s| ((self.tool_position_at(bodies, mb, &s) - target).length(), s))
                .collect();
            headings.sort_by(|a, b| a.0.total_cmp(&b.0));
            let mut headings = headings.into_iter().map(|h| h.1);
            seeds.extend(headings.next());
            seeds.push(self.home.clone());
            seeds.extend(headings);
        }
        let mut best = Unreachable {
            position_error: f32::INFINITY,
            tilt_error: f32::INFINITY,
            why: Why::NotFound,
        };
        let mut nearest: Option<(f32, Vec<f32>)> = None;
        for (i, s) in seeds.iter().enumerate() {
            if i >= 2 && nearest.is_some() {
                break;
            }
            match self.search_from(bodies, mb, chain.as_ref(), target, s) {
                Ok(mut q) => {
                    self.wrap_toward(&mut q, seed);
                    if i == 0 && largest_change(&q, seed) <= NEAR_SEED {
                        return Ok(q);
                    }
                    let d: f32 = q.iter().zip(seed).map(|(a, b)| (a - b) * (a - b)).sum();
                    if nearest.as_ref().is_none_or(|n| d < n.0) {
                        nearest = Some((d, q));
                    }
                }
                Err(e) if e.position_error < best.position_error => best = e,
                Err(_) => {}
            }
        }
        if let Some(n) = nearest {
            return Ok(n.1);
        }
        // Every structured start settled short of the target: random starts within the limits,
        // drawn from the target itself (the same target, the same starts), the first that
        // succeeds kept.
        let mut rng = ChaCha8Rng::seed_from_u64(
            (u64::from(target.x.to_bits()) << 32 | u64::from(target.y.to_bits()))
                ^ u64::from(target.z.to_bits()).rotate_left(17),
        );
        for _ in 0..RANDOM_RESTARTS {
            let start = self.random_configuration(&mut rng, seed);
            match self.search_from(bodies, mb, chain.as_ref(), target, &start) {
                Ok(mut q) => {
                    self.wrap_toward(&mut q, seed);
                    return Ok(q);
                }
                Err(e) if e.position_error < best.position_error => best = e,
                Err(_) => {}
            }
        }
        Err(best)
    }

    /// `base` with every joint that moves the tool drawn uniformly within its limits (clipped
    /// to a turn either way): a gripper keeps `base`'s values, a mimic joint follows the joint
    /// it copies.
    pub fn random_configuration(&self, rng: &mut ChaCha8Rng, base: &[f32]) -> Vec<f32> {
        let mut q = base.to_vec();
        for (k, j) in self.joints.iter().enumerate() {
            let (lo, hi) = (j.lower.max(-PI), j.upper.min(PI));
            if j.moves_tool && j.mimic.is_none() && hi > lo {
                q[k] = rng.random_range(lo..=hi);
            }
        }
        for (k, j) in self.joints.iter().enumerate() {
            if let Some((source, multiplier, offset)) = j.mimic {
                q[k] = q[source] * multiplier + offset;
            }
        }
        q
    }

    /// The tool's chain as the multibody holds it, for the IK's local search ([`crate::ik`]);
    /// `None` if it holds a joint an arm's URDF cannot give, or limits that leave no room.
    pub fn chain(&self, mb: &MultibodyJointSet) -> Option<crate::ik::Chain> {
        let multibody = mb.get_multibody(self.multibody)?;
        crate::ik::Chain::of(&self.joints, multibody, self.ee_link, &self.tool_offset)
    }

    /// Up to `n` tool-down targets the arm certainly reaches, for benchmarks: the tool's
    /// position at random joint configurations within the limits
    /// ([`Arm::random_configuration`]), kept when the tool points within [`MAX_SAMPLED_TILT`]
    /// of straight down and one local search from that very configuration brings it to
    /// pointing down (the target is where the tool then is, so joints reaching it are known,
    /// and the set does not depend on the global strategy measured). At most `draws`
    /// configurations are tried.
    pub fn tool_down_targets(
        &self,
        bodies: &RigidBodySet,
        mb: &MultibodyJointSet,
        rng: &mut ChaCha8Rng,
        n: usize,
        draws: usize,
    ) -> Vec<Vector> {
        let mut targets = Vec::with_capacity(n);
        for _ in 0..draws {
            if targets.len() == n {
                break;
            }
            let q = self.random_configuration(rng, &self.home);
            let pose = self.tool_pose_at(bodies, mb, &q);
            if tilt(&pose) > MAX_SAMPLED_TILT {
                continue;
            }
            if let Ok(projected) = self.solve_ik_from(bodies, mb, pose.translation, &q) {
                targets.push(self.tool_position_at(bodies, mb, &projected));
            }
        }
        targets
    }

    /// The first moving joint's origin on the tool's chain, and a bound on how far the tool can
    /// ever be from it. Each joint origin is fixed in the link before it, so the distance
    /// between successive origins does not depend on the joints (a prismatic joint changes its
    /// own origin's distance from the one before by at most its travel), nor does the distance
    /// from the last one to the tool: their sum bounds the reach, by the triangle inequality.
    pub fn reach(&self, bodies: &RigidBodySet, mb: &MultibodyJointSet) -> (Vector, f32) {
        let multibody = &mb[self.multibody];
        let joint_of = |link: usize| self.joints.iter().find(|j| j.link_id == link);
        let mut origins = Vec::new();
        let mut travel = 0.0;
        for link in multibody.kinematic_branch(self.ee_link) {
            let Some(j) = joint_of(link) else { continue };
            if j.prismatic {
                travel += j.upper - j.lower;
            }
            if let Some(l) = multibody.link(link) {
                origins.push(bodies[l.rigid_body_handle()].position().translation);
            }
        }
        let tool = self.tool_pose(bodies).translation;
        let Some(&first) = origins.first() else {
            return (tool, 0.0);
        };
        origins.push(tool);
        let chain: f32 = origins.windows(2).map(|w| (w[1] - w[0]).length()).sum();
        (first, chain + travel)
    }

    /// The home pose with the first joint that moves the tool turned to each of eight
    /// headings (within its limits).
    fn heading_seeds(&self) -> Vec<Vec<f32>> {
        let Some(first) = self.joints.iter().position(|j| j.moves_tool) else {
            return Vec::new();
        };
        let j = &self.joints[first];
        (0..8)
            .map(|k| {
                let heading = -std::f32::consts::PI + k as f32 * std::f32::consts::FRAC_PI_4;
                let mut s = self.home.clone();
                s[first] = heading.clamp(j.lower, j.upper);
                s
            })
            .collect()
    }

    /// Brings each joint whose range spans more than a turn to within half a turn of `seed`
    /// by whole turns, inside its limits: the same pose, reached by a shorter move.
    fn wrap_toward(&self, q: &mut [f32], seed: &[f32]) {
        use std::f32::consts::TAU;
        for ((qk, sk), j) in q.iter_mut().zip(seed).zip(&self.joints) {
            if j.prismatic || j.upper - j.lower < TAU {
                continue;
            }
            let turns = ((*sk - *qk) / TAU).round();
            let wrapped = *qk + turns * TAU;
            if (j.lower..=j.upper).contains(&wrapped) {
                *qk = wrapped;
            }
        }
    }

    /// One local search from `seed` ([`crate::ik::Chain::search`], bounded Levenberg–Marquardt),
    /// its answer checked by rapier's forward kinematics. [`Arm::solve_ik`] runs it from
    /// several starts.
    pub fn solve_ik_from(
        &self,
        bodies: &RigidBodySet,
        mb: &MultibodyJointSet,
        target: Vector,
        seed: &[f32],
    ) -> Result<Vec<f32>, Unreachable> {
        self.search_from(bodies, mb, self.chain(mb).as_ref(), target, seed)
    }

    /// [`Arm::solve_ik_from`] on a chain already built (one per [`Arm::solve_ik`]).
    fn search_from(
        &self,
        bodies: &RigidBodySet,
        mb: &MultibodyJointSet,
        chain: Option<&crate::ik::Chain>,
        target: Vector,
        seed: &[f32],
    ) -> Result<Vec<f32>, Unreachable> {
        // A seed within the limits that already reaches the target is the answer as it is.
        let miss = match self.miss(bodies, mb, target, seed) {
            None if self.within_limits(seed) => return Ok(seed.to_vec()),
            None => Unreachable {
                position_error: 0.0,
                tilt_error: 0.0,
                why: Why::NotFound,
            },
            Some(miss) => miss,
        };
        let Some(chain) = chain else {
            return Err(miss);
        };
        let q = chain.search(target, seed).q;
        match self.miss(bodies, mb, target, &q) {
            Some(miss) => Err(miss),
            None => Ok(q),
        }
    }

    /// Whether every joint that moves the tool is within its limits at `q`.
    fn within_limits(&self, q: &[f32]) -> bool {
        self.joints
            .iter()
            .zip(q)
            .all(|(j, v)| !j.moves_tool || (j.lower..=j.upper).contains(v))
    }

    /// How joints `q` miss the tool-down target, by forward kinematics; `None` within the
    /// tolerances.
    fn miss(
        &self,
        bodies: &RigidBodySet,
        mb: &MultibodyJointSet,
        target: Vector,
        q: &[f32],
    ) -> Option<Unreachable> {
        let tool = self.tool_pose_at(bodies, mb, q);
        let position_error = (tool.translation - target).length();
        let tilt_error = tilt(&tool);
        (position_error > IK_POSITION_TOLERANCE || tilt_error > IK_TILT_TOLERANCE).then_some(
            Unreachable {
                position_error,
                tilt_error,
                why: Why::NotFound,
            },
        )
    }
}
