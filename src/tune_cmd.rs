//! `tandem tune`: the robot's actions of a scene, in the physics world, at several speeds.

use std::path::Path;

use serde::Serialize;
use tandem_sim::pick::{estimate_and_execute, Outcome, Report};
use tandem_sim::scene::Scene;
use tandem_sim::world::World;
use tandem_task::TaskTree;

use crate::UsageError;

#[derive(Serialize)]
struct Action {
    name: String,
    estimated_s: f64,
    executed_s: f64,
    placed: bool,
    /// What happened, in words.
    outcome: String,
}

#[derive(Serialize)]
struct Run {
    speed_scale: f64,
    actions: Vec<Action>,
}

#[derive(Serialize)]
struct Runs {
    runs: Vec<Run>,
}

fn describe(r: &Report) -> String {
    match &r.outcome {
        Outcome::Placed => "placed".into(),
        Outcome::Missed { center } => format!(
            "not resting in its area (ended at x {:.3}, y {:.3}, z {:.3})",
            center[0], center[1], center[2]
        ),
        Outcome::Conflict {
            moved_m,
            held_by_hand,
        } => format!(
            "stopped: the object moved {moved_m:.3} m{}",
            if *held_by_hand {
                ", held by the hand"
            } else {
                ""
            }
        ),
        Outcome::Unreachable { waypoint, error } => {
            format!(
                "{waypoint} unreachable ({:.3} m off, tilted {:.2} rad)",
                error.position_error, error.tilt_error
            )
        }
        Outcome::GraspFailed { distance } => {
            format!("grasp failed (tool {distance:.3} m from the object)")
        }
        Outcome::TimedOut => "timed out".into(),
    }
}

pub fn run(path: &Path, scales: &[f64], json: bool) -> Result<(), UsageError> {
    let shown = path.display();
    if let Some(bad) = scales.iter().find(|s| !(s.is_finite() && **s > 0.0)) {
        return Err(UsageError(format!(
            "--speed-scale values must be > 0, got {bad}"
        )));
    }
    let text = std::fs::read_to_string(path).map_err(|e| UsageError(format!("{shown}: {e}")))?;
    let tree = TaskTree::from_toml(&text).map_err(|e| UsageError(format!("{shown}: {e}")))?;
    let scene = Scene::load(path).map_err(|e| UsageError(e.to_string()))?;
    // The robot's actions, in the task's order, with their objects and areas.
    let mut work = Vec::new();
    for a in tree.actions().iter().filter(|a| a.capability.robot) {
        let object = scene.object_index(&a.object).ok_or_else(|| {
            UsageError(format!(
                "{shown}: action `{}`: object `{}` has no physical description under [[objects]]",
                a.name, a.object
            ))
        })?;
        let area = scene.area(&a.area).ok_or_else(|| {
            UsageError(format!(
                "{shown}: action `{}`: area `{}` is not declared under [[areas]]",
                a.name, a.area
            ))
        })?;
        work.push((a.name.clone(), object, area.clone()));
    }

    let mut runs = Vec::with_capacity(scales.len());
    for &scale in scales {
        let mut scene = scene.clone();
        scene.spec.robot.speed_scale = scale;
        let mut world = World::new(&scene).map_err(|e| UsageError(format!("{shown}: {e}")))?;
        let actions = work
            .iter()
            .map(|(name, object, area)| {
                let r = estimate_and_execute(&mut world, *object, area);
                Action {
                    name: name.clone(),
                    estimated_s: r.estimate.duration_s,
                    executed_s: r.executed.duration_s,
                    placed: r.executed.placed(),
                    outcome: describe(&r.executed),
                }
            })
            .collect();
        runs.push(Run {
            speed_scale: scale,
            actions,
        });
    }
    if json {
        let text = serde_json::to_string(&Runs { runs })
            .map_err(|e| UsageError(format!("writing the results: {e}")))?;
        println!("{text}");
        return Ok(());
    }
    println!("Robot actions of {shown}, one after another from the home pose (durations in simulated seconds):");
    for r in &runs {
        println!("  speed scale {}:", r.speed_scale);
        for a in &r.actions {
            println!(
                "    {:<8} estimated {:>6.2} s  executed {:>6.2} s  {}",
                a.name, a.estimated_s, a.executed_s, a.outcome
            );
        }
        let total: f64 = r.actions.iter().map(|a| a.executed_s).sum();
        println!("    {:<8} {:>39.2} s", "total", total);
    }
    Ok(())
}
