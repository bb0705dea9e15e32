//! Whether two arms' motions can share the world. Each arm's path is a polyline in joint
//! space (its segments are straight lines there, see [`crate::trajectory`]); it is sampled
//! finely enough that no point of the arm moves more than a few centimetres between samples,
//! and at every sample each link's collision shapes (and the part it carries, as a ball) are
//! placed by forward kinematics, with nothing stepped. The least distance between any sample
//! of one path and any sample of the other is the paths' clearance: it does not depend on
//! when either arm is where, so it holds however safety slows or stops either of them.

use rapier3d::parry::bounding_volume::BoundingSphere;
use rapier3d::parry::query;
use rapier3d::prelude::*;

use crate::world::World;

/// The largest change of any joint between two samples of a path, radians (or metres): with
/// links under a metre long, a point moves at most about 2 cm between samples.
pub const SAMPLE_STEP: f32 = 0.02;

/// One configuration on an arm's path, and the object it carries there, if any.
#[derive(Debug, Clone, PartialEq)]
pub struct PathPoint {
    pub q: Vec<f32>,
    pub carrying: Option<usize>,
}

/// A shape where a path sample puts it, with its bounding sphere.
#[derive(Clone)]
struct Placed {
    shape: SharedShape,
    pose: Pose,
    sphere: BoundingSphere,
}

/// The space an arm takes along a path: the placed shapes of each sample, and each sample's
/// bounding sphere.
#[derive(Clone, Default)]
pub struct Sweep {
    samples: Vec<(BoundingSphere, Vec<Placed>)>,
}

impl Sweep {
    /// The number of sampled configurations.
    pub fn len(&self) -> usize {
        self.samples.len()
    }

    pub fn is_empty(&self) -> bool {
        self.samples.is_empty()
    }
}

/// The points of a joint-space polyline through `corners`, at most [`SAMPLE_STEP`] apart in
/// every joint; each carries what its segment's end does.
pub fn densify(corners: &[PathPoint]) -> Vec<PathPoint> {
    let Some(first) = corners.first() else {
        return Vec::new();
    };
    let mut out = vec![first.clone()];
    for pair in corners.windows(2) {
        let (a, b) = (&pair[0], &pair[1]);
        let travel = a
            .q
            .iter()
            .zip(&b.q)
            .map(|(x, y)| (y - x).abs())
            .fold(0.0, f32::max);
        let n = (travel / SAMPLE_STEP).ceil().max(1.0) as usize;
        for k in 1..=n {
            let s = k as f32 / n as f32;
            out.push(PathPoint {
                q: a.q.iter().zip(&b.q).map(|(x, y)| x + (y - x) * s).collect(),
                carrying: b.carrying,
            });
        }
    }
    out
}

/// The sweep of arm `arm` of `world` along `path` (its joints in `joints` order).
pub fn sweep(world: &World, arm: usize, path: &[PathPoint]) -> Sweep {
    let a = &world.arms[arm];
    let samples = path
        .iter()
        .map(|p| {
            let links = a.link_poses_at(&world.bodies, &world.multibody_joints, &p.q);
            let mut placed: Vec<Placed> = a
                .colliders
                .iter()
                .filter_map(|h| {
                    let c = &world.colliders[*h];
                    let link = a.links.iter().position(|l| Some(*l) == c.parent())?;
                    let pose = links[link] * c.position_wrt_parent().copied().unwrap_or_default();
                    Some(place(c.shared_shape().clone(), pose))
                })
                .collect();
            if let Some(i) = p.carrying {
                // The part under the cup, as the ball around it (its heading in the cup is
                // not known before the grasp).
                let e = world.objects[i].half_extents;
                let tool = links[a.links.iter().position(|l| *l == a.ee_body).unwrap_or(0)]
                    * a.tool_offset;
                let center = tool.translation - Vector::Z * e.z;
                placed.push(place(
                    SharedShape::ball(e.length()),
                    Pose::from_translation(center),
                ));
            }
            (enclosing(&placed), placed)
        })
        .collect();
    Sweep { samples }
}

fn place(shape: SharedShape, pose: Pose) -> Placed {
    let sphere = shape.compute_bounding_sphere(&pose);
    Placed {
        shape,
        pose,
        sphere,
    }
}

/// A sphere around every shape of one sample.
fn enclosing(placed: &[Placed]) -> BoundingSphere {
    let Some(first) = placed.first() else {
        return BoundingSphere::new(Vector::ZERO, 0.0);
    };
    let center = placed
        .iter()
        .map(|p| p.sphere.center)
        .fold(Vector::ZERO, |s, c| s + c)
        / placed.len() as f32;
    let radius = placed
        .iter()
        .map(|p| (p.sphere.center - center).length() + p.sphere.radius)
        .fold(first.sphere.radius, f32::max);
    BoundingSphere::new(center, radius)
}

/// The least distance between any sample of `a` and any sample of `b`, metres (0 where they
/// overlap). It stops early, returning a value below `enough`, once the clearance is known to
/// be below `enough`.
pub fn clearance(a: &Sweep, b: &Sweep, enough: f32) -> f32 {
    let mut best = f32::INFINITY;
    for (sa, pa) in &a.samples {
        for (sb, pb) in &b.samples {
            if gap(sa, sb) >= best {
                continue;
            }
            for x in pa {
                for y in pb {
                    if gap(&x.sphere, &y.sphere) >= best {
                        continue;
                    }
                    if let Ok(d) = query::distance(&x.pose, &*x.shape, &y.pose, &*y.shape) {
                        best = best.min(d.distance);
                    }
                }
            }
            if best < enough {
                return best;
            }
        }
    }
    best
}

fn gap(a: &BoundingSphere, b: &BoundingSphere) -> f32 {
    (a.center - b.center).length() - a.radius - b.radius
}
