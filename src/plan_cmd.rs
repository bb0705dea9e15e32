//! `tandem plan`: one planning problem in, one plan out, both JSON. The problem is the
//! horizon's allocation (the paper's) or, with `"model": "schedule"`, every action still to do
//! with its order and conflicts (see `tandem_plan::schedule`).

use std::io::Read;
use std::time::Instant;

use serde::{Deserialize, Serialize};
use tandem_plan::{
    schedule_with, solve_with, Agent, Job, Mode, PlanAction, Problem, ScheduleOptions,
    ScheduleProblem, SolveOptions, UncertainDuration, DEFAULT_EPSILON,
};

use crate::UsageError;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Input {
    mode: InputMode,
    #[serde(default)]
    model: Model,
    #[serde(default)]
    epsilon: Option<f64>,
    /// The budget γ instead of ε's.
    #[serde(default)]
    budget: Option<f64>,
    #[serde(default)]
    human_current: Option<Current>,
    actions: Vec<InputAction>,
    /// Schedules: pairs of actions that may not overlap.
    #[serde(default)]
    conflicts: Vec<[String; 2]>,
}

#[derive(Deserialize, Default, PartialEq)]
#[serde(rename_all = "lowercase")]
enum Model {
    /// The horizon's allocation: loads, no order.
    #[default]
    Allocation,
    /// Every action still to do, with its order and conflicts.
    Schedule,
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
    /// Schedules: the actions that must end before this one starts.
    #[serde(default)]
    after: Vec<String>,
    /// Schedules: `human` or `robotN` when the action is under way (its durations what
    /// remains).
    #[serde(default)]
    under_way: Option<String>,
}

#[derive(Serialize)]
struct Output {
    assignment: serde_json::Map<String, serde_json::Value>,
    /// Schedules: each action's start with its mean durations, seconds.
    #[serde(skip_serializing_if = "Option::is_none")]
    start_s: Option<serde_json::Map<String, serde_json::Value>>,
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
    let parsed = parse(&text).map_err(|e| UsageError(format!("{name}: {e}")))?;
    // A time limit is the user's bound on the search; the node cap is not theirs.
    let uncapped = |cap: usize| {
        if time_limit.is_some() {
            usize::MAX
        } else {
            cap
        }
    };
    let start = Instant::now();
    let output = match parsed {
        Parsed::Allocation(problem) => {
            let allocation = solve_with(
                &problem,
                SolveOptions {
                    time_limit,
                    max_nodes: uncapped(SolveOptions::default().max_nodes),
                    relative_gap,
                    ..SolveOptions::default()
                },
            );
            Output {
                assignment: by_name(problem.actions(), &allocation.assignment, |a| {
                    serde_json::Value::String(a.to_string())
                }),
                start_s: None,
                makespan_s: allocation.makespan_s,
                optimal: allocation.optimal,
                gap: allocation.gap(),
                nodes: allocation.nodes,
                solve_us: start.elapsed().as_micros(),
            }
        }
        Parsed::Schedule(problem) => {
            if time_limit.is_some() {
                return Err(UsageError(
                    "--time-limit applies to allocations; a schedule's search is bounded by nodes"
                        .into(),
                ));
            }
            let s = schedule_with(
                &problem,
                ScheduleOptions {
                    relative_gap,
                    ..ScheduleOptions::default()
                },
            );
            let actions: Vec<PlanAction> =
                problem.jobs().iter().map(|j| j.action.clone()).collect();
            let gap = if s.makespan_s > 0.0 {
                ((s.makespan_s - s.bound_s) / s.makespan_s).max(0.0)
            } else {
                0.0
            };
            Output {
                assignment: by_name(&actions, &s.assignment, |a| {
                    serde_json::Value::String(a.to_string())
                }),
                start_s: Some(by_name(&actions, &s.start_s, |t| serde_json::json!(t))),
                makespan_s: s.makespan_s,
                optimal: s.optimal,
                gap,
                nodes: s.nodes,
                solve_us: start.elapsed().as_micros(),
            }
        }
    };
    let json =
        serde_json::to_string(&output).map_err(|e| UsageError(format!("writing the plan: {e}")))?;
    println!("{json}");
    Ok(())
}

/// A problem of either model.
enum Parsed {
    Allocation(Problem),
    Schedule(ScheduleProblem),
}

/// One value per action, keyed by the action's name.
fn by_name<T>(
    actions: &[PlanAction],
    values: &[T],
    json: impl Fn(&T) -> serde_json::Value,
) -> serde_json::Map<String, serde_json::Value> {
    actions
        .iter()
        .zip(values)
        .map(|(a, v)| (a.name.clone(), json(v)))
        .collect()
}

/// The problem of a JSON text, validated.
fn parse(text: &str) -> Result<Parsed, String> {
    let input: Input = serde_json::from_str(text).map_err(|e| e.to_string())?;
    let mode = match input.mode {
        InputMode::Robust => Mode::Robust,
        InputMode::Baseline => Mode::Baseline,
    };
    let epsilon = input.epsilon.unwrap_or(DEFAULT_EPSILON);
    let action = |a: &InputAction| PlanAction {
        human: a.human_s.map(|mean_s| UncertainDuration {
            mean_s,
            sigma_s: a.human_sigma_s,
        }),
        name: a.name.clone(),
        robot_s: a.robot_s.clone(),
    };
    if input.model == Model::Allocation {
        if let Some(a) = input
            .actions
            .iter()
            .find(|a| !a.after.is_empty() || a.under_way.is_some())
        {
            return Err(format!(
                "action `{}`: `after` and `under_way` belong to \"model\": \"schedule\"",
                a.name
            ));
        }
        if !input.conflicts.is_empty() {
            return Err("`conflicts` belong to \"model\": \"schedule\"".into());
        }
        let human_current = input.human_current.map(|c| UncertainDuration {
            mean_s: c.remaining_s,
            sigma_s: c.sigma_s,
        });
        let actions = input.actions.iter().map(action).collect();
        return Problem::new(mode, epsilon, human_current, actions)
            .and_then(|p| p.with_budget(input.budget))
            .map(Parsed::Allocation)
            .map_err(|e| e.to_string());
    }
    if input.human_current.is_some() {
        return Err(
            "in a schedule the current action is an action with \"under_way\": \"human\"".into(),
        );
    }
    let index = |name: &str, what: &str| {
        input
            .actions
            .iter()
            .position(|a| a.name == name)
            .ok_or_else(|| format!("{what} names `{name}`, which is not an action"))
    };
    let mut jobs = Vec::with_capacity(input.actions.len());
    for a in &input.actions {
        let after = a
            .after
            .iter()
            .map(|p| index(p, &format!("action `{}`: after", a.name)))
            .collect::<Result<Vec<_>, _>>()?;
        let under_way = a
            .under_way
            .as_deref()
            .map(|who| {
                agent_named(who).ok_or_else(|| {
                    format!(
                        "action `{}`: under_way must be `human` or `robotN`, got `{who}`",
                        a.name
                    )
                })
            })
            .transpose()?;
        jobs.push(Job {
            action: action(a),
            after,
            under_way,
        });
    }
    let conflicts = input
        .conflicts
        .iter()
        .map(|[a, b]| Ok((index(a, "a conflict")?, index(b, "a conflict")?)))
        .collect::<Result<Vec<_>, String>>()?;
    ScheduleProblem::new(mode, epsilon, jobs, &conflicts)
        .and_then(|p| p.with_budget(input.budget))
        .map(Parsed::Schedule)
        .map_err(|e| e.to_string())
}

/// `human` or `robotN`.
fn agent_named(name: &str) -> Option<Agent> {
    if name == "human" {
        return Some(Agent::Human);
    }
    name.strip_prefix("robot")?.parse().ok().map(Agent::Robot)
}
