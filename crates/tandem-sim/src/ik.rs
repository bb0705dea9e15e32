//! Inverse kinematics with the tool pointing down: the arm's chain in double precision, read
//! from the multibody, and a Levenberg–Marquardt search that keeps every joint within its
//! limits. [`crate::arm::Arm::solve_ik`] runs it from several starts and checks each answer
//! by rapier's own forward kinematics.
//!
//! The search minimises `½ |r(q)|²` over `lower ≤ q ≤ upper`, with
//! `r = [p(q) − target, w (z(q) + e_z)]`: the tool's position error and how far its z axis is
//! from straight down (about the tilt angle for a small tilt, and zero only for −Z, so the
//! pointing-up pose is not a solution), `w` [`ORIENTATION_WEIGHT`] metres per radian. A joint
//! at a limit with the gradient pushing it further out is held there for the step (an active
//! set, re-decided at every iteration); the others take the damped Gauss–Newton step, clipped
//! to the limits. The step is accepted if it lowers the cost, else the damping grows.

use rapier3d::na::{
    DMatrix, DVector, Isometry3, Quaternion, Translation3, Unit, UnitQuaternion, Vector3,
};
use rapier3d::prelude::*;

use crate::joint::ArmJoint;

/// Metres of position error one radian of tilt weighs as.
pub const ORIENTATION_WEIGHT: f64 = 0.1;
/// Iterations one search may take.
pub const MAX_ITERATIONS: usize = 100;
/// A search is done when the tool is this close (m) and this upright (rad): well inside the
/// arm's own tolerances, so the single-precision check by rapier passes.
const CONVERGED_POSITION: f64 = 2e-5;
const CONVERGED_TILT: f64 = 2e-4;
/// A search that lowers its cost by less than this fraction in [`STALL_ITERATIONS`] running
/// iterations has settled in a local minimum: give the budget to another start.
const STALL_FRACTION: f64 = 1e-3;
const STALL_ITERATIONS: usize = 6;

/// How a link moves relative to its parent.
#[derive(Debug, Clone, Copy)]
enum Motion {
    Fixed,
    /// Rotation about, or translation along, a unit axis of the joint frame, by the value of
    /// arm joint `joint`.
    Revolute {
        axis: Vector3<f64>,
        joint: usize,
    },
    Prismatic {
        axis: Vector3<f64>,
        joint: usize,
    },
}

/// One link of the tool's chain: `parent * frame1 * motion(q) * frame2⁻¹`, as rapier places it.
#[derive(Debug, Clone)]
struct ChainLink {
    frame1: Isometry3<f64>,
    frame2_inverse: Isometry3<f64>,
    motion: Motion,
}

/// The kinematic chain from the arm's fixed root to its tool, in double precision.
#[derive(Debug, Clone)]
pub struct Chain {
    root: Isometry3<f64>,
    links: Vec<ChainLink>,
    tool: Isometry3<f64>,
    /// Arm joints the search moves: those that move the tool and copy no other.
    variables: Vec<usize>,
    /// Per arm joint: its mimic (leader, multiplier, offset), to follow the leader.
    mimic: Vec<Option<(usize, f64, f64)>>,
    lower: Vec<f64>,
    upper: Vec<f64>,
}

/// The tool's pose and, per variable, how its position and z axis move.
struct Linearised {
    position: Vector3<f64>,
    z_axis: Vector3<f64>,
    /// 6 × variables: d position / dq over d z / dq.
    jacobian: DMatrix<f64>,
}

/// What one search ended with.
#[derive(Debug, Clone)]
pub struct Search {
    /// Every arm joint: the variables as found, mimic joints following their leaders, the
    /// others as given.
    pub q: Vec<f32>,
    pub position_error: f64,
    pub tilt_error: f64,
    pub converged: bool,
    pub iterations: usize,
}

/// How far a z axis is from pointing straight down, radians.
fn tilt(z_axis: &Vector3<f64>) -> f64 {
    z_axis.dot(&-Vector3::z()).clamp(-1.0, 1.0).acos()
}

pub(crate) fn isometry(pose: &Pose) -> Isometry3<f64> {
    let t = pose.translation.to_array().map(f64::from);
    let [x, y, z, w] = pose.rotation.to_array().map(f64::from);
    Isometry3::from_parts(
        Translation3::new(t[0], t[1], t[2]),
        UnitQuaternion::from_quaternion(Quaternion::new(w, x, y, z)),
    )
}

impl Chain {
    /// The chain from `multibody`'s root to link `ee_link` and on to `tool` (in that link's
    /// body), moved by `joints`; `None` if a joint on it moves in a way an arm's URDF cannot
    /// give (more than one degree of freedom) or its limits leave no room.
    pub fn of(
        joints: &[ArmJoint],
        multibody: &Multibody,
        ee_link: usize,
        tool: &Pose,
    ) -> Option<Chain> {
        let branch = multibody.kinematic_branch(ee_link);
        let (&root_id, rest) = branch.split_first()?;
        let root = isometry(&multibody.link(root_id)?.joint.body_to_parent());
        let mut links = Vec::with_capacity(rest.len());
        for &id in rest {
            let data = &multibody.link(id)?.joint.data;
            let free = !data.locked_axes.bits() & 0b11_1111;
            let motion = match free.count_ones() {
                0 => Motion::Fixed,
                1 => {
                    let i = free.trailing_zeros() as usize;
                    let axis = Vector3::ith(i % 3, 1.0);
                    let joint = joints.iter().position(|j| j.link_id == id)?;
                    if i < 3 {
                        Motion::Prismatic { axis, joint }
                    } else {
                        Motion::Revolute { axis, joint }
                    }
                }
                _ => return None,
            };
            links.push(ChainLink {
                frame1: isometry(&data.local_frame1),
                frame2_inverse: isometry(&data.local_frame2).inverse(),
                motion,
            });
        }
        let variables = (0..joints.len())
            .filter(|&k| joints[k].moves_tool && joints[k].mimic.is_none())
            .collect();
        let mut lower: Vec<f64> = joints.iter().map(|j| f64::from(j.lower)).collect();
        let mut upper: Vec<f64> = joints.iter().map(|j| f64::from(j.upper)).collect();
        // A mimic joint's limits bound its leader: q_m = m q_l + o within [lo, hi].
        for j in joints {
            let Some((leader, m, o)) = j.mimic else {
                continue;
            };
            let (m, o) = (f64::from(m), f64::from(o));
            if m == 0.0 {
                continue;
            }
            let a = (f64::from(j.lower) - o) / m;
            let b = (f64::from(j.upper) - o) / m;
            lower[leader] = lower[leader].max(a.min(b));
            upper[leader] = upper[leader].min(a.max(b));
        }
        if (0..lower.len()).any(|k| lower[k].partial_cmp(&upper[k]).is_none_or(|o| o.is_gt())) {
            return None;
        }
        Some(Chain {
            root,
            links,
            tool: isometry(tool),
            variables,
            mimic: joints
                .iter()
                .map(|j| j.mimic.map(|(l, m, o)| (l, f64::from(m), f64::from(o))))
                .collect(),
            lower,
            upper,
        })
    }

    /// Arm joint `k`'s value in `q`, a mimic joint following its leader.
    fn value(&self, q: &[f64], k: usize) -> f64 {
        match self.mimic[k] {
            Some((leader, multiplier, offset)) => q[leader] * multiplier + offset,
            None => q[k],
        }
    }

    /// How `link` moves at `q` (identity for a fixed one).
    fn motion(&self, link: &ChainLink, q: &[f64]) -> Isometry3<f64> {
        match link.motion {
            Motion::Fixed => Isometry3::identity(),
            Motion::Revolute { axis, joint } => Isometry3::from_parts(
                Translation3::identity(),
                UnitQuaternion::from_axis_angle(&Unit::new_unchecked(axis), self.value(q, joint)),
            ),
            Motion::Prismatic { axis, joint } => Isometry3::from_parts(
                Translation3::from(axis * self.value(q, joint)),
                UnitQuaternion::identity(),
            ),
        }
    }

    /// The tool centre point's pose with the arm's joints at `q`.
    pub fn tool_pose(&self, q: &[f64]) -> Isometry3<f64> {
        let mut pose = self.root;
        for link in &self.links {
            pose = pose * link.frame1 * self.motion(link, q) * link.frame2_inverse;
        }
        pose * self.tool
    }

    /// The arm joints the search moves (the columns of [`Chain::jacobian`]).
    pub fn variables(&self) -> &[usize] {
        &self.variables
    }

    /// The 6 × variables Jacobian at `q`: d position / dq over w · d z axis / dq.
    pub fn jacobian(&self, q: &[f64]) -> DMatrix<f64> {
        self.linearise(q).jacobian
    }

    /// The tool's position and z axis at `q` with their derivatives in the variables.
    fn linearise(&self, q: &[f64]) -> Linearised {
        // First the joint frames (origin, world axis, which joint), then the tool.
        let mut pose = self.root;
        let mut axes: Vec<(Vector3<f64>, Vector3<f64>, Motion)> =
            Vec::with_capacity(self.links.len());
        for link in &self.links {
            let joint_frame = pose * link.frame1;
            if let Motion::Revolute { axis, .. } | Motion::Prismatic { axis, .. } = link.motion {
                axes.push((
                    joint_frame.translation.vector,
                    joint_frame.rotation * axis,
                    link.motion,
                ));
            }
            pose = joint_frame * self.motion(link, q) * link.frame2_inverse;
        }
        let tool = pose * self.tool;
        let position = tool.translation.vector;
        let z_axis = tool.rotation * Vector3::z();
        let mut jacobian = DMatrix::zeros(6, self.variables.len());
        for (origin, axis, motion) in axes {
            let (joint, dp, dz) = match motion {
                Motion::Revolute { joint, .. } => {
                    (joint, axis.cross(&(position - origin)), axis.cross(&z_axis))
                }
                Motion::Prismatic { joint, .. } => (joint, axis, Vector3::zeros()),
                Motion::Fixed => continue,
            };
            // A mimic joint moves with its leader, scaled.
            let (variable, scale) = match self.mimic[joint] {
                Some((leader, multiplier, _)) => (leader, multiplier),
                None => (joint, 1.0),
            };
            let Some(column) = self.variables.iter().position(|&v| v == variable) else {
                continue;
            };
            for r in 0..3 {
                jacobian[(r, column)] += scale * dp[r];
                jacobian[(r + 3, column)] += scale * ORIENTATION_WEIGHT * dz[r];
            }
        }
        Linearised {
            position,
            z_axis,
            jacobian,
        }
    }

    /// `r`: the position error over the weighted distance of the z axis from straight down.
    fn residual(
        position: &Vector3<f64>,
        z_axis: &Vector3<f64>,
        target: &Vector3<f64>,
    ) -> DVector<f64> {
        let dp = position - target;
        let dz = (z_axis + Vector3::z()) * ORIENTATION_WEIGHT;
        DVector::from_column_slice(&[dp.x, dp.y, dp.z, dz.x, dz.y, dz.z])
    }

    /// One bounded Levenberg–Marquardt search for the tool at `target` pointing down, from
    /// `start` (every arm joint: the variables are brought within their limits first, mimic
    /// joints follow their leaders, the others are kept).
    pub fn search(&self, target: Vector, start: &[f32]) -> Search {
        let target = Vector3::new(
            f64::from(target.x),
            f64::from(target.y),
            f64::from(target.z),
        );
        let mut q: Vec<f64> = start.iter().map(|&v| f64::from(v)).collect();
        for &v in &self.variables {
            q[v] = q[v].clamp(self.lower[v], self.upper[v]);
        }
        let mut at = self.linearise(&q);
        let mut r = Self::residual(&at.position, &at.z_axis, &target);
        let mut cost = r.norm_squared();
        let mut damping = 1e-3;
        let mut iterations = 0;
        let mut stalled_since = (0, cost);
        while iterations < MAX_ITERATIONS && !Self::converged(&at, &target) {
            iterations += 1;
            let gradient = at.jacobian.transpose() * &r;
            let free: Vec<usize> = (0..self.variables.len())
                .filter(|&c| {
                    let v = self.variables[c];
                    !(q[v] <= self.lower[v] && gradient[c] > 0.0
                        || q[v] >= self.upper[v] && gradient[c] < 0.0)
                })
                .collect();
            if free.is_empty() {
                break;
            }
            let j = at.jacobian.select_columns(free.iter());
            let g = j.transpose() * &r;
            let h = j.transpose() * &j;
            let mut accepted = false;
            for _ in 0..12 {
                let mut damped = h.clone();
                for d in 0..free.len() {
                    damped[(d, d)] += damping;
                }
                let Some(step) = damped.cholesky().map(|c| c.solve(&(-&g))) else {
                    damping *= 4.0;
                    continue;
                };
                let mut trial = q.clone();
                for (d, &c) in free.iter().enumerate() {
                    let v = self.variables[c];
                    trial[v] = (q[v] + step[d]).clamp(self.lower[v], self.upper[v]);
                }
                // The pose alone decides; the Jacobian only where the step is taken.
                let pose = self.tool_pose(&trial);
                let z_axis = pose.rotation * Vector3::z();
                let trial_cost =
                    Self::residual(&pose.translation.vector, &z_axis, &target).norm_squared();
                if trial_cost < cost {
                    at = self.linearise(&trial);
                    r = Self::residual(&at.position, &at.z_axis, &target);
                    (q, cost) = (trial, r.norm_squared());
                    damping = (damping / 3.0).max(1e-9);
                    accepted = true;
                    break;
                }
                damping *= 4.0;
            }
            if !accepted {
                break;
            }
            if iterations - stalled_since.0 >= STALL_ITERATIONS {
                if cost > stalled_since.1 * (1.0 - STALL_FRACTION) {
                    break;
                }
                stalled_since = (iterations, cost);
            }
        }
        // Mimic joints follow their leaders in the answer too (rapier checks every joint).
        for k in 0..q.len() {
            if self.mimic[k].is_some() {
                q[k] = self.value(&q, k);
            }
        }
        Search {
            q: q.iter().map(|&v| v as f32).collect(),
            position_error: (at.position - target).norm(),
            tilt_error: tilt(&at.z_axis),
            converged: Self::converged(&at, &target),
            iterations,
        }
    }

    fn converged(at: &Linearised, target: &Vector3<f64>) -> bool {
        (at.position - target).norm() < CONVERGED_POSITION && tilt(&at.z_axis) < CONVERGED_TILT
    }
}
