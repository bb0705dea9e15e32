//! `tandem replay`: the decision side run on a percept log, with no simulator behind it.

use std::io::BufReader;
use std::path::{Path, PathBuf};

use serde::Serialize;
use tandem_cosim::replay::{read_header, replay};

use crate::run_cmd::{decisions, DecisionOut};
use crate::UsageError;

#[derive(Serialize)]
struct Output<'a> {
    scene: String,
    planner: &'a str,
    steps: usize,
    decisions: Vec<DecisionOut<'a>>,
}

/// The scene a log is of: `scene` if given, else the header's (relative to the log's folder).
fn scene_of(log: &Path, scene: Option<&Path>) -> Result<PathBuf, UsageError> {
    if let Some(s) = scene {
        return Ok(s.to_path_buf());
    }
    let at = |e: &dyn std::fmt::Display| UsageError(format!("{}: {e}", log.display()));
    let file = std::fs::File::open(log).map_err(|e| at(&e))?;
    let header = read_header(BufReader::new(file)).map_err(|e| at(&e))?;
    let named = header
        .scene
        .ok_or_else(|| at(&"the header names no scene: give one with --scene"))?;
    let named = PathBuf::from(named);
    Ok(match log.parent() {
        Some(dir) if named.is_relative() => dir.join(named),
        _ => named,
    })
}

pub fn run(log: &Path, scene: Option<&Path>, json: bool) -> Result<(), UsageError> {
    let scene = scene_of(log, scene)?;
    let setup = crate::run_cmd::setup(&scene, None)?;
    let at = |e: &dyn std::fmt::Display| UsageError(format!("{}: {e}", log.display()));
    let file = std::fs::File::open(log).map_err(|e| at(&e))?;
    let replayed = replay(&setup, BufReader::new(file)).map_err(|e| at(&e))?;
    let out = Output {
        scene: scene.display().to_string(),
        planner: &replayed.header.planner,
        steps: replayed.steps,
        decisions: decisions(&setup, &replayed.dispatched),
    };
    if json {
        let text = serde_json::to_string(&out).map_err(|e| UsageError(e.to_string()))?;
        println!("{text}");
        return Ok(());
    }
    println!(
        "{}: {} steps, {} planner, {} decisions",
        log.display(),
        out.steps,
        out.planner,
        out.decisions.len()
    );
    for d in &replayed.dispatched {
        println!(
            "  {:>7.3} s  {}  {}",
            d.t,
            tandem_cosim::Agent::Robot(d.robot),
            setup.tree.action(d.action).name
        );
    }
    Ok(())
}
