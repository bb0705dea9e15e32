//! How far a part of the worker's body is from an arm: a capsule (a body region) or a box (a
//! part the hand carries) against every collider of the arm and the part the arm carries.
//!
//! The capsule around each collider bounds its distance from below, so exact distances are
//! taken nearest bound first, and only while a bound is below the best found.

use rapier3d::parry::query;
use rapier3d::parry::shape::{Capsule as CapsuleShape, Shape};
use rapier3d::prelude::*;

use crate::capsule::Capsule;
use crate::world::World;

/// Where a body region touches an arm.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Touch {
    /// How deep the shapes overlap, m (≥ 0).
    pub depth: f32,
    /// The contact normal, from the arm into the body.
    pub normal: Vector,
    /// The arm's point at the contact, and its velocity there.
    pub point: Vector,
    pub arm_velocity: Vector,
}

/// A part of the body as a shape in the world.
#[derive(Clone, Copy)]
pub enum BodyPart<'a> {
    /// A region: a capsule (a ball when its ends coincide).
    Region(&'a Capsule),
    /// A collider of the world (the part the hand carries).
    Collider(ColliderHandle),
}

impl World {
    /// The distance from a ball (centre, radius) to the nearest collider of arm `arm` or the
    /// object it carries, metres (0 when they overlap): the separation of speed and separation
    /// monitoring, for the hand where it is, or where a sensor saw it.
    pub fn separation_from(&self, arm: usize, center: Vector, radius: f32) -> f32 {
        let ball = Capsule {
            a: center,
            b: center,
            radius,
        };
        self.body_clearance(arm, BodyPart::Region(&ball))
    }

    /// The arm's colliders (and what it carries), each with its capsule in the world.
    /// Each with its index among the arm's colliders (`usize::MAX` for what it carries).
    pub(crate) fn arm_parts(&self, arm: usize) -> Vec<(usize, ColliderHandle, Capsule)> {
        self.arm_parts_carrying(arm, self.carried_collider(arm))
    }

    /// As [`World::arm_parts`], with `carried` as what the arm carries.
    fn arm_parts_carrying(
        &self,
        arm: usize,
        carried: Option<ColliderHandle>,
    ) -> Vec<(usize, ColliderHandle, Capsule)> {
        let a = &self.arms[arm];
        let own = a
            .colliders
            .iter()
            .zip(&a.local_capsules)
            .enumerate()
            .filter_map(|(i, (h, c))| {
                let body = &self.bodies[self.colliders[*h].parent()?];
                Some((i, *h, c.moved(body.position())))
            });
        let carried = carried.map(|h| {
            let c = &self.colliders[h];
            (
                usize::MAX,
                h,
                Capsule::around(c.shape()).moved(c.position()),
            )
        });
        own.chain(carried).collect()
    }

    /// The body part's bounding capsule and its exact shape.
    fn part_shape(&self, part: BodyPart) -> (Capsule, Pose, Box<dyn Shape>) {
        match part {
            BodyPart::Region(c) => (
                *c,
                Pose::IDENTITY,
                Box::new(CapsuleShape::new(c.a, c.b, c.radius)),
            ),
            BodyPart::Collider(h) => {
                let c = &self.colliders[h];
                (
                    Capsule::around(c.shape()).moved(c.position()),
                    *c.position(),
                    c.shape().clone_dyn(),
                )
            }
        }
    }

    /// The clearance between a body part and arm `arm` (what it carries counts), metres: 0
    /// when they overlap.
    pub fn body_clearance(&self, arm: usize, part: BodyPart) -> f32 {
        self.body_clearance_within(arm, part, f32::INFINITY)
    }

    /// As [`World::body_clearance`], exact below `enough`; at or above it, a lower bound that
    /// is at least `enough` (no exact distance is computed when the capsules say it is that
    /// far).
    pub fn body_clearance_within(&self, arm: usize, part: BodyPart, enough: f32) -> f32 {
        self.body_clearances_within(arm, &[part], &[enough])[0]
    }

    /// [`World::body_clearance_within`] for several body parts (each with its `enough`),
    /// placing the arm's capsules once.
    pub fn body_clearances_within(
        &self,
        arm: usize,
        parts: &[BodyPart],
        enough: &[f32],
    ) -> Vec<f32> {
        self.body_clearances_carrying(arm, self.carried_collider(arm), parts, enough)
    }

    /// As [`World::body_clearances_within`], with `carried` (a collider) as what the arm
    /// carries: what its controller believes, for the robot's own view of itself.
    pub fn body_clearances_carrying(
        &self,
        arm: usize,
        carried: Option<ColliderHandle>,
        parts: &[BodyPart],
        enough: &[f32],
    ) -> Vec<f32> {
        let arm_parts = self.arm_parts_carrying(arm, carried);
        let mut order: Vec<(f32, usize, ColliderHandle)> = Vec::with_capacity(arm_parts.len());
        parts
            .iter()
            .zip(enough)
            .map(|(&part, &enough)| {
                let bound = match part {
                    BodyPart::Region(c) => *c,
                    BodyPart::Collider(h) => {
                        let c = &self.colliders[h];
                        Capsule::around(c.shape()).moved(c.position())
                    }
                };
                order.clear();
                order.extend(
                    arm_parts
                        .iter()
                        .map(|(i, h, c)| (c.distance(&bound), *i, *h)),
                );
                order.sort_by(|x, y| x.0.total_cmp(&y.0));
                match order.first() {
                    None => return f32::INFINITY,
                    Some((lower, _, _)) if *lower >= enough => return *lower,
                    _ => {}
                }
                let mut best = f32::INFINITY;
                for &(lower, i, h) in order.iter() {
                    if lower >= best {
                        break;
                    }
                    best = best.min(self.exact_distance(arm, i, h, part));
                }
                best
            })
            .collect()
    }

    /// The exact distance from the arm's part `i` (collider `h`) to the body part.
    fn exact_distance(&self, arm: usize, i: usize, h: ColliderHandle, part: BodyPart) -> f32 {
        let c = &self.colliders[h];
        let hull = self.arms[arm].hulls.get(i).and_then(|x| x.as_ref());
        match (part, hull) {
            // A region against a link's hull: GJK on the climbing hull (the common case).
            (BodyPart::Region(r), Some(hull)) => {
                hull.capsule_distance(c.position(), r.a, r.b, r.radius)
            }
            (BodyPart::Region(r), None) => {
                let shape = CapsuleShape::new(r.a, r.b, r.radius);
                query::distance(&Pose::IDENTITY, &shape, c.position(), c.shape())
                    .map_or(f32::INFINITY, |d| d.distance)
            }
            (BodyPart::Collider(g), _) => {
                let other = &self.colliders[g];
                query::distance(other.position(), other.shape(), c.position(), c.shape())
                    .map_or(f32::INFINITY, |d| d.distance)
            }
        }
    }

    /// Where the body part touches arm `arm`, if it does: the deepest overlap.
    pub fn body_touch(&self, arm: usize, part: BodyPart) -> Option<Touch> {
        let (bound, pose, shape) = self.part_shape(part);
        let mut deepest: Option<Touch> = None;
        for (_, h, c) in self.arm_parts(arm) {
            if c.distance(&bound) > 0.0 {
                continue;
            }
            let collider = &self.colliders[h];
            let Ok(Some(contact)) = query::contact(
                collider.position(),
                collider.shape(),
                &pose,
                shape.as_ref(),
                0.0,
            ) else {
                continue;
            };
            if contact.dist > 0.0 {
                continue;
            }
            let depth = -contact.dist;
            if deepest.is_some_and(|d| d.depth >= depth) {
                continue;
            }
            let owner = if Some(h) == self.carried_collider(arm) {
                Some(self.arms[arm].ee_body)
            } else {
                collider.parent()
            };
            let arm_velocity = owner.map_or(Vector::ZERO, |b| {
                self.bodies[b].velocity_at_point(contact.point1)
            });
            deepest = Some(Touch {
                depth,
                normal: contact.normal1,
                point: contact.point1,
                arm_velocity,
            });
        }
        deepest
    }
}
