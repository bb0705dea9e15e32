//! `tandem robot URDF --ik N`: how reliably and how fast the arm's IK reaches targets it can
//! certainly reach with the tool pointing down.
//!
//! Targets: [`tandem_sim::arm::Arm::tool_down_targets`] (random joint configurations within the
//! limits, seeded, projected to tool-down by one local search from themselves). Each target is
//! then solved from the home pose (zeros, brought within the limits), as a scene's arm would,
//! and timed.

use std::path::Path;
use std::time::Instant;

use rand::rngs::ChaCha8Rng;
use rand::SeedableRng;
use serde::Serialize;
use tandem_sim::arm::Why;
use tandem_sim::robot::RobotModel;
use tandem_sim::scene::Scene;
use tandem_sim::world::World;

use crate::UsageError;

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
    let scene = Scene::arm_alone(urdf, end_effector, [0.0; 3], home)
        .map_err(|e| UsageError(format!("{}: {e}", urdf.display())))?;
    World::with_robots(&scene, std::slice::from_ref(model))
        .map_err(|e| UsageError(format!("{}: {e}", urdf.display())))
}

/// Milliseconds rounded to the microsecond (the clock says no more).
fn to_microsecond(ms: f64) -> f64 {
    (ms * 1e3).round() / 1e3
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
    let draws = n.saturating_mul(DRAWS_PER_TARGET);
    let targets = arm.tool_down_targets(bodies, mb, &mut rng, n, draws);
    if targets.len() < n {
        return Err(UsageError(format!(
            "{shown}: only {} tool-down targets found in {} random configurations",
            targets.len(),
            draws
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
        median_ms: to_microsecond(at(0.5)),
        p95_ms: to_microsecond(at(0.95)),
        max_ms: to_microsecond(at(1.0)),
    };
    if json {
        let text = serde_json::to_string(&serde_json::json!({ "ik": report }))
            .map_err(|e| UsageError(format!("writing the report: {e}")))?;
        println!("{text}");
    } else {
        println!(
            "{shown}: IK from the home pose to {} reachable tool-down targets (seed {seed}, tool on {end_effector}): \
             {} solved ({:.1} %), {} reported out of reach; median {:.3} ms, P95 {:.3} ms, worst {:.3} ms",
            report.targets, report.solved, 100.0 * report.success, report.out_of_reach,
            report.median_ms, report.p95_ms, report.max_ms
        );
    }
    Ok(())
}
