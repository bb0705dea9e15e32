//! Physics steps per second in the desktop scene with the arm moving (picking and placing the
//! fan back and forth), at the scene's 240 Hz. Real-time factor = steps per second / 240.
//! `..._hand_near_with_safety_queries` also keeps the hand 1 cm off the arm (so the clearance
//! sits at contact, the culling of the distance query cannot skip the near link) and makes, each
//! step, the queries safety monitoring adds: the separation from a seen hand, and the arm's
//! fastest point speed predicted from the time law and measured.
//!
//! `body/...`: the worker's five body regions posed from a hand 5 cm beside the tool, measured
//! against the arm as the truth and the monitor do each step: exactly
//! (`all_regions_exact`), and with the capsules' cut-off at 10 cm (`all_regions_within_10_cm`),
//! at poses along a pick-and-place.
//!
//! `two_arms/...`: the desk with two UR5s (`scenes/desktop_two_arms.toml`), both picking and
//! placing at once (each step also measures the arms' clearance), and one check of a
//! pick-and-place's path against the other arm's (`tandem_sim::clearance`).

use std::path::Path;
use std::time::{Duration, Instant};

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use tandem_sim::clearance::{densify, keeps_clear, sweep, ARM_CLEARANCE_M};
use tandem_sim::pick::{true_positions, PickPlace};
use tandem_sim::scene::{AreaSpec, Scene};
use tandem_sim::world::World;

fn bench(c: &mut Criterion) {
    let scene = Scene::load(
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes/desktop_assembly.toml"),
    )
    .expect("scene");
    let fan = scene.object_index("fan").expect("fan");
    let there = scene.area_of("fan").expect("area").clone();
    let start = scene.spec.objects[fan].start;
    let back = AreaSpec {
        name: "start".into(),
        center: start,
        size: [0.12, 0.12],
    };
    let mut group = c.benchmark_group("desktop_scene");
    group.throughput(Throughput::Elements(1));
    group.bench_function("step_with_arm_moving", |b| {
        b.iter_custom(|iters| {
            let mut world = World::new(&scene).expect("world");
            let mut to_area = true;
            let mut action = PickPlace::plan(&world, 0, fan, &there, &true_positions(&world))
                .expect("reachable");
            let started = Instant::now();
            for _ in 0..iters {
                if action.step(&mut world).is_some() {
                    to_area = !to_area;
                    let area = if to_area { &there } else { &back };
                    action = PickPlace::plan(&world, 0, fan, area, &true_positions(&world))
                        .expect("reachable");
                }
            }
            started.elapsed().max(Duration::from_nanos(1))
        })
    });
    group.bench_function("step_with_arm_moving_hand_near_with_safety_queries", |b| {
        b.iter_custom(|iters| {
            let mut world = World::new(&scene).expect("world");
            let mut to_area = true;
            let mut action = PickPlace::plan(&world, 0, fan, &there, &true_positions(&world))
                .expect("reachable");
            let mut sink = 0.0f32;
            let started = Instant::now();
            for _ in 0..iters {
                // The hand rides just beside the tool.
                let tool = world.arms[0].tool_pose(&world.bodies).translation;
                world.move_hand(tool + rapier3d::prelude::Vector::new(0.0, -0.05, 0.0));
                if action.step(&mut world).is_some() {
                    to_area = !to_area;
                    let area = if to_area { &there } else { &back };
                    action = PickPlace::plan(&world, 0, fan, area, &true_positions(&world))
                        .expect("reachable");
                }
                let seen = world.hand_position();
                sink += world.separation_from(0, seen, world.hand.radius);
                sink += world.robot_speed(0);
                sink += world.arms[0].predicted_point_speed(
                    &world.bodies,
                    &world.multibody_joints,
                    &world.colliders,
                    &action.segment_peak_velocity(),
                    world.carried_collider(0),
                );
            }
            std::hint::black_box(sink);
            started.elapsed().max(Duration::from_nanos(1))
        })
    });
    group.finish();
}

/// Both arms of the two-arm desk move parts back and forth: arm 0 the fan, arm 1 the tape.
fn two_arms(c: &mut Criterion) {
    let scene = Scene::load(
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes/desktop_two_arms.toml"),
    )
    .expect("scene");
    let jobs: Vec<(usize, AreaSpec, AreaSpec)> = ["fan", "tape"]
        .iter()
        .map(|name| {
            let i = scene.object_index(name).expect("object");
            let back = AreaSpec {
                name: "start".into(),
                center: scene.spec.objects[i].start,
                size: [0.12, 0.12],
            };
            (i, scene.area_of(name).expect("area").clone(), back)
        })
        .collect();
    let plan = |world: &World, arm: usize, there: bool| {
        let (object, area, back) = &jobs[arm];
        let to = if there { area } else { back };
        PickPlace::plan(world, arm, *object, to, &true_positions(world)).expect("reachable")
    };
    let mut group = c.benchmark_group("two_arms");
    group.throughput(Throughput::Elements(1));
    group.bench_function("step_with_both_arms_moving", |b| {
        b.iter_custom(|iters| {
            let mut world = World::new(&scene).expect("world");
            let mut there = [true, true];
            let mut actions = [plan(&world, 0, true), plan(&world, 1, true)];
            let started = Instant::now();
            for _ in 0..iters {
                let mut ended = [false, false];
                for (arm, action) in actions.iter_mut().enumerate() {
                    ended[arm] = action.before_step(&mut world).is_some();
                }
                world.step();
                for (arm, action) in actions.iter_mut().enumerate() {
                    ended[arm] |= !ended[arm] && action.after_step(&mut world).is_some();
                }
                for arm in 0..2 {
                    if ended[arm] {
                        there[arm] = !there[arm];
                        actions[arm] = plan(&world, arm, there[arm]);
                    }
                }
            }
            started.elapsed().max(Duration::from_nanos(1))
        })
    });
    group.bench_function("path_check_against_the_other_arms_path", |b| {
        let world = World::new(&scene).expect("world");
        let (a, b_) = (plan(&world, 0, true), plan(&world, 1, true));
        b.iter(|| {
            let mine = sweep(&world, 0, &densify(&a.remaining_path(&world)));
            let theirs = sweep(&world, 1, &densify(&b_.remaining_path(&world)));
            std::hint::black_box(keeps_clear(&mine, &theirs, ARM_CLEARANCE_M))
        })
    });
    group.finish();
}

/// The body regions against the arm at poses of a pick-and-place (recorded once, then queried).
fn body(c: &mut Criterion) {
    use tandem_sim::separation::BodyPart;
    let scene = Scene::load(
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes/desktop_assembly.toml"),
    )
    .expect("scene");
    let fan = scene.object_index("fan").expect("fan");
    let there = scene.area_of("fan").expect("area").clone();
    let mut world = World::new(&scene).expect("world");
    let mut action =
        PickPlace::plan(&world, 0, fan, &there, &true_positions(&world)).expect("reachable");
    let spec = scene.spec.body;
    let shoulder = spec.rest_shoulder(scene.spec.hand.start);
    // Worlds at 50 poses of the motion, each with the hand 5 cm beside the tool.
    let mut poses = Vec::new();
    for i in 0..1200 {
        let tool = world.arms[0].tool_pose(&world.bodies).translation;
        world.move_hand(tool + rapier3d::prelude::Vector::new(0.0, -0.05, 0.0));
        if action.step(&mut world).is_some() {
            break;
        }
        if i % 24 == 0 {
            poses.push(world.clone());
        }
    }
    let mut group = c.benchmark_group("body");
    group.throughput(Throughput::Elements(poses.len() as u64));
    for (name, enough) in [
        ("all_regions_exact", f32::INFINITY),
        ("all_regions_within_10_cm", 0.1),
    ] {
        group.bench_function(name, |b| {
            b.iter(|| {
                let mut sink = 0.0f32;
                for w in &poses {
                    let k = spec.pose_settled(shoulder, w.hand_position());
                    let capsules = k.capsules(&spec, w.hand.radius);
                    let parts: Vec<BodyPart> =
                        capsules.iter().map(|(_, c)| BodyPart::Region(c)).collect();
                    let d = w.body_clearances_within(0, &parts, &[enough; 5]);
                    sink += d.iter().sum::<f32>();
                }
                std::hint::black_box(sink)
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench, two_arms, body);
criterion_main!(benches);
