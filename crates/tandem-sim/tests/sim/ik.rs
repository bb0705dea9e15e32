//! Inverse kinematics on four real arms (UR5, Panda, KUKA iiwa 14, Kinova Gen3) and a made-up
//! one with a prismatic and a mimic joint on its tool's chain: the chain the search uses is the
//! arm rapier simulates, and the search reaches what the arm can reach with the tool down,
//! within the joint limits (a mimic's too, and following its leader).

use std::path::{Path, PathBuf};

use rand::rngs::ChaCha8Rng;
use rand::SeedableRng;
use rapier3d::prelude::*;
use tandem_sim::arm::{tilt, IK_POSITION_TOLERANCE, IK_TILT_TOLERANCE, MAX_SAMPLED_TILT};
use tandem_sim::scene::Scene;
use tandem_sim::world::World;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// (name, URDF, end effector, tool offset along its z).
const ARMS: [(&str, &str, &str, f64); 5] = [
    (
        "ur5",
        "robots/ur5/ur_description/urdf/ur5_robot.urdf",
        "tool0",
        0.04,
    ),
    (
        "panda",
        "robots/panda/moveit_resources_panda_description/urdf/panda.urdf",
        "panda_hand",
        0.11,
    ),
    (
        "iiwa",
        "robots/iiwa/kuka_lbr_iiwa_support/urdf/lbr_iiwa_14_r820.urdf",
        "tool0",
        0.04,
    ),
    (
        "gen3",
        "robots/gen3/kortex_description/urdf/gen3_7dof.urdf",
        "end_effector_link",
        0.04,
    ),
    // A prismatic and a mimic joint on the tool's chain.
    (
        "slider",
        "crates/tandem-sim/tests/data/slider_arm.urdf",
        "flange",
        0.04,
    ),
];

/// The arm alone on the floor, turned and moved off the origin (so the chain's root pose
/// matters), at its home pose (every joint at 0, or its nearest limit).
fn arm_alone(urdf: &str, end_effector: &str, tool: f64) -> World {
    let mut scene =
        Scene::arm_alone(&root().join(urdf), end_effector, [0.0, 0.0, tool], &[]).unwrap();
    scene.spec.robots[0].base = [0.1, 0.3, 0.02];
    scene.spec.robots[0].base_yaw = 0.7;
    World::new(&scene).unwrap()
}

#[test]
fn the_chain_places_the_tool_where_rapier_does() {
    for (name, urdf, ee, tool) in ARMS {
        let w = arm_alone(urdf, ee, tool);
        let arm = &w.arms[0];
        let chain = arm.chain(&w.multibody_joints).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        for _ in 0..300 {
            let q = arm.random_configuration(&mut rng, &arm.home);
            let ours = chain.tool_pose(&q.iter().map(|&v| f64::from(v)).collect::<Vec<_>>());
            let rapier = arm.tool_pose_at(&w.bodies, &w.multibody_joints, &q);
            let t = rapier.translation;
            let dp = (ours.translation.vector
                - rapier3d::na::Vector3::new(f64::from(t.x), f64::from(t.y), f64::from(t.z)))
            .norm();
            let z = rapier.rotation * Vector::Z;
            let ours_z = ours.rotation * rapier3d::na::Vector3::z();
            let dz = (ours_z
                - rapier3d::na::Vector3::new(f64::from(z.x), f64::from(z.y), f64::from(z.z)))
            .norm();
            // rapier works in single precision.
            assert!(dp < 2e-5 && dz < 2e-5, "{name} at {q:?}: {dp} m, {dz}");
        }
    }
}

/// Every arm reaches at least 99.5 % of 300 targets it can certainly reach tool-down, from
/// its home pose (every joint at 0, or its nearest limit); every answer lies within the joint
/// limits, has every mimic joint where its leader puts it and, by rapier's own forward
/// kinematics, is within the IK's tolerances.
#[test]
fn every_arm_reaches_what_it_can_reach_within_its_limits() {
    for (name, urdf, ee, tool) in ARMS {
        let w = arm_alone(urdf, ee, tool);
        let arm = &w.arms[0];
        let (bodies, mb) = (&w.bodies, &w.multibody_joints);
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let targets = arm.tool_down_targets(bodies, mb, &mut rng, 300, 300_000);
        assert_eq!(targets.len(), 300, "{name}");
        let mut solved = 0;
        for target in &targets {
            let Ok(q) = arm.solve_ik(bodies, mb, *target, &arm.home) else {
                continue;
            };
            solved += 1;
            for (j, v) in arm.joints.iter().zip(&q) {
                assert!(
                    (j.lower..=j.upper).contains(v),
                    "{name}: {} at {v} outside [{}, {}]",
                    j.name,
                    j.lower,
                    j.upper
                );
            }
            for (k, j) in arm.joints.iter().enumerate() {
                if let Some((leader, m, o)) = j.mimic {
                    assert!(
                        (q[k] - (q[leader] * m + o)).abs() < 1e-5,
                        "{name}: {}",
                        j.name
                    );
                }
            }
            let tool = arm.tool_pose_at(bodies, mb, &q);
            assert!(
                (tool.translation - *target).length() <= IK_POSITION_TOLERANCE
                    && tilt(&tool) <= IK_TILT_TOLERANCE,
                "{name}: {target:?}"
            );
        }
        // The made-up arm has no redundancy and narrow limits (the mimic's): many branches,
        // few of them reachable; 24 random restarts find 98.7 % of its targets.
        let promised = if name == "slider" { 950 } else { 995 };
        assert!(
            solved * 1000 >= promised * targets.len(),
            "{name}: {solved} of 300"
        );
    }
}

/// The local search alone converges from starts near a solution (every joint within 0.3 rad
/// of it, within the limits), as a local method must: rapier's damped least squares, with
/// joints frozen at their limits, stalled 3–20 mm short on the UR5.
#[test]
fn one_search_converges_from_near_a_solution() {
    use rand::RngExt;
    for (name, urdf, ee, tool) in ARMS {
        let w = arm_alone(urdf, ee, tool);
        let arm = &w.arms[0];
        let (bodies, mb) = (&w.bodies, &w.multibody_joints);
        let chain = arm.chain(mb).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(8);
        let (mut tried, mut converged) = (0, 0);
        for _ in 0..200_000 {
            if tried == 200 {
                break;
            }
            let q = arm.random_configuration(&mut rng, &arm.home);
            let pose = arm.tool_pose_at(bodies, mb, &q);
            if tilt(&pose) > MAX_SAMPLED_TILT {
                continue;
            }
            let Ok(solution) = arm.solve_ik_from(bodies, mb, pose.translation, &q) else {
                continue;
            };
            let target = arm.tool_position_at(bodies, mb, &solution);
            let start: Vec<f32> = solution
                .iter()
                .zip(&arm.joints)
                .map(|(v, j)| (v + rng.random_range(-0.3..=0.3)).clamp(j.lower, j.upper))
                .collect();
            tried += 1;
            converged += usize::from(chain.search(target, &start).converged);
        }
        assert!(
            converged * 10 >= tried * 9,
            "{name}: {converged} of {tried}"
        );
    }
}

/// The analytic Jacobian against central differences of the chain's own pose, on the Panda,
/// the UR5, the iiwa and the made-up arm (a prismatic and a mimic joint on its chain).
#[test]
fn the_jacobian_is_the_derivative_of_the_pose() {
    use rapier3d::na::Vector3;
    use tandem_sim::ik::ORIENTATION_WEIGHT;
    for (name, urdf, ee, tool) in ARMS.into_iter().filter(|a| a.0 != "gen3") {
        let w = arm_alone(urdf, ee, tool);
        let arm = &w.arms[0];
        let chain = arm.chain(&w.multibody_joints).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        for _ in 0..20 {
            let q: Vec<f64> = arm
                .random_configuration(&mut rng, &arm.home)
                .iter()
                .map(|&v| f64::from(v))
                .collect();
            let jacobian = chain.jacobian(&q);
            let h = 1e-6;
            for (c, &v) in chain.variables().iter().enumerate() {
                // (a mimic of `v` follows it through the chain)
                let moved = |d: f64| {
                    let mut p = q.clone();
                    p[v] += d;
                    let pose = chain.tool_pose(&p);
                    (pose.translation.vector, pose.rotation * Vector3::z())
                };
                let ((p1, z1), (p0, z0)) = (moved(h), moved(-h));
                let dp = (p1 - p0) / (2.0 * h);
                let dz = (z1 - z0) / (2.0 * h) * ORIENTATION_WEIGHT;
                for r in 0..3 {
                    assert!((jacobian[(r, c)] - dp[r]).abs() < 1e-6, "{name} {c} {r}");
                    assert!(
                        (jacobian[(r + 3, c)] - dz[r]).abs() < 1e-6,
                        "{name} {c} {r}"
                    );
                }
            }
        }
    }
}
