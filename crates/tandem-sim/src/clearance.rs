//! Whether two arms' motions can share the world. Each arm's path is a polyline in joint
//! space (its segments are straight lines there, see [`crate::trajectory`]); it is sampled
//! finely enough that no point of the arm moves more than a few centimetres between samples,
//! and at every sample each link's collision shapes — as the capsules that enclose them — and
//! the part it carries (as a ball) are placed by forward kinematics, with nothing stepped. Two paths keep clear when no sample of
//! one comes within a clearance of any sample of the other: that does not depend on when
//! either arm is where, so it holds however safety slows or stops either of them.

use rapier3d::parry::bounding_volume::BoundingSphere;
use rapier3d::prelude::*;

use crate::capsule::Capsule;
use crate::world::World;

/// The largest change of any joint between two samples of a path, radians (or metres). A
/// point of an arm moves at most Σ ρ_j · step between samples (ρ_j its distance from joint
/// j's axis): under 2.5 cm for an arm of 2.5 m of summed lever arms (a UR5 at full stretch).
pub const SAMPLE_STEP: f32 = 0.01;

/// The clearance two arms' paths must keep, metres: twice the half-spacing of the samples
/// (so the true clearance is still above about 2.5 cm) plus a few millimetres of tracking.
pub const ARM_CLEARANCE_M: f32 = 0.05;

/// One configuration on an arm's path, and the object it carries there, if any.
#[derive(Debug, Clone, PartialEq)]
pub struct PathPoint {
    pub q: Vec<f32>,
    pub carrying: Option<usize>,
}

/// A capsule where a path sample puts it, with its bounding sphere.
#[derive(Debug, Clone, Copy)]
struct Placed {
    capsule: Capsule,
    sphere: BoundingSphere,
}

/// The space an arm takes along a path: the placed capsules of each sample, and each
/// sample's bounding sphere, and for each sample the piece of the path it lies on (piece k
/// leads from corner k to corner k + 1).
#[derive(Debug, Clone, Default)]
pub struct Sweep {
    samples: Vec<(BoundingSphere, Vec<Placed>)>,
    pieces: Vec<usize>,
}

impl Sweep {
    /// The number of sampled configurations.
    pub fn len(&self) -> usize {
        self.samples.len()
    }

    pub fn is_empty(&self) -> bool {
        self.samples.is_empty()
    }

    /// The capsules of sample `i` (the arm's shapes, then the part it carries), none past
    /// the end.
    pub fn capsules(&self, i: usize) -> Vec<Capsule> {
        self.samples
            .get(i)
            .map(|s| s.1.iter().map(|p| p.capsule).collect())
            .unwrap_or_default()
    }

    /// The part of the sweep from piece `k` of its path on; past the last piece, the last
    /// (an arm done moving still stands at its path's end).
    pub fn from_piece(&self, k: usize) -> Sweep {
        let k = k.min(self.pieces.last().copied().unwrap_or(0));
        let first = self
            .pieces
            .iter()
            .position(|p| *p >= k)
            .unwrap_or(self.pieces.len());
        Sweep {
            samples: self.samples[first..].to_vec(),
            pieces: self.pieces[first..].to_vec(),
        }
    }
}

/// The points of a joint-space polyline through `corners`, at most [`SAMPLE_STEP`] apart in
/// every joint, each with its piece (the corner it leaves from); each carries what its
/// piece's end does.
pub fn densify(corners: &[PathPoint]) -> Vec<(usize, PathPoint)> {
    let Some(first) = corners.first() else {
        return Vec::new();
    };
    let mut out = vec![(0, first.clone())];
    for (piece, pair) in corners.windows(2).enumerate() {
        let (a, b) = (&pair[0], &pair[1]);
        let travel =
            a.q.iter()
                .zip(&b.q)
                .map(|(x, y)| (y - x).abs())
                .fold(0.0, f32::max);
        let n = (travel / SAMPLE_STEP).ceil().max(1.0) as usize;
        for k in 1..=n {
            let s = k as f32 / n as f32;
            let q = a.q.iter().zip(&b.q).map(|(x, y)| x + (y - x) * s).collect();
            out.push((
                piece,
                PathPoint {
                    q,
                    carrying: b.carrying,
                },
            ));
        }
    }
    out
}

/// The sweep of arm `arm` of `world` along `path` (its joints in `joints` order; each point
/// with its piece, as [`densify`] gives them).
pub fn sweep(world: &World, arm: usize, path: &[(usize, PathPoint)]) -> Sweep {
    let a = &world.arms[arm];
    // Each collider's capsule, with the link it rides on.
    let shapes: Vec<(usize, Capsule)> = a
        .colliders
        .iter()
        .zip(&a.local_capsules)
        .filter_map(|(h, capsule)| {
            let parent = world.colliders[*h].parent();
            let link = a.links.iter().position(|l| Some(*l) == parent)?;
            Some((link, *capsule))
        })
        .collect();
    let ee = a.links.iter().position(|l| *l == a.ee_body).unwrap_or(0);
    let samples = path
        .iter()
        .map(|(_, p)| {
            let links = a.link_poses_at(&world.bodies, &world.multibody_joints, &p.q);
            let mut placed: Vec<Placed> = shapes
                .iter()
                .map(|(link, capsule)| place(capsule.moved(&links[*link])))
                .collect();
            if let Some(i) = p.carrying {
                // The part under the cup, as the ball around it (its heading in the cup is
                // not known before the grasp).
                let e = world.objects[i].half_extents;
                let center = (links[ee] * a.tool_offset).translation - Vector::Z * e.z;
                placed.push(place(Capsule {
                    a: center,
                    b: center,
                    radius: e.length(),
                }));
            }
            (enclosing(&placed), placed)
        })
        .collect();
    let pieces = path.iter().map(|p| p.0).collect();
    Sweep { samples, pieces }
}

fn place(capsule: Capsule) -> Placed {
    Placed {
        capsule,
        sphere: capsule.sphere(),
    }
}

/// A sphere around every capsule of one sample.
fn enclosing(placed: &[Placed]) -> BoundingSphere {
    if placed.is_empty() {
        return BoundingSphere::new(Vector::ZERO, 0.0);
    }
    let center = placed
        .iter()
        .map(|p| p.sphere.center)
        .fold(Vector::ZERO, |s, c| s + c)
        / placed.len() as f32;
    let radius = placed
        .iter()
        .map(|p| (p.sphere.center - center).length() + p.sphere.radius)
        .fold(0.0, f32::max);
    BoundingSphere::new(center, radius)
}

/// Whether every sample of `a` keeps at least `enough` from every sample of `b`: `Err` with
/// the distance of the first pair of capsules found closer. Capsule distances are computed only
/// where the bounding spheres come within `enough`, so paths far apart cost sphere tests alone.
pub fn keeps_clear(a: &Sweep, b: &Sweep, enough: f32) -> Result<(), f32> {
    // The pairs of shapes whose reach over the whole paths comes within `enough`: the others
    // never do, at any sample.
    let (ra, rb) = (a.reach(), b.reach());
    let near: Vec<(usize, usize)> = (0..ra.len())
        .flat_map(|i| (0..rb.len()).map(move |j| (i, j)))
        .filter(|&(i, j)| !boxes_apart(&ra[i], &rb[j], enough))
        .collect();
    if near.is_empty() {
        return Ok(());
    }
    // Runs of samples first: a pair of runs whose spheres stay `enough` apart holds no pair
    // of samples that comes closer.
    let (ka, kb) = (a.runs(), b.runs());
    for (x, run_a) in ka.iter().enumerate() {
        for (y, run_b) in kb.iter().enumerate() {
            if gap(&run_a.all, &run_b.all) >= enough {
                continue;
            }
            let pairs: Vec<(usize, usize)> = near
                .iter()
                .copied()
                .filter(|&(i, j)| match (run_a.shapes.get(i), run_b.shapes.get(j)) {
                    (Some(Some(p)), Some(Some(q))) => gap(p, q) < enough,
                    _ => false,
                })
                .collect();
            if pairs.is_empty() {
                continue;
            }
            let samples_a = &a.samples[x * RUN..((x + 1) * RUN).min(a.samples.len())];
            let samples_b = &b.samples[y * RUN..((y + 1) * RUN).min(b.samples.len())];
            samples_clear(samples_a, samples_b, &pairs, enough)?;
        }
    }
    Ok(())
}

/// Samples per run in [`keeps_clear`]'s first pass.
const RUN: usize = 8;

/// A run of consecutive samples: a sphere around all of them, and one around each shape's.
struct Run {
    all: BoundingSphere,
    shapes: Vec<Option<BoundingSphere>>,
}

/// Every pair of samples of `a` and `b`, the shapes `pairs` of each.
fn samples_clear(
    a: &[(BoundingSphere, Vec<Placed>)],
    b: &[(BoundingSphere, Vec<Placed>)],
    pairs: &[(usize, usize)],
    enough: f32,
) -> Result<(), f32> {
    for (sa, pa) in a {
        for (sb, pb) in b {
            if gap(sa, sb) >= enough {
                continue;
            }
            for &(i, j) in pairs {
                let (Some(x), Some(y)) = (pa.get(i), pb.get(j)) else {
                    continue;
                };
                if gap(&x.sphere, &y.sphere) >= enough {
                    continue;
                }
                let d = x.capsule.distance(&y.capsule);
                if d < enough {
                    return Err(d);
                }
            }
        }
    }
    Ok(())
}

/// A sphere around `spheres` (none if there are none).
fn around(spheres: impl Iterator<Item = BoundingSphere> + Clone) -> Option<BoundingSphere> {
    let n = spheres.clone().count();
    if n == 0 {
        return None;
    }
    let center = spheres.clone().fold(Vector::ZERO, |s, b| s + b.center) / n as f32;
    let radius = spheres
        .map(|b| (b.center - center).length() + b.radius)
        .fold(0.0, f32::max);
    Some(BoundingSphere::new(center, radius))
}

impl Sweep {
    /// The samples in runs of [`RUN`].
    fn runs(&self) -> Vec<Run> {
        self.samples
            .chunks(RUN)
            .map(|run| {
                let n = run.iter().map(|s| s.1.len()).max().unwrap_or(0);
                let shapes = (0..n)
                    .map(|k| around(run.iter().filter_map(move |s| s.1.get(k).map(|p| p.sphere))))
                    .collect();
                let all = around(run.iter().map(|s| s.0))
                    .unwrap_or_else(|| BoundingSphere::new(Vector::ZERO, 0.0));
                Run { all, shapes }
            })
            .collect()
    }

    /// For each shape (by its place in a sample; a carried part is last), the box around its
    /// bounding spheres over every sample: [min, max].
    fn reach(&self) -> Vec<[Vector; 2]> {
        let n = self.samples.iter().map(|s| s.1.len()).max().unwrap_or(0);
        let mut boxes = vec![
            [
                Vector::splat(f32::INFINITY),
                Vector::splat(f32::NEG_INFINITY)
            ];
            n
        ];
        for (_, placed) in &self.samples {
            for (k, p) in placed.iter().enumerate() {
                let r = Vector::splat(p.sphere.radius);
                boxes[k][0] = boxes[k][0].min(p.sphere.center - r);
                boxes[k][1] = boxes[k][1].max(p.sphere.center + r);
            }
        }
        boxes
    }
}

/// Whether two boxes are at least `enough` apart.
fn boxes_apart(a: &[Vector; 2], b: &[Vector; 2], enough: f32) -> bool {
    let d = (a[0] - b[1]).max(b[0] - a[1]).max(Vector::ZERO);
    d.length() >= enough
}

fn gap(a: &BoundingSphere, b: &BoundingSphere) -> f32 {
    (a.center - b.center).length() - a.radius - b.radius
}
