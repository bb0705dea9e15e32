//! The arm and the hand in the desktop scene: reaching, picking and placing, speed, the hand
//! moving an object, determinism.

use std::path::{Path, PathBuf};

use rapier3d::prelude::*;
use tandem_sim::pick::{estimate, estimate_and_execute, Outcome, PickPlace};
use tandem_sim::scene::{AreaSpec, Scene};
use tandem_sim::trajectory::Segment;
use tandem_sim::world::World;

fn scene_path() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes/desktop_assembly.toml")
}

fn desktop() -> Scene {
    Scene::load(&scene_path()).unwrap()
}

fn with_speed(scale: f64) -> Scene {
    let mut s = desktop();
    s.spec.robot.speed_scale = scale;
    s
}

/// Drives the arm along one segment to `q` and lets it settle.
fn move_to(w: &mut World, q: &[f32]) {
    let start = w.arm.joint_positions(&w.multibody_joints);
    let (v, a) = w.arm.limits();
    let seg = Segment::fastest(&start, q, &v, &a);
    let (mut p, mut vel) = (Vec::new(), Vec::new());
    for k in 0..((seg.duration / w.dt) as usize + 240) {
        seg.sample(k as f32 * w.dt, &mut p, &mut vel);
        w.arm.set_targets(&mut w.multibody_joints, &p, &vel);
        w.step();
    }
}

#[test]
fn the_arm_reaches_reachable_targets_and_reports_unreachable_ones() {
    let mut w = World::new(&desktop()).unwrap();
    for target in [
        [-0.3, -0.1, 0.05],
        [0.3, 0.0, 0.2],
        [0.0, 0.1, 0.02],
        [0.2, -0.25, 0.1],
    ] {
        let target = Vector::new(target[0], target[1], target[2]);
        let seed = w.arm.joint_positions(&w.multibody_joints);
        let q = w
            .arm
            .solve_ik(&w.bodies, &w.multibody_joints, target, &seed)
            .unwrap();
        move_to(&mut w, &q);
        let tool = w.arm.tool_pose(&w.bodies);
        assert!(
            (tool.translation - target).length() < 0.005,
            "{target:?}: tool at {:?}",
            tool.translation
        );
        let down = (tool.rotation * Vector::Z).dot(-Vector::Z);
        assert!(down > 0.999, "the tool points down: {down}");
    }
    // Two metres away, and below the table's far edge: out of reach, with how close it got.
    let seed = w.arm.joint_positions(&w.multibody_joints);
    let e = w
        .arm
        .solve_ik(
            &w.bodies,
            &w.multibody_joints,
            Vector::new(2.0, 0.0, 0.1),
            &seed,
        )
        .unwrap_err();
    assert!(e.position_error > 0.5, "{e:?}");
    let far = AreaSpec {
        name: "far".into(),
        center: [0.69, -0.49],
        size: [0.02, 0.02],
    };
    match PickPlace::plan(&w, 0, &far)
        .map(|_| ())
        .unwrap_err()
        .outcome
    {
        Outcome::Unreachable { waypoint, .. } => {
            assert!(waypoint.starts_with("pre-place") || waypoint == "place")
        }
        other => panic!("expected unreachable, got {other:?}"),
    }
}

#[test]
fn the_robot_picks_and_places_every_object_of_the_desktop_scene() {
    let scene = desktop();
    let mut w = World::new(&scene).unwrap();
    for (i, o) in scene.spec.objects.iter().enumerate() {
        let area = scene.area_of(&o.name).unwrap().clone();
        let r = estimate_and_execute(&mut w, i, &area);
        assert_eq!(r.executed.outcome, Outcome::Placed, "{}: {r:?}", o.name);
        // Measured in a copy of the world before the real run: the same physics, the same time.
        assert!(
            (r.estimate.duration_s - r.executed.duration_s).abs() < 0.05,
            "{}: {r:?}",
            o.name
        );
        assert!(
            r.executed.duration_s > 1.0 && r.executed.duration_s < 10.0,
            "{}: {r:?}",
            o.name
        );
        let c = w.object_position(i);
        assert!((c.x - area.center[0] as f32).abs() <= area.size[0] as f32 / 2.0);
        assert!((c.y - area.center[1] as f32).abs() <= area.size[1] as f32 / 2.0);
    }
}

#[test]
fn durations_fall_as_the_speed_scale_rises() {
    let mut last = f64::INFINITY;
    for scale in [0.5, 1.0, 2.0] {
        let scene = with_speed(scale);
        let w = World::new(&scene).unwrap();
        let r = estimate(&w, 0, scene.area_of("fan").unwrap());
        assert!(r.placed(), "{scale}: {r:?}");
        assert!(
            r.duration_s < last * 0.9,
            "speed scale {scale}: {} s after {last} s",
            r.duration_s
        );
        last = r.duration_s;
    }
}

#[test]
fn the_same_run_twice_gives_identical_numbers() {
    let run = || {
        let scene = desktop();
        let mut w = World::new(&scene).unwrap();
        let r = estimate_and_execute(&mut w, 2, scene.area_of("tape").unwrap());
        (
            r,
            w.object_position(2).to_array(),
            w.arm.joint_positions(&w.multibody_joints),
        )
    };
    assert_eq!(run(), run());
}

#[test]
fn the_hand_moves_an_object_and_its_distance_to_the_arm_is_measured() {
    use tandem_human::lognormal::Lognormal;
    use tandem_human::model::{ActionModel, Stroke};
    use tandem_human::worker::{ActionGeometry, Worker, WorkerProfile};

    let scene = desktop();
    let mut w = World::new(&scene).unwrap();
    let memory = scene.object_index("memory").unwrap();
    let area = scene.area_of("memory").unwrap();
    let hover = scene.spec.hand.start[2] as f32;
    let start = w.hand_position();
    let object = w.object_position(memory);
    // A worker's true hand path from its start to the memory, then to the memory's area.
    let timing = Stroke {
        axes: vec![
            Lognormal {
                d: 1.0,
                t0: -0.05,
                mu: -0.6,
                sigma: 0.3
            };
            2
        ],
    };
    let action = ActionModel {
        reach: timing.clone(),
        dwell_s: 0.3,
        carry: timing,
    };
    let g = ActionGeometry {
        start: [start.x as f64, start.y as f64],
        object: [object.x as f64, object.y as f64],
        area: [area.center[0], area.center[1]],
    };
    let p = Worker::new(WorkerProfile::efficient(), 1)
        .unwrap()
        .perform(&action, &g, 0.0);
    let steps = ((p.end_s + 0.5) / w.dt as f64) as usize;
    let mut held = false;
    for _ in 0..steps {
        let t = w.time;
        let xy = p.path.position(t);
        // The hand hovers, comes down onto the object to take it, and carries it 2 cm up.
        let z = if t < p.grasp_s {
            hover
        } else if !held {
            2.0 * w.objects[memory].half_extents.z
        } else {
            0.04
        };
        w.move_hand(Vector::new(xy[0] as f32, xy[1] as f32, z));
        if !held && t >= p.grasp_s + 0.1 {
            assert!(w.hand_grasp(memory));
            held = true;
        }
        if held && t >= p.release_s && w.hand.holding.is_some() {
            w.hand_release();
        }
        w.step();
    }
    let c = w.object_position(memory);
    assert!(
        (c.x - area.center[0] as f32).abs() < area.size[0] as f32 / 2.0,
        "memory at {c:?}"
    );
    assert!(
        (c.y - area.center[1] as f32).abs() < area.size[1] as f32 / 2.0,
        "memory at {c:?}"
    );
    assert!(c.z < 0.02, "it rests on the table again: {c:?}");
    // The clearance is a real distance: positive, and never above the hand's distance to the
    // arm's base link.
    assert!(
        w.min_hand_arm_distance > 0.0 && w.min_hand_arm_distance < 1.0,
        "{}",
        w.min_hand_arm_distance
    );
    let base = w.bodies[w.arm.links[1]].translation();
    assert!(w.hand_arm_distance <= (w.hand_position() - base).length());
}

#[test]
fn joint_speeds_stay_within_the_urdf_limits() {
    for scale in [1.0, 2.0] {
        let scene = with_speed(scale);
        let mut w = World::new(&scene).unwrap();
        let mut action = PickPlace::plan(&w, 0, scene.area_of("fan").unwrap()).unwrap();
        let limits: Vec<f32> = w
            .arm
            .joints
            .iter()
            .map(|j| j.max_velocity * scale as f32)
            .collect();
        let mut last = w.arm.joint_positions(&w.multibody_joints);
        let mut peak = vec![0.0f32; last.len()];
        for _ in 0..10_000 {
            let done = action.step(&mut w).is_some();
            let q = w.arm.joint_positions(&w.multibody_joints);
            for j in 0..q.len() {
                peak[j] = peak[j].max((q[j] - last[j]).abs() / w.dt);
            }
            last = q;
            if done {
                break;
            }
        }
        for (j, (p, l)) in peak.iter().zip(&limits).enumerate() {
            // The motors track the planned profile, which peaks exactly at the limit.
            assert!(
                *p <= 1.05 * l,
                "scale {scale}, joint {j}: {p} rad/s against a limit of {l}"
            );
        }
        if scale == 1.0 {
            // The moves are short and mostly acceleration-limited (6 rad/s²); still, one joint
            // gets well into its velocity range. At twice the speed acceleration binds alone.
            assert!(
                peak.iter().zip(&limits).any(|(p, l)| *p > 0.5 * l),
                "some joint runs near its limit: {peak:?}"
            );
        }
    }
}

#[test]
fn a_seven_joint_arm_with_fingers_works_too() {
    // The Panda: 7 revolute joints, asymmetric limits, two prismatic fingers (one a mimic), no
    // <inertial> anywhere.
    let mut scene = desktop();
    scene.urdf = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../robots/panda/moveit_resources_panda_description/urdf/panda.urdf");
    scene.spec.robot.end_effector = "panda_hand".into();
    scene.spec.robot.tool_offset = [0.0, 0.0, 0.11];
    scene.spec.robot.base = [0.0, 0.45, 0.0];
    scene.spec.robot.home = vec![0.0, -0.6, 0.0, -2.4, 0.0, 1.8, 0.785, 0.03, 0.03];
    let mut w = World::new(&scene).unwrap();
    assert_eq!(w.arm.joints.len(), 9);
    assert!(w.arm.joints[8].mimic.is_some());
    let target = Vector::new(0.1, 0.05, 0.12);
    let seed = w.arm.joint_positions(&w.multibody_joints);
    let q = w
        .arm
        .solve_ik(&w.bodies, &w.multibody_joints, target, &seed)
        .unwrap();
    for (j, x) in w.arm.joints.iter().zip(&q) {
        assert!(
            (j.lower..=j.upper).contains(x),
            "{}: {x} outside [{}, {}]",
            j.name,
            j.lower,
            j.upper
        );
    }
    move_to(&mut w, &q);
    assert!((w.arm.tool_pose(&w.bodies).translation - target).length() < 0.005);
    let tape = scene.object_index("tape").unwrap();
    let r = estimate_and_execute(&mut w, tape, scene.area_of("tape").unwrap());
    assert_eq!(r.executed.outcome, Outcome::Placed, "{r:?}");
}
