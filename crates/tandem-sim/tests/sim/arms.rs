//! Several arms in one world: the scene's `[[robots]]`, the capsules the path check uses, the
//! check itself, and the arm–arm clearance the world measures.

use std::path::{Path, PathBuf};

use rapier3d::prelude::*;
use tandem_sim::arm::largest_change;
use tandem_sim::capsule::Capsule;
use tandem_sim::clearance::{densify, keeps_clear, sweep, PathPoint, ARM_CLEARANCE_M};
use tandem_sim::pick::{true_positions, PickPlace};
use tandem_sim::scene::Scene;
use tandem_sim::world::World;

fn scenes() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes")
}

fn two_arms() -> Scene {
    Scene::load(&scenes().join("desktop_two_arms.toml")).unwrap()
}

#[test]
fn a_scene_has_one_robot_or_a_list_never_both_nor_none() {
    let one = std::fs::read_to_string(scenes().join("desktop_assembly.toml")).unwrap();
    let two = std::fs::read_to_string(scenes().join("desktop_two_arms.toml")).unwrap();
    assert_eq!(Scene::from_toml(&one, &scenes()).unwrap().urdfs.len(), 1);
    assert_eq!(Scene::from_toml(&two, &scenes()).unwrap().urdfs.len(), 2);
    let both = one.replacen("[hand]", &format!("{}\n[hand]", robots_of(&two)), 1);
    let e = Scene::from_toml(&both, &scenes()).unwrap_err();
    assert!(e.to_string().contains("not both"), "{e}");
    let none = two.replace(&robots_of(&two), "");
    let e = Scene::from_toml(&none, &scenes()).unwrap_err();
    assert!(e.to_string().contains("has no robot"), "{e}");
    // A bad number names its robot.
    let bad = two.replacen(
        "max_acceleration = 6.0\n\n[hand]",
        "max_acceleration = 0\n\n[hand]",
        1,
    );
    let e = Scene::from_toml(&bad, &scenes()).unwrap_err();
    assert!(
        e.to_string()
            .contains("robots[1].max_acceleration must be > 0"),
        "{e}"
    );
}

/// The `[[robots]]` entries of a scene file.
fn robots_of(text: &str) -> String {
    let start = text.find("[[robots]]").unwrap();
    let end = text.find("[hand]").unwrap();
    text[start..end].to_string()
}

/// Every point of every link of both arms lies inside its capsule, and the capsule distance
/// of two links never exceeds their true distance (it is a lower bound, so the path check is
/// conservative).
#[test]
fn capsules_enclose_the_links_and_bound_their_distance_from_below() {
    let w = World::new(&two_arms()).unwrap();
    let arm = &w.arms[0];
    let mut checked = 0;
    for (h, capsule) in arm.colliders.iter().zip(&arm.local_capsules) {
        let c = &w.colliders[*h];
        let local = c.position_wrt_parent().copied().unwrap_or_default();
        // The mesh links (convex hulls); a primitive's capsule is built from its box.
        let Some(poly) = c.shape().as_convex_polyhedron() else {
            continue;
        };
        checked += 1;
        let seg = rapier3d::parry::shape::Segment::new(capsule.a, capsule.b);
        for p in poly.points() {
            let at = local * *p;
            let d = seg.distance_to_local_point(at, true);
            assert!(d <= capsule.radius + 1e-5, "{d} > {}", capsule.radius);
        }
    }
    assert!(checked >= 6, "the UR5's mesh links: {checked}");
    // Random placements of two links (a seeded walk through poses).
    let (a, b) = (arm.colliders[2], arm.colliders[3]);
    let (ca, cb) = (&w.colliders[a], &w.colliders[b]);
    let (ka, kb) = (Capsule::around(ca.shape()), Capsule::around(cb.shape()));
    let mut x: u64 = 7;
    let mut next = || {
        x = x
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((x >> 33) as f32 / (1u64 << 31) as f32) * 2.0 - 1.0
    };
    let mut closer = 0;
    for _ in 0..300 {
        let pa = Pose::from_parts(
            Vector::new(next(), next(), next()) * 0.4,
            Rotation::from_scaled_axis(Vector::new(next(), next(), next()) * 3.0),
        );
        let pb = Pose::IDENTITY;
        let exact = rapier3d::parry::query::distance(&pa, ca.shape(), &pb, cb.shape())
            .unwrap()
            .distance;
        let bound = ka.moved(&pa).distance(&kb.moved(&pb));
        assert!(bound <= exact + 1e-4, "{bound} > {exact}");
        closer += usize::from(exact - bound < 0.05 && exact > 0.0);
    }
    assert!(
        closer > 30,
        "the bound is too loose to be of use: {closer} of 300"
    );
}

/// Arm 0's motion to an area by arm 1's base passes through where arm 1 stands; to its own
/// side of the desk it does not. The world measures the two arms' clearance each step.
#[test]
fn a_path_through_the_other_arm_is_caught_and_one_clear_of_it_is_not() {
    let scene = two_arms();
    let w = World::new(&scene).unwrap();
    let seen = true_positions(&w);
    let home = |arm: usize| {
        let q = w.arms[arm].joint_positions(&w.multibody_joints);
        sweep(&w, arm, &[(0, PathPoint { q, carrying: None })])
    };
    let path_to = |object: &str, area: &str| {
        let o = scene.object_index(object).unwrap();
        let pick = PickPlace::plan(&w, 0, o, scene.area(area).unwrap(), &seen).unwrap();
        sweep(&w, 0, &densify(&pick.remaining_path(&w)))
    };
    // The fan to its own area (left of the middle): clear of arm 1 at home.
    let own = path_to("fan", "fan_area");
    assert!(own.len() > 50, "a densely sampled path: {}", own.len());
    assert_eq!(keeps_clear(&own, &home(1), ARM_CLEARANCE_M), Ok(()));
    // The label, by arm 1's base on the right, to its area: through arm 1.
    let across = path_to("label", "label_area");
    let e = keeps_clear(&across, &home(1), ARM_CLEARANCE_M).unwrap_err();
    assert!(e < ARM_CLEARANCE_M);
    // Both arms at home, the world's measured clearance is what their shapes say.
    let mut w = w;
    w.step();
    assert!(
        w.arm_arm_distance > 0.1 && w.arm_arm_distance.is_finite(),
        "{}",
        w.arm_arm_distance
    );
}

/// A UR5 and a Panda in one world: each arm is its own multibody, with its own joints, and
/// each plans its own pick-and-place.
#[test]
fn a_ur5_and_a_panda_share_one_world() {
    let two = std::fs::read_to_string(scenes().join("desktop_two_arms.toml")).unwrap();
    let second = two.rfind("[[robots]]").unwrap();
    let end = two.find("[hand]").unwrap();
    let panda = r#"[[robots]]
urdf = "../robots/panda/moveit_resources_panda_description/urdf/panda.urdf"
base = [0.40, 0.45, 0.0]
base_yaw = -1.5708
end_effector = "panda_hand"
tool_offset = [0.0, 0.0, 0.11]
home = [0.0, -0.6, 0.0, -2.4, 0.0, 1.8, 0.785]

"#;
    let text = format!("{}{panda}{}", &two[..second], &two[end..]);
    let scene = Scene::from_toml(&text, &scenes()).unwrap();
    let mut w = World::new(&scene).unwrap();
    assert_eq!(w.arms.len(), 2);
    assert_ne!(w.arms[0].multibody, w.arms[1].multibody);
    assert_eq!(w.arms[0].name, "ur5");
    assert!(
        w.arms[1].joints.len() > w.arms[0].joints.len(),
        "the Panda has 7 + fingers"
    );
    let seen = true_positions(&w);
    let tape = scene.object_index("tape").unwrap();
    let mut pick = PickPlace::plan(&w, 1, tape, scene.area("tape_area").unwrap(), &seen).unwrap();
    assert_eq!(pick.arm(), 1);
    let ur5_before = w.arms[0].joint_positions(&w.multibody_joints);
    let panda_before = w.arms[1].joint_positions(&w.multibody_joints);
    for _ in 0..240 {
        pick.before_step(&mut w);
        w.step();
        pick.after_step(&mut w);
    }
    // The Panda moved; the UR5 held its pose.
    let moved = largest_change(&ur5_before, &w.arms[0].joint_positions(&w.multibody_joints));
    assert!(moved < 0.01, "the UR5 drifted {moved} rad");
    let went = largest_change(
        &panda_before,
        &w.arms[1].joint_positions(&w.multibody_joints),
    );
    assert!(went > 0.05, "the Panda moved only {went} rad");
    assert!(w.arm_arm_distance.is_finite() && w.arm_arm_distance > 0.0);
}

/// The sweep's one-pass forward kinematics places every link where rapier's own forward
/// kinematics does when the arm is really put at those joints.
#[test]
fn one_pass_forward_kinematics_agrees_with_rapiers() {
    let w = World::new(&two_arms()).unwrap();
    let home = w.arms[1].joint_positions(&w.multibody_joints);
    for k in 0..20 {
        let q: Vec<f32> = home
            .iter()
            .enumerate()
            .map(|(j, h)| h + 0.3 * ((k * 7 + j * 3) as f32).sin())
            .collect();
        let predicted = w.arms[1].link_poses_at(&w.bodies, &w.multibody_joints, &q);
        let mut there = w.clone();
        let arm = there.arms[1].clone();
        arm.teleport(&mut there.bodies, &mut there.multibody_joints, &q);
        for (a, body) in predicted.iter().zip(&arm.links) {
            let b = there.bodies[*body].position();
            assert!(
                (a.translation - b.translation).length() < 1e-5,
                "{a:?} {b:?}"
            );
            let same = (a.rotation - b.rotation)
                .length()
                .min((a.rotation + b.rotation).length());
            assert!(same < 1e-5, "{a:?} {b:?}");
        }
    }
}
