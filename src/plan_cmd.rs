//! `tandem plan`: one allocation problem in, one plan out, both JSON.

use std::io::Read;
use std::time::Instant;

use serde::{Deserialize, Serialize};
use tandem_plan::{
    solve_with, Mode, PlanAction, Problem, SolveOptions, UncertainDuration, DEFAULT_EPSILON,
};

use crate::UsageError;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Input {
    mode: InputMode,
    #[serde(default)]
    epsilon: Option<f64>,
    #[serde(default)]
    human_current: Option<Current>,
    actions: Vec<InputAction>,
}

#[derive(Deserialize)]
#[serde(rename_all = "lowercase")]
enum InputMode {
    Robust,
    Baseline,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Current {
    remaining_s: f64,
    #[serde(default)]
    sigma_s: f64,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct InputAction {
    name: String,
    human_s: Option<f64>,
    #[serde(default)]
    human_sigma_s: f64,
    robot_s: Vec<Option<f64>>,
}

#[derive(Serialize)]
struct Output {
    assignment: serde_json::Map<String, serde_json::Value>,
    makespan_s: f64,
    optimal: bool,
    /// Relative gap to the proven lower bound (0 when optimal).
    gap: f64,
    nodes: usize,
    solve_us: u128,
}

/// Reads, solves and prints; every failure is a one-line [`UsageError`] and prints nothing on
/// standard output.
pub fn run(source: &str, time_limit_s: Option<f64>, gap: Option<f64>) -> Result<(), UsageError> {
    let relative_gap = match gap {
        Some(g) if !(g.is_finite() && (0.0..1.0).contains(&g)) => {
            return Err(UsageError(format!(
                "--gap must be a fraction in [0, 1), got {g}"
            )))
        }
        g => g.unwrap_or(tandem_plan::DEFAULT_GAP),
    };
    let time_limit = match time_limit_s {
        Some(s) if !(s.is_finite() && s >= 0.0) => {
            return Err(UsageError(format!(
                "--time-limit must be a number of seconds >= 0, got {s}"
            )))
        }
        s => s.map(std::time::Duration::from_secs_f64),
    };
    let (name, text) = if source == "-" {
        let mut text = String::new();
        std::io::stdin()
            .read_to_string(&mut text)
            .map_err(|e| UsageError(format!("reading stdin: {e}")))?;
        ("stdin".to_string(), text)
    } else {
        let text =
            std::fs::read_to_string(source).map_err(|e| UsageError(format!("{source}: {e}")))?;
        (source.to_string(), text)
    };
    let problem = parse(&text).map_err(|e| UsageError(format!("{name}: {e}")))?;
    let start = Instant::now();
    let allocation = solve_with(
        &problem,
        SolveOptions {
            time_limit,
            // A time limit is the user's bound on the search; the node cap is not theirs.
            max_nodes: if time_limit.is_some() {
                usize::MAX
            } else {
                SolveOptions::default().max_nodes
            },
            relative_gap,
            ..SolveOptions::default()
        },
    );
    let solve_us = start.elapsed().as_micros();
    let assignment = problem
        .actions()
        .iter()
        .zip(&allocation.assignment)
        .map(|(a, agent)| (a.name.clone(), serde_json::Value::String(agent.to_string())))
        .collect();
    let output = Output {
        assignment,
        makespan_s: allocation.makespan_s,
        optimal: allocation.optimal,
        gap: allocation.gap(),
        nodes: allocation.nodes,
        solve_us,
    };
    let json =
        serde_json::to_string(&output).map_err(|e| UsageError(format!("writing the plan: {e}")))?;
    println!("{json}");
    Ok(())
}

/// The problem of a JSON text, validated.
fn parse(text: &str) -> Result<Problem, String> {
    let input: Input = serde_json::from_str(text).map_err(|e| e.to_string())?;
    let mode = match input.mode {
        InputMode::Robust => Mode::Robust,
        InputMode::Baseline => Mode::Baseline,
    };
    let human_current = input.human_current.map(|c| UncertainDuration {
        mean_s: c.remaining_s,
        sigma_s: c.sigma_s,
    });
    let actions = input
        .actions
        .into_iter()
        .map(|a| PlanAction {
            human: a.human_s.map(|mean_s| UncertainDuration {
                mean_s,
                sigma_s: a.human_sigma_s,
            }),
            name: a.name,
            robot_s: a.robot_s,
        })
        .collect();
    Problem::new(
        mode,
        input.epsilon.unwrap_or(DEFAULT_EPSILON),
        human_current,
        actions,
    )
    .map_err(|e| e.to_string())
}
