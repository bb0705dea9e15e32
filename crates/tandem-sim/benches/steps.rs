//! Physics steps per second in the desktop scene with the arm moving (picking and placing the
//! fan back and forth), at the scene's 240 Hz. Real-time factor = steps per second / 240.
//! `..._hand_near_with_safety_queries` also keeps the hand 1 cm off the arm (so the clearance
//! sits at contact, the culling of the distance query cannot skip the near link) and makes, each
//! step, the queries safety monitoring adds: the separation from a seen hand, and the arm's
//! fastest point speed predicted from the time law and measured.

use std::path::Path;
use std::time::{Duration, Instant};

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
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

criterion_group!(benches, bench);
criterion_main!(benches);
