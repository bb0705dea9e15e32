//! `tandem replay`: the decision side run on a percept log, with no simulator behind it.

use std::io::BufReader;
use std::path::{Path, PathBuf};

use serde::Serialize;
use tandem_cosim::replay::{read_header, replay};

use crate::UsageError;
use tandem_lab::{decisions, DecisionOut};

#[derive(Serialize)]
struct Output<'a> {
    scene: String,
    planner: &'a str,
    steps: usize,
    decisions: Vec<DecisionOut<'a>>,
    predictions: Vec<PredictionOut<'a>>,
}

/// When the belief expected the human's current action to end, and when the log showed it.
#[derive(Serialize)]
struct PredictionOut<'a> {
    t: f64,
    action: &'a str,
    predicted_end_s: f64,
    sigma_s: f64,
    seen_end_s: Option<f64>,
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
    let at = |e: &dyn std::fmt::Display| UsageError(format!("{}: {e}", log.display()));
    let file = std::fs::File::open(log).map_err(|e| at(&e))?;
    let header = read_header(BufReader::new(file)).map_err(|e| at(&e))?;
    // The decisions were made under the log's safety mode (the planner forecasts it).
    let mode = match &header.safety {
        Some(name) => Some(tandem_lab::safety_mode(name).map_err(|e| at(&e))?),
        None => None,
    };
    let setup = tandem_lab::setup(&scene, mode)?;
    if let Some(logged) = &header.scene_fnv64 {
        let here = tandem_lab::identity::scene_digest(&scene)?;
        if *logged != here {
            return Err(at(&format!(
                "the log is of another scene than {} (digest {logged}, the file's {here})",
                scene.display()
            )));
        }
    }
    let file = std::fs::File::open(log).map_err(|e| at(&e))?;
    let replayed = replay(&setup, BufReader::new(file)).map_err(|e| at(&e))?;
    let out = Output {
        scene: scene.display().to_string(),
        planner: &replayed.header.planner,
        steps: replayed.steps,
        decisions: decisions(&setup, &replayed.dispatched),
        predictions: replayed
            .predictions
            .iter()
            .map(|p| PredictionOut {
                t: p.t,
                action: &setup.tree.action(p.action).name,
                predicted_end_s: p.end_s,
                sigma_s: p.sigma_s,
                seen_end_s: p.seen_end_s,
            })
            .collect(),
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
    let errors: Vec<f64> = out
        .predictions
        .iter()
        .filter_map(|p| p.seen_end_s.map(|e| p.predicted_end_s - e))
        .collect();
    if !errors.is_empty() {
        let n = errors.len() as f64;
        println!(
            "  the human's action ends: {} predictions, mean error {:+.2} s, mean |error| {:.2} s \
             (against when the log showed them finished)",
            errors.len(),
            errors.iter().sum::<f64>() / n,
            errors.iter().map(|e| e.abs()).sum::<f64>() / n
        );
    }
    Ok(())
}
