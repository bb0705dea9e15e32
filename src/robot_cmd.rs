//! `tandem robot`: what a URDF describes and what was loaded from it.

use std::path::Path;

use serde::Serialize;
use tandem_sim::resolve::SearchPath;
use tandem_sim::robot::{RobotModel, Role};

use crate::UsageError;

#[derive(Serialize)]
struct Joint<'a> {
    name: &'a str,
    #[serde(rename = "type")]
    kind: &'a str,
    /// The range; null for a joint without one (continuous).
    lower: Option<f64>,
    upper: Option<f64>,
    velocity: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    mimic: Option<&'a str>,
}

#[derive(Serialize)]
struct Mesh<'a> {
    link: &'a str,
    role: &'static str,
    uri: &'a str,
    /// The file found, or null.
    file: Option<String>,
    /// The rule that found it.
    rule: Option<String>,
}

#[derive(Serialize)]
struct Summary<'a> {
    name: &'a str,
    dof: usize,
    joints: Vec<Joint<'a>>,
    links: usize,
    meshes_loaded: usize,
    end_effector_candidates: Vec<String>,
    links_without_inertial: &'a [String],
    meshes: Vec<Mesh<'a>>,
    warnings: &'a [String],
}

/// `ik`: benchmark the IK on N targets with this seed instead of describing the robot.
pub fn run(path: &Path, json: bool, ik: Option<(usize, u64)>) -> Result<(), UsageError> {
    let robot =
        RobotModel::load(path, &SearchPath::from_env()).map_err(|e| UsageError(e.to_string()))?;
    if let Some((n, seed)) = ik {
        return crate::ik_bench::run(path, &robot, n, seed, json);
    }
    let summary = Summary {
        name: &robot.name,
        dof: robot.dof(),
        joints: robot
            .joints
            .iter()
            .filter(|j| j.is_movable())
            .map(|j| Joint {
                name: &j.name,
                kind: j.kind,
                lower: j.bounds().map(|b| b.0),
                upper: j.bounds().map(|b| b.1),
                velocity: j.velocity,
                mimic: j.mimic.as_deref(),
            })
            .collect(),
        links: robot.urdf.links.len(),
        meshes_loaded: robot.meshes_loaded(),
        end_effector_candidates: robot.end_effector_candidates(),
        links_without_inertial: &robot.without_inertial,
        meshes: robot
            .meshes
            .iter()
            .map(|m| Mesh {
                link: &m.link,
                role: if m.role == Role::Collision {
                    "collision"
                } else {
                    "visual"
                },
                uri: &m.uri,
                file: m.resolved.as_ref().map(|r| r.path.display().to_string()),
                rule: m.resolved.as_ref().map(|r| {
                    if r.case_insensitive {
                        format!("{}, letter case ignored", r.rule)
                    } else {
                        r.rule.to_string()
                    }
                }),
            })
            .collect(),
        warnings: &robot.warnings,
    };
    if json {
        let text = serde_json::to_string(&summary)
            .map_err(|e| UsageError(format!("writing the summary: {e}")))?;
        println!("{text}");
        return Ok(());
    }
    println!(
        "{}: {} ({} links, {} degrees of freedom)",
        path.display(),
        summary.name,
        summary.links,
        summary.dof
    );
    for j in &summary.joints {
        let mimic = j.mimic.map_or(String::new(), |m| format!(", mimics {m}"));
        let range = match (j.lower, j.upper) {
            (Some(l), Some(u)) => format!("[{l:+.3}, {u:+.3}]"),
            _ => "unbounded".to_string(),
        };
        println!(
            "  {:<24} {:<10} {range:<16}  max {:.2}/s{mimic}",
            j.name, j.kind, j.velocity
        );
    }
    println!(
        "end-effector candidates: {}",
        summary.end_effector_candidates.join(", ")
    );
    println!("collision meshes loaded: {}", summary.meshes_loaded);
    for m in &summary.meshes {
        match (&m.file, &m.rule) {
            (Some(f), Some(r)) => println!("  {} {:<9} {} -> {f} ({r})", m.link, m.role, m.uri),
            _ => println!("  {} {:<9} {} -> not found", m.link, m.role, m.uri),
        }
    }
    if !summary.links_without_inertial.is_empty() {
        println!("links without <inertial> (mass from collision geometry at 1000 kg/m³; a body left with no mass gets 0.01 kg): {}", summary.links_without_inertial.join(", "));
    }
    for w in summary.warnings {
        eprintln!("warning: {w}");
    }
    Ok(())
}
