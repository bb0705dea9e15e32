//! The arm's drive: the motors carry gravity by feed-forward within the URDF effort limits, and
//! how fast the arm's points move (measured, or predicted from joint velocities).
//!
//! Gravity acts on every link. Each step the controller computes the joint torques that carry
//! the links' weight, τ_ff = −Σᵢ Jᵢᵀ (mᵢ g) from the link Jacobians (a controller's gravity
//! model), and each joint applies it — clamped to its URDF effort limit — as an action–reaction
//! pair on the two links it joins. The tracking motor may then add at most `effort − |τ_ff|`,
//! so the total torque at each joint stays within its effort limit. A pose whose gravity torque
//! exceeds a limit cannot be held: the shortfall is reported ([`Arm::effort_shortfall`]) and
//! the arm sags. (The payload is not modelled by the controller: the tracking loop's integral
//! action carries it, as on an arm that is not told what it holds.)

use rapier3d::prelude::*;

use crate::arm::Arm;
use crate::capsule::Capsule;

/// How a bounding sphere of an arm collider moves: its centre's velocity and the link's
/// angular speed (a point of the sphere moves at most |v| + |ω| r).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SphereMotion {
    pub center: Vector,
    pub velocity: Vector,
    pub angular_speed: f32,
    pub radius: f32,
}

impl SphereMotion {
    /// The fastest any point of the sphere moves toward `target` (a capsule: the direction
    /// is to its axis point nearest the sphere's centre), m/s, never below 0: ISO/TS 15066's
    /// directed robot speed v_r.
    pub fn speed_toward(&self, target: &Capsule) -> f32 {
        let to = target.nearest_axis_point(self.center) - self.center;
        let along = if to.length() > 1e-6 {
            self.velocity.dot(to.normalize())
        } else {
            self.velocity.length()
        };
        (along + self.angular_speed * self.radius).max(0.0)
    }
}

/// The tracking loop's integral time, seconds, and the largest correction it may add, rad.
const INTEGRAL_TIME_S: f32 = 0.3;
const MAX_INTEGRAL_RAD: f32 = 0.02;

impl Arm {
    /// Applies the gravity feed-forward for the coming step and bounds each motor by what its
    /// effort limit leaves. `gravity` is the world's.
    pub fn feed_forward(
        &mut self,
        bodies: &mut RigidBodySet,
        mb: &mut MultibodyJointSet,
        gravity: Vector,
    ) {
        let Some(multibody) = mb.get_multibody_mut(self.multibody) else {
            return;
        };
        // The gravity torque of every degree of freedom: τ = Σ Jᵢᵀ (mᵢ g, 0), the linear rows
        // of each link's Jacobian meeting its weight at its centre of mass.
        let ndofs = multibody.ndofs();
        let mut gravity_tau = vec![0.0f32; ndofs];
        for link in multibody.links() {
            let j = multibody.body_jacobian(link.link_id());
            if j.ncols() != ndofs {
                continue; // Before the first step the Jacobians are not sized yet.
            }
            let w = gravity * bodies[link.rigid_body_handle()].mass();
            for (d, t) in gravity_tau.iter_mut().enumerate() {
                *t += j[(0, d)] * w.x + j[(1, d)] * w.y + j[(2, d)] * w.z;
            }
        }
        for link in multibody.links() {
            let body = &mut bodies[link.rigid_body_handle()];
            body.reset_forces(false);
            body.reset_torques(false);
        }
        // Each joint's motor cancels its gravity torque, as far as its effort allows, applied
        // as an action–reaction pair on the two links it joins (a torque about its axis, a
        // force along it), which loads that joint alone; the tracking loop gets the rest.
        for (k, joint) in self.joints.iter().enumerate() {
            let Some(link) = multibody.link(joint.link_id) else {
                continue;
            };
            let Some(parent) = link.parent_id().and_then(|p| multibody.link(p)) else {
                continue;
            };
            let needed = -gravity_tau.get(link.assembly_id()).copied().unwrap_or(0.0);
            self.gravity_torque[k] = needed;
            let applied = needed.clamp(-joint.max_effort, joint.max_effort);
            let (child, parent) = (link.rigid_body_handle(), parent.rigid_body_handle());
            // The joint's axis in the world, as the multibody defines it: the column of this
            // degree of freedom in its link's Jacobian (angular rows, or linear for a slider).
            let jac = multibody.body_jacobian(joint.link_id);
            let d = link.assembly_id();
            if jac.ncols() != ndofs || d >= ndofs {
                continue;
            }
            let row = if joint.prismatic { 0 } else { 3 };
            let axis = Vector::new(jac[(row, d)], jac[(row + 1, d)], jac[(row + 2, d)]);
            if joint.prismatic {
                bodies[child].add_force(axis * applied, false);
                bodies[parent].add_force(-axis * applied, false);
            } else {
                bodies[child].add_torque(axis * applied, false);
                bodies[parent].add_torque(-axis * applied, false);
            }
            let headroom = joint.max_effort - applied.abs();
            if let Some(l) = multibody.link_mut(joint.link_id) {
                l.joint.data.set_motor_max_force(joint.axis(), headroom);
            }
        }
    }

    /// Tracks (position, velocity) with integral action: the motors' targets are offset by
    /// the integral of the tracking error, so what the feed-forward misses (the payload, the
    /// model's error) is carried without a steady lag.
    pub fn track(
        &mut self,
        mb: &mut MultibodyJointSet,
        position: &[f32],
        velocity: &[f32],
        dt: f32,
    ) {
        let q = self.joint_positions(mb);
        let mut command = position.to_vec();
        for (k, c) in command.iter_mut().enumerate() {
            let i = &mut self.integral[k];
            *i = (*i + (position[k] - q[k]) * dt / INTEGRAL_TIME_S)
                .clamp(-MAX_INTEGRAL_RAD, MAX_INTEGRAL_RAD);
            *c += *i;
        }
        self.set_targets(mb, &command, velocity);
    }

    /// The joint whose gravity torque exceeds its effort limit, the most (by ratio), if any:
    /// (index into `joints`, gravity torque / effort limit).
    pub fn effort_shortfall(&self) -> Option<(usize, f32)> {
        self.joints
            .iter()
            .zip(&self.gravity_torque)
            .enumerate()
            .map(|(k, (j, t))| (k, t.abs() / j.max_effort))
            .filter(|(_, r)| *r > 1.0)
            .max_by(|a, b| a.1.total_cmp(&b.1))
    }

    /// Every arm collider (and `extra`, a collider the arm carries) with its bounding sphere
    /// in the world: (handle, centre, radius).
    pub fn spheres<'a>(
        &'a self,
        colliders: &'a ColliderSet,
        extra: Option<ColliderHandle>,
    ) -> impl Iterator<Item = (ColliderHandle, Vector, f32)> + 'a {
        let own = self
            .colliders
            .iter()
            .zip(&self.local_spheres)
            .map(|(h, s)| (*h, colliders[*h].position() * s.center, s.radius));
        let carried = extra.map(|h| {
            let s = colliders[h]
                .shape()
                .compute_bounding_sphere(colliders[h].position());
            (h, s.center, s.radius)
        });
        own.chain(carried)
    }

    /// The largest speed of any point of the arm's colliders (and `extra`, a collider the arm
    /// carries), measured from the bodies' velocities: for each collider the speed at its
    /// bounding sphere's centre plus |ω|·radius.
    pub fn max_point_speed(
        &self,
        bodies: &RigidBodySet,
        colliders: &ColliderSet,
        extra: Option<ColliderHandle>,
    ) -> f32 {
        self.spheres(colliders, extra)
            .filter_map(|(h, center, radius)| {
                let body = &bodies[colliders[h].parent()?];
                let v = body.velocity_at_point(center);
                Some(v.length() + body.angvel().length() * radius)
            })
            .fold(0.0, f32::max)
    }

    /// How each collider's bounding sphere (and `extra`'s) moves now, from the bodies'
    /// velocities (what the encoders measure).
    pub fn measured_sphere_motions(
        &self,
        bodies: &RigidBodySet,
        colliders: &ColliderSet,
        extra: Option<ColliderHandle>,
    ) -> Vec<SphereMotion> {
        self.spheres(colliders, extra)
            .filter_map(|(h, center, radius)| {
                let owner = if Some(h) == extra {
                    self.ee_body
                } else {
                    colliders[h].parent()?
                };
                let body = &bodies[owner];
                Some(SphereMotion {
                    center,
                    velocity: body.velocity_at_point(center),
                    angular_speed: body.angvel().length(),
                    radius,
                })
            })
            .collect()
    }

    /// The largest speed any point of the arm (and `extra`, carried by the end effector) would
    /// have with joint velocities `qdot` (in `joints` order) at the present pose: each link's
    /// twist from the multibody's Jacobians, then as in [`Arm::max_point_speed`].
    pub fn predicted_point_speed(
        &self,
        bodies: &RigidBodySet,
        mb: &MultibodyJointSet,
        colliders: &ColliderSet,
        qdot: &[f32],
        extra: Option<ColliderHandle>,
    ) -> f32 {
        self.predicted_sphere_motions(bodies, mb, colliders, qdot, extra)
            .iter()
            .map(|m| m.velocity.length() + m.angular_speed * m.radius)
            .fold(0.0, f32::max)
    }

    /// How each collider's bounding sphere (and `extra`'s) would move with joint velocities
    /// `qdot` (in `joints` order) at the present pose, from the multibody's Jacobians.
    pub fn predicted_sphere_motions(
        &self,
        bodies: &RigidBodySet,
        mb: &MultibodyJointSet,
        colliders: &ColliderSet,
        qdot: &[f32],
        extra: Option<ColliderHandle>,
    ) -> Vec<SphereMotion> {
        let multibody = &mb[self.multibody];
        let ndofs = multibody.ndofs();
        let mut v = vec![0.0f32; ndofs];
        for (k, j) in self.joints.iter().enumerate() {
            if let (Some(link), Some(q)) = (multibody.link(j.link_id), qdot.get(k)) {
                if let Some(slot) = v.get_mut(link.assembly_id()) {
                    *slot = *q;
                }
            }
        }
        // Each sphere with the body it rides on (the carried collider moves with the end
        // effector), placed once.
        let spheres: Vec<(Option<RigidBodyHandle>, Vector, f32)> = self
            .spheres(colliders, extra)
            .map(|(h, center, radius)| {
                let owner = if Some(h) == extra {
                    Some(self.ee_body)
                } else {
                    colliders[h].parent()
                };
                (owner, center, radius)
            })
            .collect();
        let mut motions = Vec::with_capacity(spheres.len());
        for link in multibody.links() {
            let handle = link.rigid_body_handle();
            if !spheres.iter().any(|s| s.0 == Some(handle)) {
                continue;
            }
            let jac = multibody.body_jacobian(link.link_id());
            if jac.ncols() != ndofs {
                continue;
            }
            let mut twist = [0.0f32; 6];
            for (r, t) in twist.iter_mut().enumerate() {
                *t = (0..ndofs).map(|d| jac[(r, d)] * v[d]).sum();
            }
            let lin = Vector::new(twist[0], twist[1], twist[2]);
            let ang = Vector::new(twist[3], twist[4], twist[5]);
            let com = bodies[handle].center_of_mass();
            for (_, center, radius) in spheres.iter().filter(|s| s.0 == Some(handle)) {
                motions.push(SphereMotion {
                    center: *center,
                    velocity: lin + ang.cross(*center - com),
                    angular_speed: ang.length(),
                    radius: *radius,
                });
            }
        }
        motions
    }

    /// The mass of the links that move (those below a movable joint), kg: ISO/TS 15066's M.
    pub fn moving_mass(&self, bodies: &RigidBodySet, mb: &MultibodyJointSet) -> f32 {
        let multibody = &mb[self.multibody];
        multibody
            .links()
            .filter(|link| {
                let branch = multibody.kinematic_branch(link.link_id());
                self.joints.iter().any(|j| branch.contains(&j.link_id))
            })
            .map(|link| bodies[link.rigid_body_handle()].mass())
            .sum()
    }
}
