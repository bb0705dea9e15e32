//! `tandem robot URDF --ik N`: how reliably and how fast the arm's IK reaches targets it can
//! certainly reach with the tool pointing down.
//!
//! Targets: the tool's position at random joint configurations within the limits (seeded;
//! [`tandem_sim::arm::Arm::random_configuration`], the draw IK's restarts use),
//! kept when the tool points within 0.5 rad of straight down and a local IK solve from that
//! very configuration brings it to pointing down (the target is where the tool then is, so a
//! configuration reaching it is known). Each target is then solved from the home pose (zeros,
//! brought within the limits), as a scene's arm would, and timed.

use std::path::Path;
use std::time::Instant;

use rand::rngs::ChaCha8Rng;
use rand::SeedableRng;
use serde::Serialize;
use tandem_sim::arm::{tilt, Why};
use tandem_sim::robot::RobotModel;
use tandem_sim::scene::Scene;
use tandem_sim::world::World;

use crate::UsageError;

/// A configuration whose tool points farther than this from straight down is not projected.
const MAX_SAMPLED_TILT: f32 = 0.5;
/// The most targets one run takes.
const MAX_TARGETS: usize = 100_000;
/// Random configurations drawn per target wanted, at most.
const DRAWS_PER_TARGET: usize = 1000;

#[derive(Serialize)]
struct IkReport {
    targets: usize,
    solved: usize,
    success: f64,
    /// Failures beyond the reach bound (none should be: every target is reachable).
    out_of_reach: usize,
    median_ms: f64,
    p95_ms: f64,
    max_ms: f64,
}

/// A world holding the arm alone at the origin, its tool on `end_effector`, at `home`.
fn world_for(
    model: &RobotModel,
    urdf: &Path,
    end_effector: &str,
    home: &[f64],
) -> Result<World, UsageError> {
    let home: Vec<String> = home.iter().map(|q| format!("{q}")).collect();
    let text = format!(
        "objects = []\nareas = []\n[table]\nsize = [2.0, 2.0, 0.05]\n[hand]\nradius = 0.04\nstart = [0.0, -0.9, 0.1]\n\
         [robot]\nurdf = {:?}\nbase = [0.0, 0.0, 0.0]\nend_effector = {end_effector:?}\nhome = [{}]\n",
        urdf.display().to_string(),
        home.join(", ")
    );
    let scene = Scene::from_toml(&text, Path::new("."))
        .map_err(|e| UsageError(format!("{}: {e}", urdf.display())))?;
    World::with_robots(&scene, std::slice::from_ref(model))
        .map_err(|e| UsageError(format!("{}: {e}", urdf.display())))
}

pub fn run(
    urdf: &Path,
    model: &RobotModel,
    n: usize,
    seed: u64,
    json: bool,
) -> Result<(), UsageError> {
    let shown = urdf.display();
    if !(1..=MAX_TARGETS).contains(&n) {
        return Err(UsageError(format!(
            "--ik takes 1 to {MAX_TARGETS} targets, got {n}"
        )));
    }
    let end_effector = model
        .end_effector_candidates()
        .into_iter()
        .next()
        .ok_or_else(|| {
            UsageError(format!(
                "{shown}: no end-effector candidate to benchmark IK on"
            ))
        })?;
    let home: Vec<f64> = model
        .joints
        .iter()
        .filter(|j| j.is_movable() && j.mimic.is_none())
        .map(|j| match j.bounds() {
            Some((lo, hi)) if lo <= hi => 0.0f64.clamp(lo, hi),
            _ => 0.0,
        })
        .collect();
    let urdf = std::fs::canonicalize(urdf).map_err(|e| UsageError(format!("{shown}: {e}")))?;
    let world = world_for(model, &urdf, &end_effector, &home)?;
    let arm = &world.arms[0];
    let (bodies, mb) = (&world.bodies, &world.multibody_joints);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut targets = Vec::with_capacity(n);
    for _ in 0..n.saturating_mul(DRAWS_PER_TARGET) {
        if targets.len() == n {
            break;
        }
        let q = arm.random_configuration(&mut rng, &arm.home);
        let pose = arm.tool_pose_at(bodies, mb, &q);
        if tilt(&pose) > MAX_SAMPLED_TILT {
            continue;
        }
        // A local search only, so the targets do not depend on the global strategy measured.
        if let Ok(projected) = arm.solve_ik_from(bodies, mb, pose.translation, &q) {
            targets.push(arm.tool_position_at(bodies, mb, &projected));
        }
    }
    if targets.len() < n {
        return Err(UsageError(format!(
            "{shown}: only {} tool-down targets found in {} random configurations",
            targets.len(),
            n * DRAWS_PER_TARGET
        )));
    }
    let home = arm.home.clone();
    let (mut solved, mut out_of_reach, mut times) = (0, 0, Vec::with_capacity(n));
    for target in &targets {
        let start = Instant::now();
        let result = arm.solve_ik(bodies, mb, *target, &home);
        times.push(start.elapsed().as_secs_f64() * 1e3);
        match result {
            Ok(_) => solved += 1,
            Err(e) if matches!(e.why, Why::OutOfReach(_)) => out_of_reach += 1,
            Err(_) => {}
        }
    }
    times.sort_by(f64::total_cmp);
    let at = |p: f64| times[((times.len() - 1) as f64 * p).round() as usize];
    let report = IkReport {
        targets: n,
        solved,
        success: solved as f64 / n.max(1) as f64,
        out_of_reach,
        median_ms: at(0.5),
        p95_ms: at(0.95),
        max_ms: at(1.0),
    };
    if json {
        let text = serde_json::to_string(&serde_json::json!({ "ik": report }))
            .map_err(|e| UsageError(format!("writing the report: {e}")))?;
        println!("{text}");
    } else {
        println!(
            "{shown}: IK from the home pose to {} reachable tool-down targets (seed {seed}, tool on {end_effector}): \
             {} solved ({:.1} %), {} reported out of reach; median {:.2} ms, P95 {:.2} ms, worst {:.2} ms",
            report.targets, report.solved, 100.0 * report.success, report.out_of_reach,
            report.median_ms, report.p95_ms, report.max_ms
        );
    }
    Ok(())
}
