//! The default job until the co-simulation exists: a scene's task, the robot's durations
//! measured in its physics scene, and the baseline and robust plans at the start for each
//! action the human may begin with.

use std::path::Path;

use tandem_plan::{
    robot_next_action, solve, Agent, Mode, PlanAction, Problem, UncertainDuration, DEFAULT_EPSILON,
};
use tandem_sim::pick::estimate;
use tandem_sim::scene::Scene;
use tandem_sim::world::World;
use tandem_task::{ActionId, Progress, TaskTree};

use crate::UsageError;

pub fn run(scene: &Path, sigma_factor: f64) -> Result<(), UsageError> {
    if !(sigma_factor.is_finite() && sigma_factor >= 0.0) {
        return Err(UsageError(format!(
            "--sigma-factor must be a finite number >= 0, got {sigma_factor}"
        )));
    }
    let shown = scene.display();
    let text = std::fs::read_to_string(scene).map_err(|e| UsageError(format!("{shown}: {e}")))?;
    let tree = TaskTree::from_toml(&text).map_err(|e| UsageError(format!("{shown}: {e}")))?;
    // The robot's duration for each action it can do: a dry run from the home pose.
    let physical = Scene::load(scene).map_err(|e| UsageError(e.to_string()))?;
    let world = World::new(&physical).map_err(|e| UsageError(format!("{shown}: {e}")))?;
    let mut robot_s: Vec<Option<f64>> = vec![None; tree.len()];
    for id in tree.ids().filter(|id| tree.action(*id).capability.robot) {
        let a = tree.action(id);
        let (Some(object), Some(area)) = (physical.object_index(&a.object), physical.area(&a.area))
        else {
            return Err(UsageError(format!(
                "{shown}: action `{}` has no physical object or area",
                a.name
            )));
        };
        let report = estimate(&world, object, area);
        if !report.placed() {
            return Err(UsageError(format!(
                "{shown}: the robot cannot do `{}`: {:?}",
                a.name, report.outcome
            )));
        }
        robot_s[id.0] = Some(report.duration_s);
    }

    println!("Task of {shown}: {} actions", tree.len());
    for id in tree.ids() {
        let a = tree.action(id);
        let who = match (a.capability.human, a.capability.robot) {
            (true, true) => "human or robot",
            (true, false) => "human only",
            _ => "robot only",
        };
        let after: Vec<&str> = tree
            .predecessors(id)
            .iter()
            .map(|p| tree.action(*p).name.as_str())
            .collect();
        let conflicts: Vec<&str> = tree
            .ids()
            .filter(|b| tree.conflict(id, *b))
            .map(|b| tree.action(b).name.as_str())
            .collect();
        let robot = robot_s[id.0].map_or(String::new(), |d| format!(", robot {d:.2} s"));
        println!(
            "  {:<8} {:<22} {:<15} human {:.2} s{robot}{}{}",
            a.name,
            a.title.as_deref().unwrap_or(""),
            who,
            a.human_s,
            if after.is_empty() {
                String::new()
            } else {
                format!(", after {}", after.join(", "))
            },
            if conflicts.is_empty() {
                String::new()
            } else {
                format!(", not during {}", conflicts.join(", "))
            },
        );
    }
    println!();
    println!(
        "Plans at the start, when the human begins each action. Robot durations: measured by a dry \
         run in the physics scene from the home pose. Human uncertainty: assumed until the \
         co-simulation estimates it, sigma = {sigma_factor} x nominal (epsilon = {DEFAULT_EPSILON})."
    );
    let progress = Progress::new(&tree);
    for first in progress.enabled(&tree) {
        if !tree.action(first).capability.human {
            continue;
        }
        let horizon = progress.horizon(&tree, Some(first));
        println!("  human starts {}:", tree.action(first).name);
        for mode in [Mode::Baseline, Mode::Robust] {
            let problem = horizon_problem(&tree, first, &horizon, mode, &robot_s, sigma_factor)
                .map_err(|e| UsageError(format!("{shown}: {e}")))?;
            let plan = solve(&problem);
            let marks: Vec<String> = horizon
                .iter()
                .zip(&plan.assignment)
                .map(|(a, who)| {
                    format!(
                        "{}:{}",
                        tree.action(*a).name,
                        if *who == Agent::Human { "h" } else { "r" }
                    )
                })
                .collect();
            let next = robot_next_action(&problem, &plan, 0).map_or("nothing".to_string(), |i| {
                tree.action(horizon[i]).name.clone()
            });
            println!(
                "    {:<8} {:<32} makespan {:>5.2} s  robot starts {next}",
                format!("{mode:?}").to_lowercase(),
                marks.join(" "),
                plan.makespan_s
            );
        }
    }
    Ok(())
}

fn horizon_problem(
    tree: &TaskTree,
    current: ActionId,
    horizon: &[ActionId],
    mode: Mode,
    robot_s: &[Option<f64>],
    sigma_factor: f64,
) -> Result<Problem, tandem_plan::PlanError> {
    let nominal = tree.action(current).human_s;
    let actions = horizon
        .iter()
        .map(|id| {
            let a = tree.action(*id);
            PlanAction {
                name: a.name.clone(),
                human: a.capability.human.then_some(UncertainDuration {
                    mean_s: a.human_s,
                    sigma_s: sigma_factor * a.human_s,
                }),
                robot_s: vec![robot_s[id.0]],
            }
        })
        .collect();
    let current = UncertainDuration {
        mean_s: nominal,
        sigma_s: sigma_factor * nominal,
    };
    Problem::new(mode, DEFAULT_EPSILON, Some(current), actions)
}
