//! `tandem task`: a scene's task, the nominal human model and the durations it implies, the
//! robot's durations measured in its physics scene, and the baseline and robust plans at the
//! start for each action the human may begin with.

use std::path::Path;

use tandem_cosim::Setup;
use tandem_human::model::{Beta, DEFAULT_TOLERANCE_M};
use tandem_human::nominal::Source;
use tandem_plan::{
    robot_next_action, solve, Agent, Mode, PlanAction, Problem, UncertainDuration, DEFAULT_EPSILON,
};
use tandem_task::{ActionId, Progress};

use crate::UsageError;

/// The nominal human duration of each action, done from `from` on the scene as it starts.
fn human_durations(setup: &Setup, from: [f64; 2]) -> Vec<f64> {
    let spec = &setup.scene.spec;
    setup
        .tree
        .ids()
        .map(|a| {
            let o = spec.objects[setup.layout.object[a.0]].start;
            let m = setup.nominal.action(from, o, setup.layout.area_center(a));
            m.duration(&[Beta::NOMINAL; 2], DEFAULT_TOLERANCE_M)
        })
        .collect()
}

pub fn run(scene: &Path, sigma_factor: f64) -> Result<(), UsageError> {
    if !(sigma_factor.is_finite() && sigma_factor >= 0.0) {
        return Err(UsageError(format!(
            "--sigma-factor must be a finite number >= 0, got {sigma_factor}"
        )));
    }
    let shown = scene.display();
    let setup = tandem_lab::setup(scene, None)?;
    let tree = &setup.tree;
    let hand = setup.scene.spec.hand.start;
    let human_s = human_durations(&setup, [hand[0], hand[1]]);
    // Each robot's planned motion from its home pose, by robot then action, or why it cannot
    // do the action from there (the co-simulation leaves such actions to the others).
    let robot_plans = (0..setup.robots.len())
        .map(|r| {
            let home = setup
                .planned_from_home(r)
                .map_err(|e| UsageError(e.to_string()))?;
            Ok(tree
                .ids()
                .map(|id| {
                    home.iter()
                        .find(|(a, _)| *a == id)
                        .map(|(_, d)| d.clone().map_err(|why| why.to_string()))
                })
                .collect())
        })
        .collect::<Result<Vec<Vec<Option<Result<f64, String>>>>, UsageError>>()?;
    let robot_s: Vec<Vec<Option<f64>>> = robot_plans
        .iter()
        .map(|r| {
            r.iter()
                .map(|d| d.as_ref()?.as_ref().ok().copied())
                .collect()
        })
        .collect();
    let several = robot_s.len() > 1;
    let robot_name = |r: usize| match several {
        true => Agent::Robot(r).to_string(),
        false => "robot".to_string(),
    };
    println!("Task of {shown}: {} actions", tree.len());
    let n = &setup.nominal;
    match &n.source {
        Source::Demonstrations {
            path,
            trials,
            strokes,
            snr_db,
            dropped_rows,
            at_bound,
        } => println!(
            "Nominal human model: fitted to {strokes} strokes of {trials} demonstrations in {} \
             (SNR {snr_db:.1} dB{}); grasp dwell {:.2} s{}",
            path.display(),
            if *dropped_rows > 0 {
                format!(", {dropped_rows} repeated rows dropped")
            } else {
                String::new()
            },
            n.dwell_s,
            match n.speed_bound_mps {
                Some(b) => format!(
                    "; the hand's speed bound {b:.2} m/s ({at_bound} strokes reached it, \
                     left out of the timing's fit)"
                ),
                None => String::new(),
            }
        ),
        Source::Strokes { path } => println!(
            "Nominal human model: the stroke in {}; grasp dwell {:.2} s",
            path.display(),
            n.dwell_s
        ),
    }
    // A movement of several strokes shows each stroke's share of the axis's travel.
    let several = !n.timing.further.is_empty();
    for (axis, name) in ["x", "y"].iter().enumerate() {
        // An axis without a second stroke holds one of no travel there: not shown.
        let strokes = n.timing.axis(axis);
        let total: f64 = strokes.iter().map(|a| a.d).sum();
        let shown = strokes.iter().filter(|a| a.d != 0.0 || !several);
        for (k, a) in shown.enumerate() {
            let label = if several {
                let share = if total != 0.0 { a.d / total } else { 1.0 };
                format!(
                    "{name}, stroke {} ({:.0} % of the travel)",
                    k + 1,
                    100.0 * share
                )
            } else {
                name.to_string()
            };
            println!(
                "  {label}: t0 {:+.3} s  mu {:+.3}  sigma {:.3}",
                a.t0, a.mu, a.sigma
            );
        }
    }
    print_safety(&setup);
    println!("Actions (human: the nominal model's duration from the hand's start):");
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
        let human = if a.capability.human {
            format!("human {:.2} s", human_s[id.0])
        } else {
            String::new()
        };
        let robot: String = robot_plans
            .iter()
            .enumerate()
            .filter(|_| a.capability.robot)
            .map(|(r, d)| match &d[id.0] {
                Some(Ok(d)) => format!(", {} {d:.2} s", robot_name(r)),
                Some(Err(why)) => format!(", {} cannot from its home pose: {why}", robot_name(r)),
                None => String::new(),
            })
            .collect();
        println!(
            "  {:<8} {:<22} {:<15} {human}{robot}{}{}",
            a.name,
            a.title.as_deref().unwrap_or(""),
            who,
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
        "Plans at the start, when the human begins each action. Robot durations: the planned \
         motion from the home pose (IK and the time law). Human uncertainty: assumed, since nothing \
         has been observed yet: sigma = {sigma_factor} x nominal (epsilon = {DEFAULT_EPSILON})."
    );
    let progress = Progress::new(tree);
    for first in progress.enabled(tree) {
        if !tree.action(first).capability.human {
            continue;
        }
        let horizon = progress.horizon(tree, Some(first));
        // After the first action the hand starts from its area.
        let later = human_durations(&setup, setup.layout.area_center(first));
        println!("  human starts {}:", tree.action(first).name);
        for mode in [Mode::Baseline, Mode::Robust] {
            let problem = horizon_problem(
                &setup,
                human_s[first.0],
                &horizon,
                mode,
                (&later, &robot_s),
                sigma_factor,
            )
            .map_err(|e| UsageError(format!("{shown}: {e}")))?;
            let plan = solve(&problem);
            let marks: Vec<String> = horizon
                .iter()
                .zip(&plan.assignment)
                .map(|(a, who)| {
                    let mark = match who {
                        Agent::Human => "h".to_string(),
                        Agent::Robot(r) if several => format!("r{r}"),
                        Agent::Robot(_) => "r".to_string(),
                    };
                    format!("{}:{mark}", tree.action(*a).name)
                })
                .collect();
            let next: Vec<String> = (0..robot_s.len())
                .map(|r| {
                    let next = robot_next_action(&problem, &plan, r)
                        .map_or("nothing".to_string(), |i| {
                            tree.action(horizon[i]).name.clone()
                        });
                    format!("{} starts {next}", robot_name(r))
                })
                .collect();
            println!(
                "    {:<8} {:<32} makespan {:>5.2} s  {}",
                format!("{mode:?}").to_lowercase(),
                marks.join(" "),
                plan.makespan_s,
                next.join(", ")
            );
        }
    }
    Ok(())
}

fn horizon_problem(
    setup: &Setup,
    current_s: f64,
    horizon: &[ActionId],
    mode: Mode,
    (human_s, robot_s): (&[f64], &[Vec<Option<f64>>]),
    sigma_factor: f64,
) -> Result<Problem, tandem_plan::PlanError> {
    let actions = horizon
        .iter()
        .map(|id| {
            let a = setup.tree.action(*id);
            PlanAction {
                name: a.name.clone(),
                human: a.capability.human.then_some(UncertainDuration {
                    mean_s: human_s[id.0],
                    sigma_s: sigma_factor * human_s[id.0],
                }),
                robot_s: robot_s.iter().map(|r| r[id.0]).collect(),
            }
        })
        .collect();
    let current = UncertainDuration {
        mean_s: current_s,
        sigma_s: sigma_factor * current_s,
    };
    Problem::new(mode, DEFAULT_EPSILON, Some(current), actions)
}

/// The scene's safety settings and what they imply for its arms: the reaction time, the
/// stopping tests, the regions' permissible speeds.
fn print_safety(setup: &tandem_cosim::Setup) {
    use tandem_cosim::{robot_effective_mass, ContactKind, RegionLimits};
    let s = &setup.safety;
    println!(
        "Safety: mode {} — body speed v_h {} m/s (ISO 13855, approach within 500 mm); reaction \
         T_r {:.4} s (tracker {} Hz + {} s latency, command {} s); intrusion C {} m; \
         uncertainties Z_d {} m, Z_r {} m; resume over {} s, after a contact once {} m clear",
        s.mode.name(),
        s.human_speed_mps,
        s.reaction_time_s(),
        s.tracker_hz,
        s.tracker_latency_s,
        s.command_delay_s,
        s.intrusion_m,
        s.tracker_uncertainty_m,
        s.robot_uncertainty_m,
        s.resume_s,
        s.release_m
    );
    for (i, arm) in setup.arms.iter().enumerate() {
        let m = &arm.stopping;
        let excess: Vec<String> = m
            .points
            .iter()
            .map(|(k, lag, over)| format!("{:.0} %: +{lag:.3} s, +{over:.3} s", 100.0 * k))
            .collect();
        println!(
            "  arm {i}: stopping tests (speed, payload kg: fastest point m/s, stop time s, stop \
             distance m); T_s(k) = {:.3} k + lag, S_s(k) = k V ({:.3} k + overrun), lag and \
             overrun: {}",
            m.braking_s,
            m.braking_s / 2.0,
            excess.join(", ")
        );
        for t in &arm.stopping_tests {
            println!(
                "    {:>4.0} %, {:.2} kg: {:.2} m/s, {:.3} s, {:.3} m",
                100.0 * t.speed_fraction,
                t.payload_kg,
                t.speed_mps,
                t.stop_time_s,
                t.stop_distance_m
            );
        }
        let m_r = robot_effective_mass(arm.moving_mass_kg, 0.0);
        let speeds: Vec<String> = tandem_sim::body::Region::ALL
            .iter()
            .map(|r| {
                let l = RegionLimits::of(*r);
                format!(
                    "{} {:.2} ({:.2} clamped)",
                    r.name(),
                    l.permissible_speed(ContactKind::Transient, m_r),
                    l.permissible_speed(ContactKind::Clamped, m_r)
                )
            })
            .collect();
        println!(
            "    PFL: moving mass {:.1} kg (m_R {:.1} kg); permissible relative speeds m/s: {}",
            arm.moving_mass_kg,
            m_r,
            speeds.join(", ")
        );
    }
}
