//! The arm and the hand in the desktop scene: reaching, picking and placing, speed, the hand
//! moving an object, determinism.

use std::path::{Path, PathBuf};

use rapier3d::prelude::*;
use tandem_human::worker::{ActionGeometry, Worker, WorkerProfile};
use tandem_sim::pick::{estimate, estimate_and_execute, true_positions, Outcome, PickPlace};
use tandem_sim::scene::{AreaSpec, Scene};
use tandem_sim::trajectory::Segment;
use tandem_sim::world::{GraspFailure, World};

fn scene_path() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes/desktop_assembly.toml")
}

fn desktop() -> Scene {
    Scene::load(&scene_path()).unwrap()
}

fn with_speed(scale: f64) -> Scene {
    let mut s = desktop();
    s.spec.robots[0].speed_scale = scale;
    s
}

/// Drives the arm along one segment to `q` and lets it settle.
fn move_to(w: &mut World, q: &[f32]) {
    let start = w.arms[0].joint_positions(&w.multibody_joints);
    let (v, a) = w.arms[0].limits();
    let seg = Segment::fastest(&start, q, &v, &a);
    let (mut p, mut vel) = (Vec::new(), Vec::new());
    for k in 0..((seg.duration / w.dt) as usize + 240) {
        seg.sample(k as f32 * w.dt, &mut p, &mut vel);
        w.arms[0].set_targets(&mut w.multibody_joints, &p, &vel);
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
        let seed = w.arms[0].joint_positions(&w.multibody_joints);
        let q = w.arms[0]
            .solve_ik(&w.bodies, &w.multibody_joints, target, &seed)
            .unwrap();
        move_to(&mut w, &q);
        let tool = w.arms[0].tool_pose(&w.bodies);
        assert!(
            (tool.translation - target).length() < 0.005,
            "{target:?}: tool at {:?}",
            tool.translation
        );
        let down = (tool.rotation * Vector::Z).dot(-Vector::Z);
        assert!(down > 0.999, "the tool points down: {down}");
    }
    // Two metres away, and below the table's far edge: out of reach, with how close it got.
    let seed = w.arms[0].joint_positions(&w.multibody_joints);
    let e = w.arms[0]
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
    match PickPlace::plan(&w, 0, 0, &far, &true_positions(&w))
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

/// The UR5, the Panda and the KUKA iiwa each pick and place every part of the desk from their
/// home pose (the hood too heavy for the cup).
#[test]
fn the_robot_picks_and_places_every_object_of_the_desktop_scene() {
    let scenes = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes");
    for file in [
        "desktop_assembly.toml",
        "desktop_panda.toml",
        "desktop_iiwa.toml",
    ] {
        let scene = Scene::load(&scenes.join(file)).unwrap();
        let mut w = World::new(&scene).unwrap();
        for (i, o) in scene.spec.objects.iter().enumerate() {
            let area = scene.area_of(&o.name).unwrap().clone();
            let r = estimate_and_execute(&mut w, 0, i, &area);
            if o.name == "hood" {
                // 0.5 kg weighs 4.9 N, more than the 4.7 N the suction cup holds: it falls as
                // the lift begins (only the human can close the hood), if the arm reaches it
                // at all (the Panda, 0.82 m from it, and the iiwa, 0.93 m, do not).
                let unreachable = matches!(r.executed.outcome, Outcome::Unreachable { .. });
                assert!(
                    matches!(r.executed.outcome, Outcome::Dropped { .. })
                        || unreachable && file != "desktop_assembly.toml",
                    "{file}: {r:?}"
                );
                continue;
            }
            let what = format!("{file}, {}: {r:?}", o.name);
            assert_eq!(r.executed.outcome, Outcome::Placed, "{what}");
            // Measured in a copy of the world before the real run: the same physics, the same
            // time.
            assert!(
                (r.estimate.duration_s - r.executed.duration_s).abs() < 0.05,
                "{what}"
            );
            assert!(
                r.executed.duration_s > 1.0 && r.executed.duration_s < 10.0,
                "{what}"
            );
            let c = w.object_position(i);
            assert!((c.x - area.center[0] as f32).abs() <= area.size[0] as f32 / 2.0);
            assert!((c.y - area.center[1] as f32).abs() <= area.size[1] as f32 / 2.0);
        }
    }
}

#[test]
fn durations_fall_as_the_speed_scale_rises() {
    let mut last = f64::INFINITY;
    for scale in [0.5, 1.0, 2.0] {
        let scene = with_speed(scale);
        let w = World::new(&scene).unwrap();
        let r = estimate(&w, 0, 0, scene.area_of("fan").unwrap(), &true_positions(&w));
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
        let r = estimate_and_execute(&mut w, 0, 2, scene.area_of("tape").unwrap());
        (
            r,
            w.object_position(2).to_array(),
            w.arms[0].joint_positions(&w.multibody_joints),
        )
    };
    assert_eq!(run(), run());
}

/// Plays a worker's hand path in `w`: the hand hovers, comes down onto the object to take it
/// half-way through the grasp dwell, carries it 2 cm above the table, and sets it down at the
/// end of the carry.
fn play_hand(w: &mut World, object: usize, p: &tandem_human::worker::Performance, hover: f32) {
    let steps = ((p.end_s + 0.5) / w.dt as f64) as usize;
    let half = w.objects[object].half_extents.z;
    let radius = w.hand.radius;
    let mut held = false;
    for _ in 0..steps {
        let t = w.time;
        let xy = p.path.position(t);
        let on_top = 2.0 * half + radius;
        let z = if t < p.arrive_s {
            hover
        } else if t < p.grasp_s {
            on_top
        } else if t < p.release_s - 0.2 {
            on_top + 0.02
        } else {
            on_top + 0.003
        };
        w.move_hand(Vector::new(xy[0] as f32, xy[1] as f32, z));
        if !held && t >= p.grasp_s {
            w.hand_grasp(object).expect("the hand touches the object");
            held = true;
        }
        if held && t >= p.release_s && w.hand.holding.is_some() {
            w.hand_release();
        }
        w.step();
    }
}

fn memory_geometry(w: &World, scene: &Scene) -> (usize, AreaSpec, ActionGeometry) {
    let memory = scene.object_index("memory").unwrap();
    let area = scene.area_of("memory").unwrap().clone();
    let (start, object) = (w.hand_position(), w.object_position(memory));
    let g = ActionGeometry {
        start: [start.x as f64, start.y as f64],
        object: [object.x as f64, object.y as f64],
        area: [area.center[0], area.center[1]],
    };
    (memory, area, g)
}

#[test]
fn the_hand_takes_only_what_it_touches_and_sets_it_down_in_its_area() {
    let scene = desktop();
    let mut w = World::new(&scene).unwrap();
    let hover = scene.spec.hand.start[2] as f32;
    let (memory, area, g) = memory_geometry(&w, &scene);
    // From the hover height the hand cannot take the memory.
    let o = w.object_position(memory);
    w.move_hand(Vector::new(o.x, o.y, hover));
    w.step();
    assert!(matches!(
        w.hand_grasp(memory),
        Err(GraspFailure::NotTouching { distance }) if distance > 0.04
    ));
    let mut w = World::new(&scene).unwrap();
    let p = Worker::new(WorkerProfile::efficient(), 1)
        .unwrap()
        .perform(&g, 0.0);
    play_hand(&mut w, memory, &p, hover);
    let c = w.object_position(memory);
    assert!(w.rests_in(memory, &area), "memory at {c:?}");
    assert!(
        (c.z - w.objects[memory].half_extents.z).abs() < 0.002,
        "on the table: {c:?}"
    );
    // Held in the air, it is not "in" its area.
    let mut lifted = w.clone();
    let top = c + Vector::Z * (w.objects[memory].half_extents.z + lifted.hand.radius);
    lifted.move_hand(top);
    lifted.step();
    lifted.hand_grasp(memory).unwrap();
    lifted.move_hand(top + Vector::Z * 0.05);
    for _ in 0..30 {
        lifted.step();
    }
    assert!(!lifted.rests_in(memory, &area));
    // The clearance is a real distance: positive, and never above the hand's distance to the
    // arm's base link.
    let d = w.separation_from(0, w.hand_position(), w.hand.radius);
    assert!(d > 0.0 && d < 1.0, "{d}");
    let base = w.bodies[w.arms[0].links[1]].translation();
    assert!(d <= (w.hand_position() - base).length());
}

#[test]
fn the_robot_stops_when_the_hand_takes_its_target() {
    let scene = desktop();
    let mut w = World::new(&scene).unwrap();
    let hover = scene.spec.hand.start[2] as f32;
    let (memory, area, g) = memory_geometry(&w, &scene);
    let mut pick = PickPlace::plan(&w, 0, memory, &area, &true_positions(&w)).unwrap();
    let p = Worker::new(WorkerProfile::efficient(), 1)
        .unwrap()
        .perform(&g, 0.0);
    // The robot moves while the hand reaches; the hand gets there first.
    let mut outcome = None;
    let half = w.objects[memory].half_extents.z;
    for _ in 0..((p.end_s + 1.0) / w.dt as f64) as usize {
        let t = w.time;
        let xy = p.path.position(t);
        let z = if t < p.arrive_s {
            hover
        } else {
            2.0 * half + w.hand.radius + 0.02
        };
        w.move_hand(Vector::new(xy[0] as f32, xy[1] as f32, z));
        if t >= p.grasp_s && w.hand.holding.is_none() {
            let o = w.object_position(memory);
            w.move_hand(o + Vector::Z * (half + w.hand.radius));
            w.step();
            w.hand_grasp(memory).unwrap();
        }
        match outcome {
            None => outcome = pick.step(&mut w),
            Some(_) => w.step(),
        }
    }
    let report = outcome.expect("the robot noticed");
    assert!(matches!(report.outcome, Outcome::Conflict), "{report:?}");
    assert_eq!(w.held_by_robot[0], None);
}

#[test]
fn joint_speeds_stay_within_the_urdf_limits() {
    for scale in [1.0, 2.0] {
        let scene = with_speed(scale);
        let mut w = World::new(&scene).unwrap();
        // The four parts the robot may take, one after the other: carries long enough to bring
        // a joint well into its velocity range.
        let limits: Vec<f32> = w.arms[0]
            .joints
            .iter()
            .map(|j| j.max_velocity * scale as f32)
            .collect();
        let mut last = w.arms[0].joint_positions(&w.multibody_joints);
        let mut peak = vec![0.0f32; last.len()];
        for part in ["fan", "memory", "tape", "label"] {
            let object = scene.object_index(part).unwrap();
            let area = scene.area_of(part).unwrap();
            let mut action = PickPlace::plan(&w, 0, object, area, &true_positions(&w)).unwrap();
            for _ in 0..10_000 {
                let done = action.step(&mut w).is_some();
                let q = w.arms[0].joint_positions(&w.multibody_joints);
                for j in 0..q.len() {
                    peak[j] = peak[j].max((q[j] - last[j]).abs() / w.dt);
                }
                last = q;
                if done {
                    break;
                }
            }
        }
        for (j, (p, l)) in peak.iter().zip(&limits).enumerate() {
            // The motors track the planned profile, which peaks exactly at the limit.
            assert!(
                *p <= 1.05 * l,
                "scale {scale}, joint {j}: {p} rad/s against a limit of {l}"
            );
        }
        // The desk's moves are short and acceleration-limited (6 rad/s², no joint past half
        // its speed); a swing of the base by 5.5 rad runs into the velocity limit at full speed
        // (at twice the speed acceleration binds alone), and the motors keep to it there too.
        let from = w.arms[0].joint_positions(&w.multibody_joints);
        let mut to = from.clone();
        to[0] += if from[0] > 0.0 { -5.5 } else { 5.5 };
        let (v, a) = w.arms[0].limits();
        let swing = Segment::fastest(&from, &to, &v, &a);
        let (mut p, mut vel) = (Vec::new(), Vec::new());
        let mut fastest: f32 = 0.0;
        for k in 0..((swing.duration / w.dt) as usize + 240) {
            swing.sample(k as f32 * w.dt, &mut p, &mut vel);
            w.arms[0].set_targets(&mut w.multibody_joints, &p, &vel);
            w.step();
            let q = w.arms[0].joint_positions(&w.multibody_joints);
            fastest = fastest.max((q[0] - last[0]).abs() / w.dt);
            last = q;
        }
        assert!(
            fastest <= 1.05 * limits[0] && (scale != 1.0 || fastest > 0.95 * limits[0]),
            "scale {scale}: the base swung at {fastest} rad/s against {}",
            limits[0]
        );
    }
}

#[test]
fn a_seven_joint_arm_with_fingers_works_too() {
    // The Panda: 7 revolute joints, asymmetric limits, two prismatic fingers (one a mimic), no
    // <inertial> anywhere.
    let mut scene = desktop();
    scene.urdfs[0] = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../robots/panda/moveit_resources_panda_description/urdf/panda.urdf");
    scene.spec.robots[0].end_effector = "panda_hand".into();
    scene.spec.robots[0].tool_offset = [0.0, 0.0, 0.11];
    scene.spec.robots[0].base = [0.0, 0.45, 0.0];
    // robot.home names the arm's seven joints; the fingers may be left out (closed, at their
    // lower limit) or given as one value (the second finger mimics the first).
    let arm = [0.0, -0.6, 0.0, -2.4, 0.0, 1.8, 0.785];
    scene.spec.robots[0].home = arm.to_vec();
    let closed = World::new(&scene).unwrap();
    assert_eq!(closed.arms[0].home[7..], [0.0, 0.0]);
    scene.spec.robots[0].home.push(0.03);
    let mut w = World::new(&scene).unwrap();
    assert_eq!(w.arms[0].joints.len(), 9);
    assert!(w.arms[0].joints[8].mimic.is_some());
    assert_eq!(w.arms[0].home[7..], [0.03, 0.03]);
    let got = w.arms[0].joint_positions(&w.multibody_joints);
    assert!(
        (got[8] - 0.03).abs() < 1e-4,
        "the mimic finger follows: {got:?}"
    );
    // A wrong count names the joints it expects.
    let mut wrong = scene.clone();
    wrong.spec.robots[0].home = vec![0.0; 6];
    let e = World::new(&wrong).err().unwrap().to_string();
    assert!(
        e.contains("has 6 angles")
            && e.contains("panda_joint1")
            && e.contains("panda_joint7")
            && e.contains("panda_finger_joint1")
            && !e.contains("panda_finger_joint2"),
        "{e}"
    );
    let target = Vector::new(0.1, 0.05, 0.12);
    let seed = w.arms[0].joint_positions(&w.multibody_joints);
    let q = w.arms[0]
        .solve_ik(&w.bodies, &w.multibody_joints, target, &seed)
        .unwrap();
    for (j, x) in w.arms[0].joints.iter().zip(&q) {
        assert!(
            (j.lower..=j.upper).contains(x),
            "{}: {x} outside [{}, {}]",
            j.name,
            j.lower,
            j.upper
        );
    }
    move_to(&mut w, &q);
    assert!((w.arms[0].tool_pose(&w.bodies).translation - target).length() < 0.005);
    let tape = scene.object_index("tape").unwrap();
    let r = estimate_and_execute(&mut w, 0, tape, scene.area_of("tape").unwrap());
    assert_eq!(r.executed.outcome, Outcome::Placed, "{r:?}");
}

#[test]
fn the_effort_limits_bound_the_motors() {
    // Held at its home pose, the UR5's shoulder carries about 30 N·m of gravity: within its
    // 150 N·m it holds still; bounded at 5 N·m it sags, and the shortfall names the joint.
    let sag = |effort: Option<f32>| {
        let mut w = World::new(&desktop()).unwrap();
        if let Some(e) = effort {
            w.arms[0].joints[1].max_effort = e;
        }
        let q0 = w.arms[0].joint_positions(&w.multibody_joints);
        for _ in 0..240 {
            w.step();
        }
        let q1 = w.arms[0].joint_positions(&w.multibody_joints);
        ((q1[1] - q0[1]).abs(), w.arms[0].effort_shortfall())
    };
    let (held, none) = sag(None);
    assert!(held < 1e-3, "{held}");
    assert_eq!(none, None);
    let (sagged, short) = sag(Some(5.0));
    assert!(sagged > 0.05, "{sagged}");
    let (joint, ratio) = short.expect("the shoulder cannot carry its weight");
    assert_eq!(joint, 1);
    assert!(ratio > 5.0, "{ratio}");
    // A pick-and-place with that shoulder cannot follow its motion, and says why.
    let mut w = World::new(&desktop()).unwrap();
    w.arms[0].joints[1].max_effort = 5.0;
    let r = estimate(
        &w,
        0,
        0,
        desktop().area_of("fan").unwrap(),
        &true_positions(&w),
    );
    assert!(
        matches!(&r.outcome, Outcome::EffortLimited { joint, .. } if joint == "shoulder_lift_joint"),
        "{r:?}"
    );
}

#[test]
fn too_fast_a_move_drops_the_part_the_cup_holds() {
    // The fan (0.15 kg) on the 4.7 N cup: placed at the scene's speed, dropped at 4×, where the
    // gripper's acceleration asks more of the cup than it holds.
    let fan = |scale: f64| {
        let scene = with_speed(scale);
        let mut w = World::new(&scene).unwrap();
        estimate_and_execute(&mut w, 0, 0, scene.area_of("fan").unwrap()).executed
    };
    assert_eq!(fan(1.0).outcome, Outcome::Placed);
    let fast = fan(4.0);
    assert!(
        matches!(fast.outcome, Outcome::Dropped { load_n } if load_n > 0.15 * 9.81),
        "{fast:?}"
    );
    // A stronger cup holds it.
    let mut scene = with_speed(4.0);
    scene.spec.robots[0].grasp_force_n = 20.0;
    let mut w = World::new(&scene).unwrap();
    let r = estimate_and_execute(&mut w, 0, 0, scene.area_of("fan").unwrap());
    assert_eq!(r.executed.outcome, Outcome::Placed, "{r:?}");
}

#[test]
fn an_idle_arm_sleeps_still_and_its_next_motion_wakes_it() {
    let scene = desktop();
    let mut w = World::new(&scene).unwrap();
    let fan = scene.object_index("fan").unwrap();
    let area = scene.area_of("fan").unwrap().clone();
    // While it moves it may not rest.
    let mut pick = PickPlace::plan(&w, 0, fan, &area, &true_positions(&w)).unwrap();
    for _ in 0..120 {
        assert!(pick.step(&mut w).is_none());
    }
    assert!(w.robot_speed(0) > 0.01);
    w.rest_arm(0);
    assert!(!w.arms[0].asleep(&w.bodies));
    // Done and still, it sleeps: the solver leaves it exactly where it stopped.
    assert_eq!(pick.run(&mut w).outcome, Outcome::Placed);
    let mut slept_at = None;
    for k in 0..480 {
        w.rest_arm(0);
        w.step();
        if w.arms[0].asleep(&w.bodies) {
            slept_at.get_or_insert(k);
        }
    }
    assert!(slept_at.is_some_and(|k| k < 240), "{slept_at:?}");
    let q = w.arms[0].joint_positions(&w.multibody_joints);
    for _ in 0..240 {
        w.step();
    }
    assert_eq!(w.arms[0].joint_positions(&w.multibody_joints), q);
    // A new pick-and-place wakes it and is done as from an awake arm.
    let back = AreaSpec {
        name: "start".into(),
        center: scene.spec.objects[fan].start,
        size: [0.12, 0.12],
    };
    let again = PickPlace::plan(&w, 0, fan, &back, &true_positions(&w)).unwrap();
    assert_eq!(again.run(&mut w).outcome, Outcome::Placed);
    assert!(!w.arms[0].asleep(&w.bodies));
}

/// The lowest height (m) the tool reaches on the straight joint move from `a` to `b`, sampled
/// every 0.02 rad of the joint that moves most.
fn lowest_tool_height(w: &World, a: &[f32], b: &[f32]) -> f32 {
    let n = ((tandem_sim::arm::largest_change(a, b) / 0.02).ceil() as usize).max(1);
    (0..=n)
        .map(|k| {
            let s = k as f32 / n as f32;
            let q: Vec<f32> = a.iter().zip(b).map(|(x, y)| x + s * (y - x)).collect();
            w.arms[0]
                .tool_position_at(&w.bodies, &w.multibody_joints, &q)
                .z
        })
        .fold(f32::INFINITY, f32::min)
}

/// A carry is one straight joint move between the poses 10 cm above the pick and the place.
/// Between IK branches (the elbow flipped, a wrist a turn away) such a move sweeps the tool
/// down through the table and the part under the cup strikes it. IK keeps to the branch of its
/// seed, so over the whole desk every carry stays above its lower end, less 2 cm.
#[test]
fn carries_across_the_desk_keep_the_tool_up() {
    let w = World::new(&desktop()).unwrap();
    let arm = &w.arms[0];
    let mut above = Vec::new();
    for i in 0..7 {
        for j in 0..3 {
            let (x, y) = (-0.55 + i as f32 * 0.55 / 3.0, -0.25 + j as f32 * 0.15);
            above.push(Vector::new(x, y, 0.12));
        }
    }
    let mut carries = 0;
    for a in &above {
        let Ok(qa) = arm.solve_ik(&w.bodies, &w.multibody_joints, *a, &arm.home) else {
            continue;
        };
        for b in &above {
            let qb = arm
                .solve_ik(&w.bodies, &w.multibody_joints, *b, &qa)
                .unwrap();
            let low = lowest_tool_height(&w, &qa, &qb);
            assert!(low > 0.10, "{a:?} -> {b:?}: the tool comes down to {low} m");
            carries += 1;
        }
    }
    assert!(carries > 300, "{carries}");
}

/// The UR5's eleven URDF links: `world`, `base`, `ee_link` and `tool0` hang on fixed joints
/// and ride on their parents' bodies, which leaves seven; `base_link` rides on `world`. The
/// arm's mass is the URDF's (its inertials, and `ee_link`'s geometry at 1000 kg/m³, which it
/// has instead), and each link sits where its fixed joint puts it.
#[test]
fn links_on_fixed_joints_ride_on_their_parents_bodies() {
    let scene = desktop();
    let w = World::new(&scene).unwrap();
    let arm = &w.arms[0];
    let model = tandem_sim::robot::RobotModel::load(&scene.urdfs[0], &Default::default()).unwrap();
    let bodies: std::collections::HashSet<_> = arm.links.iter().collect();
    assert_eq!((arm.links.len(), bodies.len()), (11, 7));
    let link = |name: &str| model.link_index(name).unwrap();
    assert_eq!(arm.links[link("tool0")], arm.links[link("wrist_3_link")]);
    assert_eq!(arm.links[link("base_link")], arm.links[link("world")]);
    let inertial: f32 = model
        .urdf
        .links
        .iter()
        .map(|l| l.inertial.mass.value as f32)
        .sum();
    let ee_geometry: f32 = model.shapes[link("ee_link")]
        .iter()
        .map(|s| s.shape.mass_properties(1000.0).mass())
        .sum();
    let total: f32 = bodies.iter().map(|b| w.bodies[**b].mass()).sum();
    assert!(
        (total - (inertial + ee_geometry)).abs() < 1e-4,
        "{total} kg against {inertial} + {ee_geometry}"
    );
    // tool0 is 8.23 cm along wrist_3's y axis, turned -90° about x.
    let fixed = model
        .urdf
        .joints
        .iter()
        .find(|j| j.child.link == "tool0")
        .unwrap();
    let [x, y, z] = fixed.origin.xyz.0.map(|v| v as f32);
    let [r, p, yaw] = fixed.origin.rpy.0.map(|v| v as f32);
    let origin = Pose::from_parts(
        Vector::new(x, y, z),
        Rotation::from_euler(rapier3d::math::glamx::EulerRot::ZYX, yaw, p, r),
    );
    let expected = arm.link_pose(&w.bodies, link("wrist_3_link")) * origin;
    let got = arm.link_pose(&w.bodies, link("tool0"));
    assert!((got.translation - expected.translation).length() < 1e-5);
    assert!(
        got.rotation.dot(expected.rotation).abs() > 1.0 - 1e-5,
        "{got:?} against {expected:?}"
    );
}

/// The stopping tests (ISO 10218-1 Annex B style) in the physics: a faster arm takes longer
/// and goes farther to stop, never faster than its time law allows, and the model the safety
/// monitor uses bounds every test.
#[test]
fn the_stopping_tests_measure_the_arm_and_their_model_bounds_them() {
    use tandem_sim::stopping::{stopping_tests, StoppingModel, TEST_SPEEDS};
    let scene = desktop();
    let w = World::new(&scene).unwrap();
    let fan = scene.object_index("fan").unwrap();
    let tests = stopping_tests(&w, 0, Some(fan));
    assert_eq!(tests.len(), 2 * TEST_SPEEDS.len() - 1);
    let braking = w.arms[0].braking_time() as f64;
    let model = StoppingModel::bounding(braking, &tests);
    for t in &tests {
        let k = t.speed_fraction as f64;
        assert!(
            t.stop_time_s.is_finite() && t.speed_mps > 0.1 * k as f32,
            "{t:?}"
        );
        // The override falls at 1/T_b: no stop is shorter than k T_b (less a step).
        assert!(t.stop_time_s as f64 >= k * braking - 1.0 / 240.0, "{t:?}");
        assert!(
            model.time(k) >= t.stop_time_s as f64 - 1e-9,
            "{t:?} {model:?}"
        );
        assert!(
            model.distance(k, t.speed_mps as f64 / k) >= t.stop_distance_m as f64 - 1e-9,
            "{t:?} {model:?}"
        );
    }
    let unloaded: Vec<_> = tests.iter().filter(|t| t.payload_kg == 0.0).collect();
    assert!(unloaded.windows(2).all(
        |p| p[1].stop_time_s > p[0].stop_time_s && p[1].stop_distance_m > p[0].stop_distance_m
    ));
    assert!(tests.iter().any(|t| (t.payload_kg - 0.15).abs() < 1e-3));
}

/// An arm held at override 0 gives its action up after 10 s without a break (its controller
/// reports it; the plan can give the action to someone else); one slowed to 5 % goes on.
#[test]
fn an_arm_stopped_ten_seconds_gives_its_action_up_and_a_slowed_one_does_not() {
    let scene = desktop();
    let fan = scene.object_index("fan").unwrap();
    let area = scene.area_of("fan").unwrap().clone();
    let run = |k: f32| {
        let mut w = World::new(&scene).unwrap();
        let mut pick = PickPlace::plan(&w, 0, fan, &area, &true_positions(&w)).unwrap();
        pick.set_speed_override(k);
        for _ in 0..(30.0 / w.dt) as usize {
            if let Some(r) = pick.step(&mut w) {
                return (r.outcome, w.time);
            }
        }
        (Outcome::TimedOut, f64::INFINITY)
    };
    let (stopped, at) = run(0.0);
    assert_eq!(stopped, Outcome::TimedOut);
    assert!((10.0..10.1).contains(&at), "gave up at {at} s");
    let (slowed, at) = run(0.05);
    assert!(at > 10.1, "{slowed:?} at {at} s");
}

/// The reach bound is a guarantee: no joint positions within the limits put the tool farther
/// from the first joint, on any arm of the repository's scenes; it is not vacuous (measured:
/// the farthest tool seen is 76 % of the bound on the UR5, whose shoulder and elbow offsets
/// the sum counts in full); and a target beyond it is reported out of reach, not as a search
/// that failed.
#[test]
fn the_reach_bound_holds_and_names_targets_beyond_it() {
    let scenes = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes");
    for file in [
        "desktop_assembly.toml",
        "desktop_panda.toml",
        "desktop_two_arms.toml",
    ] {
        let w = World::new(&Scene::load(&scenes.join(file)).unwrap()).unwrap();
        for arm in &w.arms {
            let (shoulder, reach) = arm.reach(&w.bodies, &w.multibody_joints);
            let mut farthest: f32 = 0.0;
            // A low-discrepancy sweep of the joint space (frac(n √p) per joint).
            let roots = [2.0f32, 3.0, 5.0, 7.0, 11.0, 13.0, 17.0, 19.0, 23.0];
            for n in 1..=3000 {
                let q: Vec<f32> = arm
                    .joints
                    .iter()
                    .zip(roots.iter().cycle())
                    .map(|(j, p)| {
                        let (lo, hi) = (
                            j.lower.max(-std::f32::consts::PI),
                            j.upper.min(std::f32::consts::PI),
                        );
                        lo + (n as f32 * p.sqrt()).fract() * (hi - lo)
                    })
                    .collect();
                let tool = arm.tool_position_at(&w.bodies, &w.multibody_joints, &q);
                let d = (tool - shoulder).length();
                assert!(
                    d <= reach + 1e-4,
                    "{file}: tool {d} m from the first joint, bound {reach}"
                );
                farthest = farthest.max(d);
            }
            assert!(
                farthest > 0.7 * reach,
                "{file}: farthest {farthest}, bound {reach}"
            );
            // Within the IK's tolerance of the bound it still counts as reached; 5 cm beyond, not.
            let beyond = shoulder + Vector::new(reach + 0.05, 0.0, 0.0);
            let seed = arm.joint_positions(&w.multibody_joints);
            let e = arm
                .solve_ik(&w.bodies, &w.multibody_joints, beyond, &seed)
                .unwrap_err();
            let tandem_sim::arm::Why::OutOfReach(o) = e.why else {
                panic!("beyond the bound: out of reach, got {e:?}");
            };
            assert!(
                (o.distance - reach - 0.05).abs() < 1e-4 && o.reach == reach,
                "{e:?}"
            );
            assert!(e.to_string().starts_with("out of reach"), "{e}");
        }
    }
}

/// A copy of the world goes on exactly as the original: copied mid-pick (the part held, the
/// other bodies asleep), both take the same 500 steps, and every body's pose and velocity and
/// every joint's position agree to the bit. Paired episodes (`tandem_cosim::run_paired`)
/// rest on this; the copy gets a fresh physics pipeline, which holds only scratch space.
#[test]
fn a_copied_world_steps_exactly_as_the_original() {
    let scene = desktop();
    let mut w = World::new(&scene).unwrap();
    let (memory, area, _) = memory_geometry(&w, &scene);
    let mut pick = PickPlace::plan(&w, 0, memory, &area, &true_positions(&w)).unwrap();
    for _ in 0..20_000 {
        if w.held_by_robot[0].is_some() {
            break;
        }
        assert!(
            pick.step(&mut w).is_none(),
            "the pick ended before it held the part"
        );
    }
    assert_eq!(w.held_by_robot[0], Some(memory));
    let (mut copy, mut copied_pick) = (w.clone(), pick.clone());
    let state = |w: &World| -> Vec<u32> {
        let mut bits: Vec<u32> = w
            .bodies
            .iter()
            .flat_map(|(_, b)| {
                let (p, q) = (b.translation(), b.rotation());
                let (v, a) = (b.linvel(), b.angvel());
                [p.to_array(), v.to_array(), a.to_array()]
                    .concat()
                    .into_iter()
                    .chain(q.to_array())
                    .collect::<Vec<_>>()
            })
            .map(f32::to_bits)
            .collect();
        bits.extend(
            w.arms[0]
                .joint_positions(&w.multibody_joints)
                .into_iter()
                .map(f32::to_bits),
        );
        bits
    };
    let before = state(&w);
    for _ in 0..500 {
        let (a, b) = (pick.step(&mut w), copied_pick.step(&mut copy));
        assert_eq!(a.is_some(), b.is_some());
    }
    assert_eq!(state(&w), state(&copy), "the copy went its own way");
    assert_ne!(state(&w), before, "nothing moved: the check proves nothing");
}
