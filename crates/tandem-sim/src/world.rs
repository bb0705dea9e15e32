//! The rapier world of a scene: table, objects, the URDF arm as a multibody with a fixed base,
//! and the kinematic hand proxy.
//!
//! Modelling choices, stated once:
//! - the arm's links carry their URDF inertia; links without `<inertial>` get the mass of their
//!   collision geometry at 1000 kg/m³, or 0.01 kg when they have none;
//! - the arm is under gravity; its motors carry it by feed-forward and track joint trajectories,
//!   every joint's torque within its URDF effort limit ([`crate::drive`]);
//! - the hand and the arm do not push each other: the hand is a kinematic proxy, whose contact
//!   forces with the arm would be the solver's (a body of infinite mass), not a hand's. Their
//!   clearance is measured by distance queries ([`crate::separation`]; the held object
//!   counts) and a contact is the clearance reaching zero; its force comes from the
//!   co-simulation's contact model;
//! - they grasp by fixed joints (a suction gripper, a closed hand) made only when they touch
//!   what they take;
//! - objects are boxes that rest on, and collide with, the table and each other.

use rapier3d::prelude::*;

/// A point in the world, metres (rapier's vector type, re-exported for callers).
pub type Vector3 = Vector;
/// A collider of the world (what the co-simulation names a part or a link by).
pub use rapier3d::prelude::ColliderHandle;

use crate::arm::{Arm, ArmError};
use crate::robot::{RobotError, RobotModel};
use crate::scene::Scene;

const TABLE: Group = Group::GROUP_1;
const OBJECTS: Group = Group::GROUP_2;

/// The collision groups of a free object: it rests on the table and on other objects.
fn object_groups() -> InteractionGroups {
    InteractionGroups::new(OBJECTS, TABLE | OBJECTS, InteractionTestMode::And)
}

/// A failure to build the world.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum WorldError {
    #[error(transparent)]
    Robot(#[from] RobotError),
    #[error(transparent)]
    Arm(#[from] ArmError),
    #[error("the scene places {scene} robot(s) but {given} robot description(s) were given")]
    RobotCount { scene: usize, given: usize },
}

/// How close a hand or tool must come to an object's top to take it, metres.
pub const CONTACT_TOLERANCE: f32 = 0.01;
/// An object counts as at rest below this speed, m/s.
pub const REST_SPEED: f32 = 0.01;
/// The speed (m/s) under which an arm's every point must be for it to rest: see
/// [`World::rest_arm`].
pub const ARM_REST_SPEED: f32 = 0.001;
/// How far an object's bottom may be from what it rests on, metres.
pub const SUPPORT_TOLERANCE: f32 = 0.005;

/// Why the hand could not take an object.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum GraspFailure {
    /// It already holds one.
    Busy,
    /// It is not touching the object's top: this far from it (metres).
    NotTouching { distance: f32 },
    /// The robot holds it.
    HeldByRobot,
}

/// A box on the table.
#[derive(Debug, Clone)]
pub struct Object {
    pub name: String,
    pub body: RigidBodyHandle,
    pub collider: ColliderHandle,
    pub half_extents: Vector,
}

/// The human hand proxy: a kinematic ball that can hold one object.
#[derive(Debug, Clone)]
pub struct Hand {
    pub body: RigidBodyHandle,
    pub collider: ColliderHandle,
    pub radius: f32,
    pub holding: Option<(usize, ImpulseJointHandle)>,
}

/// The simulated scene.
pub struct World {
    pub dt: f32,
    gravity: Vector,
    params: IntegrationParameters,
    pipeline: PhysicsPipeline,
    islands: IslandManager,
    broad_phase: DefaultBroadPhase,
    narrow_phase: NarrowPhase,
    pub bodies: RigidBodySet,
    pub colliders: ColliderSet,
    pub impulse_joints: ImpulseJointSet,
    pub multibody_joints: MultibodyJointSet,
    soft_bodies: SoftBodySet,
    ccd: CCDSolver,
    /// The arms, in scene order.
    pub arms: Vec<Arm>,
    pub objects: Vec<Object>,
    pub hand: Hand,
    /// Simulated time, seconds, and steps taken.
    pub time: f64,
    pub steps: u64,
    /// The clearance between the two nearest arms after the last step, and the smallest since
    /// the start (m; infinite with one arm).
    pub arm_arm_distance: f32,
    pub min_arm_arm_distance: f32,
    /// The object each arm's gripper holds, if any.
    pub held_by_robot: Vec<Option<usize>>,
}

impl Clone for World {
    /// A copy that steps exactly as the original would: for a dry run, and for paired
    /// episodes, which go on from a copy (`tandem_cosim::run_paired`). The pipeline holds only
    /// scratch space between steps, so the copy gets a fresh one (tested:
    /// `a_copied_world_steps_exactly_as_the_original`).
    fn clone(&self) -> World {
        World {
            dt: self.dt,
            gravity: self.gravity,
            params: self.params,
            pipeline: PhysicsPipeline::new(),
            islands: self.islands.clone(),
            broad_phase: self.broad_phase.clone(),
            narrow_phase: self.narrow_phase.clone(),
            bodies: self.bodies.clone(),
            colliders: self.colliders.clone(),
            impulse_joints: self.impulse_joints.clone(),
            multibody_joints: self.multibody_joints.clone(),
            soft_bodies: self.soft_bodies.clone(),
            ccd: self.ccd.clone(),
            arms: self.arms.clone(),
            objects: self.objects.clone(),
            hand: self.hand.clone(),
            time: self.time,
            steps: self.steps,
            arm_arm_distance: self.arm_arm_distance,
            min_arm_arm_distance: self.min_arm_arm_distance,
            held_by_robot: self.held_by_robot.clone(),
        }
    }
}

fn v3(a: [f64; 3]) -> Vector {
    Vector::new(a[0] as f32, a[1] as f32, a[2] as f32)
}

impl World {
    /// Builds the world of `scene`, loading its robots.
    pub fn new(scene: &Scene) -> Result<World, WorldError> {
        let search = crate::resolve::SearchPath::from_env();
        let robots = scene
            .urdfs
            .iter()
            .map(|u| RobotModel::load(u, &search))
            .collect::<Result<Vec<_>, _>>()?;
        World::with_robots(scene, &robots)
    }

    /// Builds the world of `scene` with its robots already loaded (one per `[[robots]]`, in
    /// order).
    pub fn with_robots(scene: &Scene, robots: &[RobotModel]) -> Result<World, WorldError> {
        let spec = &scene.spec;
        if robots.len() != spec.robots.len() {
            return Err(WorldError::RobotCount {
                scene: spec.robots.len(),
                given: robots.len(),
            });
        }
        let mut bodies = RigidBodySet::new();
        let mut colliders = ColliderSet::new();
        let mut impulse_joints = ImpulseJointSet::new();
        let mut multibody_joints = MultibodyJointSet::new();

        // The table: its top at z = 0.
        let [tx, ty, tz] = spec.table.size.map(|v| v as f32);
        let table =
            bodies.insert(RigidBodyBuilder::fixed().translation(Vector::new(0.0, 0.0, -tz / 2.0)));
        let table_groups = InteractionGroups::new(TABLE, OBJECTS, InteractionTestMode::And);
        colliders.insert_with_parent(
            ColliderBuilder::cuboid(tx / 2.0, ty / 2.0, tz / 2.0)
                .friction(0.8)
                .collision_groups(table_groups),
            table,
            &mut bodies,
        );

        // The objects, resting on it.
        let object_groups = object_groups();
        let objects = spec
            .objects
            .iter()
            .map(|o| {
                let half = v3(o.size) / 2.0;
                let pose = Pose::from_parts(
                    Vector::new(o.start[0] as f32, o.start[1] as f32, half.z),
                    Rotation::from_rotation_z(o.yaw as f32),
                );
                let body = bodies.insert(RigidBodyBuilder::dynamic().pose(pose).ccd_enabled(false));
                let collider = colliders.insert_with_parent(
                    ColliderBuilder::cuboid(half.x, half.y, half.z)
                        .mass(o.mass as f32)
                        .friction(0.8)
                        .collision_groups(object_groups),
                    body,
                    &mut bodies,
                );
                Object {
                    name: o.name.clone(),
                    body,
                    collider,
                    half_extents: half,
                }
            })
            .collect();

        // The hand: a kinematic sensor ball (its clearance to the arm is measured, not solved).
        let hand_body = bodies
            .insert(RigidBodyBuilder::kinematic_position_based().translation(v3(spec.hand.start)));
        let hand_collider = colliders.insert_with_parent(
            ColliderBuilder::ball(spec.hand.radius as f32)
                .sensor(true)
                .collision_groups(crate::arm::no_contact()),
            hand_body,
            &mut bodies,
        );
        let hand = Hand {
            body: hand_body,
            collider: hand_collider,
            radius: spec.hand.radius as f32,
            holding: None,
        };

        let arms = spec
            .robots
            .iter()
            .zip(robots)
            .map(|(r, model)| {
                Arm::insert(r, model, &mut bodies, &mut colliders, &mut multibody_joints)
            })
            .collect::<Result<Vec<_>, _>>()?;

        let dt = (1.0 / spec.physics.rate_hz) as f32;
        // One substep per step (at 240 Hz, rapier's default substep length): the contacts are
        // boxes resting on a table, and the arm is a reduced-coordinate multibody (no joint
        // drift to correct). No continuous collision detection: the arm's colliders touch
        // nothing, and a falling part moves a few millimetres a step against a table centimetres
        // thick, well within the contact prediction distance.
        let params = IntegrationParameters {
            dt,
            num_solver_iterations: 1,
            max_ccd_substeps: 0,
            ..IntegrationParameters::default()
        };
        let mut world = World {
            dt,
            gravity: Vector::new(0.0, 0.0, -9.81),
            params,
            pipeline: PhysicsPipeline::new(),
            islands: IslandManager::new(),
            broad_phase: DefaultBroadPhase::default(),
            narrow_phase: NarrowPhase::new(),
            bodies,
            colliders,
            impulse_joints: std::mem::take(&mut impulse_joints),
            multibody_joints,
            soft_bodies: SoftBodySet::new(),
            ccd: CCDSolver::new(),
            held_by_robot: vec![None; arms.len()],
            arms,
            objects,
            hand,
            time: 0.0,
            steps: 0,
            arm_arm_distance: f32::INFINITY,
            min_arm_arm_distance: f32::INFINITY,
        };
        // A multibody's degrees of freedom are only counted on its first step: take it, then
        // put the arms at their home poses, and start the clock afterwards.
        for arm in &world.arms {
            let zeros = vec![0.0; arm.joints.len()];
            arm.set_targets(&mut world.multibody_joints, &zeros, &zeros);
        }
        world.step();
        for arm in &world.arms {
            arm.go_home(&mut world.bodies, &mut world.multibody_joints);
        }
        world.step();
        world.time = 0.0;
        world.steps = 0;
        world.min_arm_arm_distance = world.arm_arm_distance;
        Ok(world)
    }

    /// One fixed physics step: the arms' gravity feed-forward, the step, then the arm–arm
    /// clearance is measured (the body's is the co-simulation's: every region, every arm).
    pub fn step(&mut self) {
        for arm in &mut self.arms {
            if arm.asleep(&self.bodies) {
                continue; // Asleep, it is not simulated: there is nothing to carry.
            }
            arm.feed_forward(&mut self.bodies, &mut self.multibody_joints, self.gravity);
        }
        self.pipeline.step(
            self.gravity,
            &self.params,
            &mut self.islands,
            &mut self.broad_phase,
            &mut self.narrow_phase,
            &mut self.bodies,
            &mut self.colliders,
            &mut self.impulse_joints,
            &mut self.multibody_joints,
            &mut self.soft_bodies,
            &mut self.ccd,
            &(),
            &(),
        );
        self.time += self.dt as f64;
        self.steps += 1;
        self.arm_arm_distance = self.closest_arms();
        self.min_arm_arm_distance = self.min_arm_arm_distance.min(self.arm_arm_distance);
    }

    /// Arm `arm` has nothing to do: once it is still (no point faster than
    /// [`ARM_REST_SPEED`]) and holds nothing, its links sleep, and rapier's solver skips them
    /// until [`World::wake_arm`] (every step of a [`crate::pick::PickPlace`] wakes its arm).
    /// Its motors would only hold it where it is; asleep it costs nothing to simulate.
    pub fn rest_arm(&mut self, arm: usize) {
        if self.held_by_robot[arm].is_some() || self.arms[arm].asleep(&self.bodies) {
            return;
        }
        if self.robot_speed(arm) > ARM_REST_SPEED {
            return;
        }
        for &h in &self.arms[arm].links {
            self.bodies[h].sleep();
        }
    }

    /// Wakes arm `arm` for a motion (a no-op when it is awake).
    pub fn wake_arm(&mut self, arm: usize) {
        for &h in &self.arms[arm].links {
            if self.bodies[h].is_sleeping() {
                self.bodies[h].wake_up(true);
            }
        }
    }

    /// The clearance between the two nearest arms (what they carry counts), metres.
    fn closest_arms(&self) -> f32 {
        let mut best = f32::INFINITY;
        for a in 0..self.arms.len() {
            for b in a + 1..self.arms.len() {
                best = best.min(self.arm_separation(a, b, best));
            }
        }
        best
    }

    /// The clearance between arms `a` and `b`, or `stop` if it is at least that. The capsules
    /// around the shapes bound each pair's distance from below: exact distances are computed
    /// nearest bound first, until the bound passes the best found.
    fn arm_separation(&self, a: usize, b: usize, stop: f32) -> f32 {
        let sa = self.arm_parts(a);
        let mut pairs: Vec<(f32, ColliderHandle, ColliderHandle)> = self
            .arm_parts(b)
            .into_iter()
            .flat_map(|(_, hb, cb)| {
                sa.iter()
                    .map(move |(_, ha, ca)| (ca.distance(&cb), *ha, hb))
            })
            .filter(|p| p.0 < stop)
            .collect();
        pairs.sort_by(|x, y| x.0.total_cmp(&y.0));
        let mut best = stop;
        for (bound, ha, hb) in pairs {
            if bound >= best {
                break;
            }
            let (ca, cb) = (&self.colliders[ha], &self.colliders[hb]);
            if let Ok(d) = rapier3d::parry::query::distance(
                ca.position(),
                ca.shape(),
                cb.position(),
                cb.shape(),
            ) {
                best = best.min(d.distance);
            }
        }
        best
    }

    /// The hand's velocity over the last step, m/s.
    pub fn hand_velocity(&self) -> Vector {
        self.bodies[self.hand.body].linvel()
    }

    /// The collider arm `arm` carries, if any.
    pub fn carried_collider(&self, arm: usize) -> Option<ColliderHandle> {
        self.held_by_robot[arm].map(|i| self.objects[i].collider)
    }

    /// Whether some arm holds object i.
    pub fn held_by_an_arm(&self, i: usize) -> bool {
        self.held_by_robot.contains(&Some(i))
    }

    /// The largest speed of any point of arm `arm` or the object it carries, m/s.
    pub fn robot_speed(&self, arm: usize) -> f32 {
        self.arms[arm].max_point_speed(&self.bodies, &self.colliders, self.carried_collider(arm))
    }

    /// The gravity vector, m/s².
    pub fn gravity(&self) -> Vector {
        self.gravity
    }

    /// The centre of object i.
    pub fn object_position(&self, i: usize) -> Vector {
        self.bodies[self.objects[i].body].translation()
    }

    pub fn object_speed(&self, i: usize) -> f32 {
        self.bodies[self.objects[i].body].linvel().length()
    }

    /// Moves the hand to `target` by the next step (it is kinematic).
    pub fn move_hand(&mut self, target: Vector) {
        self.bodies[self.hand.body].set_next_kinematic_translation(target);
    }

    pub fn hand_position(&self) -> Vector {
        self.bodies[self.hand.body].translation()
    }

    /// The hand takes object i: only if it touches the object's top (the ball's bottom within
    /// [`CONTACT_TOLERANCE`] of it, over its footprint) and nobody else holds it. It holds the
    /// object level.
    pub fn hand_grasp(&mut self, i: usize) -> Result<(), GraspFailure> {
        if self.hand.holding.is_some() {
            return Err(GraspFailure::Busy);
        }
        if self.held_by_an_arm(i) {
            return Err(GraspFailure::HeldByRobot);
        }
        let distance = self.hand_to_top(i);
        if distance > CONTACT_TOLERANCE {
            return Err(GraspFailure::NotTouching { distance });
        }
        // A person rights what they pick up: the object is held level, keeping its heading
        // (one knocked over would otherwise be carried, and set down, tilted for ever).
        let body = &mut self.bodies[self.objects[i].body];
        let x = body.rotation() * Vector::X;
        body.set_rotation(Rotation::from_rotation_z(x.y.atan2(x.x)), true);
        body.set_angvel(Vector::ZERO, true);
        let joint = self.fix_together(self.hand.body, self.objects[i].body);
        self.hand.holding = Some((i, joint));
        // Carried by a kinematic proxy (infinite mass), the part would strike others with
        // unbounded impulses: while carried it touches the table only.
        self.colliders[self.objects[i].collider].set_collision_groups(InteractionGroups::new(
            OBJECTS,
            TABLE,
            InteractionTestMode::And,
        ));
        Ok(())
    }

    /// How far the bottom of the hand is from the top face of object i (0 when on it; the
    /// horizontal part counts outside the footprint).
    pub fn hand_to_top(&self, i: usize) -> f32 {
        let o = &self.objects[i];
        let c = self.object_position(i);
        let bottom = self.hand_position() - Vector::Z * self.hand.radius;
        let dx = ((bottom.x - c.x).abs() - o.half_extents.x).max(0.0);
        let dy = ((bottom.y - c.y).abs() - o.half_extents.y).max(0.0);
        let dz = bottom.z - (c.z + o.half_extents.z);
        Vector::new(dx, dy, dz).length()
    }

    /// The height object i would rest on if put at (x, y), from above no higher than
    /// `below`: the table (0) or the highest top under it of another object whose footprint
    /// overlaps its own.
    pub fn support_at(&self, i: usize, x: f32, y: f32, below: f32) -> f32 {
        self.support_among(|j| Some(self.object_position(j)), i, x, y, below)
    }

    /// As [`World::support_at`], with each object's centre from `position` (where a camera saw
    /// it, say) instead of the world; an object it does not know is left out.
    pub fn support_among(
        &self,
        position: impl Fn(usize) -> Option<Vector>,
        i: usize,
        x: f32,
        y: f32,
        below: f32,
    ) -> f32 {
        let e = self.objects[i].half_extents;
        (0..self.objects.len())
            .filter(|&j| j != i)
            .filter_map(|j| {
                let (p, f) = (position(j)?, self.objects[j].half_extents);
                let overlaps = (p.x - x).abs() < e.x + f.x && (p.y - y).abs() < e.y + f.y;
                let top = p.z + f.z;
                (overlaps && top <= below).then_some(top)
            })
            .fold(0.0, f32::max)
    }

    /// The height of what object i rests on at its present x, y.
    pub fn support_height(&self, i: usize) -> f32 {
        let c = self.object_position(i);
        let bottom = c.z - self.objects[i].half_extents.z;
        self.support_at(i, c.x, c.y, bottom + SUPPORT_TOLERANCE)
    }

    /// Whether object i rests, free, inside `area`: its centre within the area in x and y,
    /// its bottom on what is below it, slower than [`REST_SPEED`], held by nobody.
    pub fn rests_in(&self, i: usize, area: &crate::scene::AreaSpec) -> bool {
        let c = self.object_position(i);
        let inside = (c.x as f64 - area.center[0]).abs() <= area.size[0] / 2.0
            && (c.y as f64 - area.center[1]).abs() <= area.size[1] / 2.0;
        let bottom = c.z - self.objects[i].half_extents.z;
        let supported = (bottom - self.support_height(i)).abs() <= SUPPORT_TOLERANCE;
        let free = self.hand.holding.map(|h| h.0) != Some(i) && !self.held_by_an_arm(i);
        inside && supported && free && self.object_speed(i) < REST_SPEED
    }

    /// The hand lets go of what it holds.
    pub fn hand_release(&mut self) -> Option<usize> {
        let (i, joint) = self.hand.holding.take()?;
        self.impulse_joints.remove(joint, true);
        self.colliders[self.objects[i].collider].set_collision_groups(object_groups());
        self.bodies[self.objects[i].body].wake_up(true);
        Some(i)
    }

    /// A fixed joint holding `b` where it is relative to `a`.
    pub(crate) fn fix_together(
        &mut self,
        a: RigidBodyHandle,
        b: RigidBodyHandle,
    ) -> ImpulseJointHandle {
        let relative = self.bodies[a].position().inv_mul(self.bodies[b].position());
        let joint = FixedJointBuilder::new()
            .local_frame1(relative)
            .local_frame2(Pose::IDENTITY);
        self.impulse_joints.insert(a, b, joint, true)
    }
}
