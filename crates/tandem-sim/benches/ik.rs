//! Inverse kinematics from the home pose (every joint at zero, within its limits) to 200
//! tool-down targets each arm certainly reaches ([`tandem_sim::arm::Arm::tool_down_targets`], seed
//! 0), one target per iteration in turn: the time of one `Arm::solve_ik`, starts and checks
//! included, for the UR5, the Panda, the KUKA iiwa 14 and the Kinova Gen3.

use std::path::Path;

use criterion::{criterion_group, criterion_main, Criterion};
use rand::rngs::ChaCha8Rng;
use rand::SeedableRng;
use tandem_sim::scene::Scene;
use tandem_sim::world::World;

const ARMS: [(&str, &str, &str); 4] = [
    (
        "ur5",
        "robots/ur5/ur_description/urdf/ur5_robot.urdf",
        "tool0",
    ),
    (
        "panda",
        "robots/panda/moveit_resources_panda_description/urdf/panda.urdf",
        "panda_hand",
    ),
    (
        "iiwa",
        "robots/iiwa/kuka_lbr_iiwa_support/urdf/lbr_iiwa_14_r820.urdf",
        "tool0",
    ),
    (
        "gen3",
        "robots/gen3/kortex_description/urdf/gen3_7dof.urdf",
        "end_effector_link",
    ),
];

fn bench(c: &mut Criterion) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let mut group = c.benchmark_group("ik");
    for (name, urdf, end_effector) in ARMS {
        let scene = Scene::arm_alone(&root.join(urdf), end_effector, [0.0; 3], &[]).expect("scene");
        let w = World::new(&scene).expect("world");
        let arm = &w.arms[0];
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        let targets = arm.tool_down_targets(&w.bodies, &w.multibody_joints, &mut rng, 200, 200_000);
        let mut next = targets.iter().cycle();
        group.bench_function(format!("{name}_from_home"), |b| {
            b.iter(|| {
                let target = next.next().expect("targets");
                arm.solve_ik(&w.bodies, &w.multibody_joints, *target, &arm.home)
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
