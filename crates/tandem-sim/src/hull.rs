//! The clearance from the hand to a link's convex hull, by GJK with a support point that climbs
//! the hull's edges.
//!
//! The hand–arm clearance is measured every step, twice (from the hand where it is, and where
//! the safety monitor's sensor saw it), and GJK asks the hull for a support point a dozen times
//! a query. parry's hulls find it by trying every vertex (a UR5 link has 70–220); on a convex
//! polytope a linear function that no neighbour of a vertex improves is at its maximum, so
//! walking from a good start along improving edges visits a few instead. The answer is the same
//! support point, so the same distance.

use rapier3d::parry::query::gjk::VoronoiSimplex;
use rapier3d::parry::query::point::local_point_projection_on_support_map;
use rapier3d::parry::shape::{ConvexPolyhedron, SupportMap};
use rapier3d::prelude::*;

/// A convex hull with its vertex graph.
#[derive(Debug, Clone)]
pub struct ClimbingHull {
    points: Vec<Vector>,
    neighbours: Vec<Vec<u32>>,
    /// The vertices farthest along ±x, ±y, ±z: where a climb starts.
    starts: [u32; 6],
}

impl ClimbingHull {
    pub fn new(hull: &ConvexPolyhedron) -> ClimbingHull {
        let points = hull.points().to_vec();
        let mut neighbours = vec![Vec::new(); points.len()];
        for e in hull.edges() {
            let [a, b] = e.vertices;
            neighbours[a as usize].push(b);
            neighbours[b as usize].push(a);
        }
        let farthest = |dir: Vector| {
            (0..points.len())
                .max_by(|&i, &j| points[i].dot(dir).total_cmp(&points[j].dot(dir)))
                .unwrap_or(0) as u32
        };
        let starts = [
            Vector::X,
            -Vector::X,
            Vector::Y,
            -Vector::Y,
            Vector::Z,
            -Vector::Z,
        ]
        .map(farthest);
        ClimbingHull {
            points,
            neighbours,
            starts,
        }
    }

    /// The distance from a ball (centre `center`, world frame) to the hull placed at `pose`;
    /// 0 when they overlap.
    pub fn ball_distance(&self, pose: &Pose, center: Vector, radius: f32) -> f32 {
        let local = pose.inverse_transform_point(center);
        let projection =
            local_point_projection_on_support_map(self, &mut VoronoiSimplex::new(), local, true);
        if projection.is_inside {
            return 0.0;
        }
        ((projection.point - local).length() - radius).max(0.0)
    }
}

impl ClimbingHull {
    /// The distance from a capsule (the segment a–b in the world, grown by `radius`) to the
    /// hull at `pose`, m (0 when they overlap): GJK between the hull and the segment.
    pub fn capsule_distance(&self, pose: &Pose, a: Vector, b: Vector, radius: f32) -> f32 {
        if a == b {
            return self.ball_distance(pose, a, radius);
        }
        let segment = rapier3d::parry::shape::Segment::new(
            pose.inverse_transform_point(a),
            pose.inverse_transform_point(b),
        );
        let d = rapier3d::parry::query::details::distance_support_map_support_map(
            &Pose::IDENTITY,
            self,
            &segment,
        );
        (d - radius).max(0.0)
    }
}

impl SupportMap for ClimbingHull {
    fn local_support_point(&self, dir: Vector) -> Vector {
        let Some(mut at) = self
            .starts
            .iter()
            .copied()
            .max_by(|&i, &j| self.value(i, dir).total_cmp(&self.value(j, dir)))
        else {
            return Vector::ZERO;
        };
        let mut best = self.value(at, dir);
        // Each move strictly improves, so no vertex is visited twice.
        for _ in 0..self.points.len() {
            let next = self.neighbours[at as usize]
                .iter()
                .copied()
                .find(|&n| self.value(n, dir) > best);
            let Some(n) = next else { break };
            best = self.value(n, dir);
            at = n;
        }
        self.points[at as usize]
    }
}

impl ClimbingHull {
    fn value(&self, i: u32, dir: Vector) -> f32 {
        self.points[i as usize].dot(dir)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rapier3d::parry::query::PointQuery;

    #[test]
    fn the_climb_finds_the_support_point_and_the_distance_parry_does() {
        // A hull of 200 points on a squashed, tilted sphere, in a shuffled order.
        let mut points = Vec::new();
        let mut x = 0.37f32;
        for _ in 0..200 {
            x = (x * 3.9 * (1.0 - x)).clamp(1e-3, 1.0 - 1e-3);
            let y = (x * 7.31).fract();
            let (theta, phi) = (x * std::f32::consts::TAU, (2.0 * y - 1.0).acos());
            let p = Vector::new(
                0.3 * phi.sin() * theta.cos(),
                0.1 * phi.sin() * theta.sin(),
                0.05 * phi.cos(),
            );
            points.push(Rotation::from_rotation_y(0.4) * p);
        }
        let hull = ConvexPolyhedron::from_convex_hull(&points).expect("hull");
        let climbing = ClimbingHull::new(&hull);
        let mut checked = 0;
        for k in 0..500 {
            let t = k as f32 * 0.618;
            let dir = Vector::new(t.sin(), (1.7 * t).cos(), (0.3 * t).sin() - 0.2);
            let ours = climbing.local_support_point(dir).dot(dir);
            let parrys = hull.local_support_point(dir).dot(dir);
            assert!(
                (ours - parrys).abs() < 1e-6,
                "{dir:?}: {ours} against {parrys}"
            );
            let pose = Pose::from_parts(Vector::new(0.1, -0.2, 0.3), Rotation::from_rotation_z(t));
            let center = Vector::new(t.cos(), t.sin(), 0.2 * t.cos()) * 0.4;
            let radius = 0.02;
            let exact = (hull.distance_to_point(&pose, center, true) - radius).max(0.0);
            let ours = climbing.ball_distance(&pose, center, radius);
            assert!(
                (ours - exact).abs() < 1e-5,
                "{center:?}: {ours} against {exact}"
            );
            checked += usize::from(exact > 0.0);
        }
        assert!(checked > 300, "{checked} of 500 outside");
    }
}
