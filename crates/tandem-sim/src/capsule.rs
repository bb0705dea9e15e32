//! Capsules: a segment and a radius around it. The cheap, conservative stand-in for an arm
//! link, a body region or a carried part in every distance bound (never farther than what
//! they enclose).

use rapier3d::parry::bounding_volume::BoundingSphere;
use rapier3d::parry::query::details::closest_points_segment_segment_with_locations_nD;
use rapier3d::parry::shape::{Segment, Shape};
use rapier3d::prelude::*;

/// A capsule around a shape: every point of the shape lies within `radius` of the segment
/// (a, b). Capsule distances are cheap and never exceed the distance of what they enclose,
/// so a check on them is conservative.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Capsule {
    pub a: Vector,
    pub b: Vector,
    pub radius: f32,
}

impl Capsule {
    /// The tightest capsule around `shape` along the longest axis of its local box (the
    /// points of a convex polyhedron; the box's corners for other shapes).
    pub fn around(shape: &dyn Shape) -> Capsule {
        let aabb = shape.compute_local_aabb();
        let points: Vec<Vector> = match shape.as_convex_polyhedron() {
            Some(p) => p.points().to_vec(),
            None => aabb.vertices().to_vec(),
        };
        let (c, half) = (aabb.center(), aabb.half_extents());
        let axis = if half.x >= half.y && half.x >= half.z {
            Vector::X
        } else if half.y >= half.z {
            Vector::Y
        } else {
            Vector::Z
        };
        let split = |p: &Vector| {
            let along = (*p - c).dot(axis);
            (along, ((*p - c) - axis * along).length())
        };
        let radius = points.iter().map(|p| split(p).1).fold(0.0, f32::max);
        // A point beyond the segment's end is inside while (|along| - h)² + perp² ≤ r².
        let h = points
            .iter()
            .map(|p| {
                let (along, perp) = split(p);
                along.abs() - (radius * radius - perp * perp).max(0.0).sqrt()
            })
            .fold(0.0, f32::max);
        Capsule {
            a: c - axis * h,
            b: c + axis * h,
            radius,
        }
    }

    /// The capsule moved by `pose`.
    pub fn moved(&self, pose: &Pose) -> Capsule {
        Capsule {
            a: pose * self.a,
            b: pose * self.b,
            radius: self.radius,
        }
    }

    pub(crate) fn sphere(&self) -> BoundingSphere {
        BoundingSphere::new(
            (self.a + self.b) / 2.0,
            (self.b - self.a).length() / 2.0 + self.radius,
        )
    }

    /// The distance from a point to the capsule (0 inside it).
    pub fn distance_to_point(&self, p: Vector) -> f32 {
        ((p - self.nearest_axis_point(p)).length() - self.radius).max(0.0)
    }

    /// The point of the capsule's axis (a, b) nearest `p`.
    pub fn nearest_axis_point(&self, p: Vector) -> Vector {
        let ab = self.b - self.a;
        let length2 = ab.length_squared();
        let t = if length2 > 0.0 {
            ((p - self.a).dot(ab) / length2).clamp(0.0, 1.0)
        } else {
            0.0
        };
        self.a + ab * t
    }

    /// The distance between two capsules (0 where they overlap).
    pub fn distance(&self, other: &Capsule) -> f32 {
        let (s, t) = closest_points_segment_segment_with_locations_nD(
            (&self.a, &self.b),
            (&other.a, &other.b),
        );
        let p = Segment::new(self.a, self.b).point_at(&s);
        let q = Segment::new(other.a, other.b).point_at(&t);
        ((p - q).length() - self.radius - other.radius).max(0.0)
    }
}
