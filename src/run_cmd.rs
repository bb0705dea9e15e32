//! `tandem run`: one episode of the co-simulation.

use std::path::Path;
use std::sync::Arc;

use serde::Serialize;
use tandem_cosim::replay::PerceptLog;
use tandem_cosim::{
    run_logged, run_recorded, Agent, CalibrationSet, Dispatched, EpisodeConfig, EpisodeResult,
    NoRecorder, Planner, Recorder, SafetyMode, SafetyReport, Setup, Tee,
};
use tandem_human::worker::{workers_from_toml, WorkerProfile};
use tandem_rerun::RerunRecorder;

use crate::UsageError;

#[derive(Serialize)]
struct Action<'a> {
    name: &'a str,
    agent: String,
    start_s: f64,
    end_s: f64,
    /// The duration the planner was given (robot actions; null for the human's), and the
    /// half-width of the interval the robust planner guarded against (its top is
    /// `estimated_s`; 0 for the other planners).
    estimated_s: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    half_width_s: Option<f64>,
    /// The robot's planned motion at full speed and its largest joint tracking error.
    #[serde(skip_serializing_if = "Option::is_none")]
    planned_s: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    tracking_error_rad: Option<f64>,
}

#[derive(Serialize)]
struct Safety {
    mode: &'static str,
    min_separation_m: f64,
    /// Arm-seconds an arm moved with a body region closer than its protective distance.
    below_protective_s: f64,
    /// Protective stops (category 2) by cause.
    stops: Stops,
    ssm_slowdown_s: f64,
    /// Contacts the robot caused, and those the person caused (walking or reaching into the
    /// arm).
    contacts_while_moving: usize,
    contacts_by_person: usize,
    exceedances: usize,
    regions: Vec<RegionOut>,
    /// With several robots: the closest two arms came, and the starts held back because two
    /// arms' paths would meet.
    #[serde(skip_serializing_if = "Option::is_none")]
    min_arm_separation_m: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    arm_path_waits: Option<usize>,
}

#[derive(Serialize)]
struct Stops {
    category: u8,
    separation: usize,
    contact: usize,
}

#[derive(Serialize)]
struct RegionOut {
    region: &'static str,
    contacts: usize,
    max_force_n: f64,
    limit_n: f64,
    clamped: usize,
    exceedances: usize,
    person_contacts: usize,
    max_person_force_n: f64,
}

impl From<&SafetyReport> for Safety {
    fn from(s: &SafetyReport) -> Safety {
        Safety {
            mode: s.mode,
            min_separation_m: s.min_separation_m,
            below_protective_s: s.below_protective_s,
            stops: Stops {
                category: 2,
                separation: s.separation_stops,
                contact: s.contact_stops,
            },
            ssm_slowdown_s: s.slowdown_s,
            contacts_while_moving: s.contacts_while_moving(),
            contacts_by_person: s.contacts_by_person(),
            exceedances: s.exceedances(),
            regions: s
                .regions
                .iter()
                .map(|r| RegionOut {
                    region: r.region.name(),
                    contacts: r.contacts,
                    max_force_n: r.max_force_n,
                    limit_n: r.limit_n,
                    clamped: r.clamped,
                    exceedances: r.exceedances,
                    person_contacts: r.person_contacts,
                    max_person_force_n: r.max_person_force_n,
                })
                .collect(),
            min_arm_separation_m: s.min_arm_separation_m,
            arm_path_waits: s.min_arm_separation_m.map(|_| s.arm_path_waits),
        }
    }
}

/// A robot sent to an action: a decision of the episode.
#[derive(Serialize)]
pub struct DecisionOut<'a> {
    t: f64,
    robot: String,
    action: &'a str,
    /// What the safety layer was forecast to make of the motion: a factor on it.
    safety_factor: f64,
}

/// The decisions as `run --json` and `replay --json` print them.
pub fn decisions<'a>(setup: &'a Setup, dispatched: &[Dispatched]) -> Vec<DecisionOut<'a>> {
    dispatched
        .iter()
        .map(|d| DecisionOut {
            t: d.t,
            robot: Agent::Robot(d.robot).to_string(),
            action: &setup.tree.action(d.action).name,
            safety_factor: d.safety_factor,
        })
        .collect()
}

#[derive(Serialize)]
struct UnfinishedOut<'a> {
    action: &'a str,
    why: &'static str,
}

#[derive(Serialize)]
struct Output<'a> {
    completed: bool,
    completion_s: f64,
    actions: Vec<Action<'a>>,
    replans: usize,
    failed_actions: usize,
    conflicts: usize,
    revisions: usize,
    min_hand_arm_distance_m: f64,
    recognized: usize,
    recognized_correctly: usize,
    safety: Safety,
    /// Every robot the decision side sent to an action, in order (what `tandem replay`
    /// makes again from the percept log).
    decisions: Vec<DecisionOut<'a>>,
    /// An incomplete episode: each action not done, and why.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    unfinished: Vec<UnfinishedOut<'a>>,
    /// Wall-clock: only with `--timing` (it differs between runs).
    #[serde(skip_serializing_if = "Option::is_none")]
    planner_time_s: Option<f64>,
}

/// The worker named on the command line: a preset, or one the scene describes.
pub fn worker(scene: &Path, name: &str) -> Result<WorkerProfile, UsageError> {
    if let Some(w) = WorkerProfile::named(name) {
        return Ok(w);
    }
    let text = std::fs::read_to_string(scene)
        .map_err(|e| UsageError(format!("{}: {e}", scene.display())))?;
    let custom =
        workers_from_toml(&text).map_err(|e| UsageError(format!("{}: {e}", scene.display())))?;
    custom.get(name).cloned().ok_or_else(|| {
        let mut known: Vec<String> = WorkerProfile::PRESETS.map(String::from).to_vec();
        known.extend(custom.keys().cloned());
        UsageError(format!(
            "unknown worker `{name}` (known: {})",
            known.join(", ")
        ))
    })
}

pub fn planner(name: &str) -> Result<Planner, UsageError> {
    Planner::named(name).ok_or_else(|| {
        UsageError(format!(
            "unknown planner `{name}` (robust, baseline, adaptive or human)"
        ))
    })
}

/// The scene's setup, with `safety` instead of its safety mode when given.
pub fn setup(scene: &Path, safety: Option<SafetyMode>) -> Result<Setup, UsageError> {
    let mut setup = Setup::load(scene).map_err(|e| UsageError(e.to_string()))?;
    if let Some(mode) = safety {
        setup
            .set_safety_mode(mode)
            .map_err(|e| UsageError(e.to_string()))?;
    }
    Ok(setup)
}

/// How many earlier cycles of the line each episode's calibration starts from, unless
/// `--warm-up` says otherwise.
pub const WARM_UP_CYCLES: u64 = 10;

/// The calibration scores of `cycles` earlier cycles of `worker` at this line
/// ([`tandem_cosim::warm_up`]), run by the robust planner, the one that reads them; every
/// planner's episodes of the worker start from the same scores.
pub fn earlier_cycles(
    setup: &Setup,
    worker: &WorkerProfile,
    cycles: u64,
) -> Result<Arc<CalibrationSet>, UsageError> {
    let cfg = EpisodeConfig::new(worker.clone(), Planner::Robust, 0);
    tandem_cosim::warm_up(setup, &cfg, cycles)
        .map_err(|e| UsageError(format!("the earlier cycles (--warm-up {cycles}): {e}")))
}

/// An episode's seed: below [`tandem_cosim::WARM_UP_SEEDS`], where the earlier cycles' begin
/// (an episode on one of theirs would be calibrated on itself).
pub fn check_seed(seed: u64) -> Result<(), UsageError> {
    if seed >= tandem_cosim::WARM_UP_SEEDS {
        return Err(UsageError(format!(
            "seed {seed}: seeds from {} (2^40) on are the earlier cycles' (--warm-up); use a smaller one",
            tandem_cosim::WARM_UP_SEEDS
        )));
    }
    Ok(())
}

/// A `--safety` argument.
pub fn safety_mode(name: &str) -> Result<SafetyMode, UsageError> {
    SafetyMode::named(name)
        .ok_or_else(|| UsageError(format!("unknown safety mode `{name}` (ssm, pfl or off)")))
}

/// Runs one episode, recording it to `record`, tracing it to `trace` and writing its percept
/// log to `percepts` when given.
pub fn episode(
    setup: &Setup,
    cfg: &EpisodeConfig,
    record: Option<&Path>,
    trace: Option<&Path>,
    percepts: Option<(&Path, &Path)>,
) -> Result<EpisodeResult, UsageError> {
    let at = |p: &Path, e: &dyn std::fmt::Display| UsageError(format!("{}: {e}", p.display()));
    let mut recording = match record {
        Some(path) => Some(RerunRecorder::to_file(path).map_err(|e| at(path, &e))?),
        None => None,
    };
    let mut tracing = match trace {
        Some(path) => {
            let file = std::fs::File::create(path).map_err(|e| at(path, &e))?;
            Some(crate::trace::Trace::new(std::io::BufWriter::new(file)))
        }
        None => None,
    };
    let (mut none_a, mut none_b) = (NoRecorder, NoRecorder);
    let a: &mut dyn Recorder = match recording.as_mut() {
        Some(r) => r,
        None => &mut none_a,
    };
    let b: &mut dyn Recorder = match tracing.as_mut() {
        Some(t) => t,
        None => &mut none_b,
    };
    let mut tee = Tee(a, b);
    let r = match percepts {
        None => run_recorded(setup, cfg, &mut tee),
        Some((path, scene)) => run_logged(setup, cfg, &mut tee).and_then(|(r, log)| {
            write_log(log, path, scene).map_err(|e| tandem_cosim::CosimError::Scene(e.0))?;
            Ok(r)
        }),
    }
    .map_err(|e| UsageError(e.to_string()))?;
    if let (Some(rec), Some(path)) = (recording, record) {
        rec.finish().map_err(|e| at(path, &e))?;
    }
    if let (Some(t), Some(path)) = (tracing, trace) {
        t.finish().map_err(|e| at(path, &e))?;
    }
    Ok(r)
}

/// Writes a percept log, naming its scene by its absolute path.
fn write_log(mut log: PerceptLog, path: &Path, scene: &Path) -> Result<(), UsageError> {
    log.header.scene_fnv64 = Some(crate::shard::scene_digest(scene)?);
    let scene = std::fs::canonicalize(scene).unwrap_or_else(|_| scene.to_path_buf());
    log.header.scene = Some(scene.display().to_string());
    std::fs::write(path, log.to_json_lines())
        .map_err(|e| UsageError(format!("{}: {e}", path.display())))
}

/// What `tandem run` writes besides the summary.
pub struct Outputs<'a> {
    pub gantt: Option<&'a Path>,
    pub record: Option<&'a Path>,
    pub trace: Option<&'a Path>,
    pub percepts: Option<&'a Path>,
    /// The safety mode instead of the scene's.
    pub safety: Option<SafetyMode>,
    /// The earlier cycles the calibration starts from.
    pub warm_up: u64,
    pub json: bool,
    pub timing: bool,
}

pub fn run(
    scene: &Path,
    worker_name: &str,
    planner_name: &str,
    seed: u64,
    out: Outputs,
) -> Result<(), UsageError> {
    let Outputs {
        gantt,
        record,
        trace,
        percepts,
        safety,
        warm_up,
        json,
        timing,
    } = out;
    check_seed(seed)?;
    let worker = worker(scene, worker_name)?;
    let setup = setup(scene, safety)?;
    let earlier = earlier_cycles(&setup, &worker, warm_up)?;
    let cfg = EpisodeConfig::new(worker, planner(planner_name)?, seed).after(earlier);
    let r = episode(&setup, &cfg, record, trace, percepts.map(|p| (p, scene)))?;
    if let Some(path) = gantt {
        let title = format!("{worker_name} worker, {planner_name} planner, seed {seed}");
        std::fs::write(path, crate::gantt::svg(&r, setup.robots.len(), &title))
            .map_err(|e| UsageError(format!("{}: {e}", path.display())))?;
    }
    if json {
        println!(
            "{}",
            serde_json::to_string(&output(&r, &setup, timing))
                .map_err(|e| UsageError(e.to_string()))?
        );
        return Ok(());
    }
    let state = if r.completed {
        "completed".to_string()
    } else {
        let why: Vec<String> = r
            .unfinished
            .iter()
            .map(|u| format!("{} {}", u.action, u.why.name().replace('_', " ")))
            .collect();
        format!("INCOMPLETE ({})", why.join(", "))
    };
    println!(
        "{worker_name} worker, {planner_name} planner, seed {seed}: {state} in {:.2} s, {} plans",
        r.completion_s, r.replans
    );
    for a in &r.actions {
        println!(
            "  {:<8} {:<7} {:>6.2} – {:>6.2} s",
            a.name, a.agent, a.start_s, a.end_s
        );
    }
    let f = &r.failures;
    println!(
        "  closest body–arm distance {:.3} m; recognised {} of {} human actions correctly ({} revised)",
        r.safety.min_separation_m, r.recognized_correctly, r.recognized, f.revisions
    );
    println!(
        "  failed actions {} (redone), conflicts {} (both went for one object)",
        f.failed_actions, f.conflicts
    );
    let s = &r.safety;
    println!(
        "  safety ({}): {} separation and {} contact stops, {:.2} s lost to slowing, {:.3} s \
         moving below S_p; contacts the robot caused {} ({} over their limit, largest {:.0} % of \
         its limit), the person caused {}",
        s.mode,
        s.separation_stops,
        s.contact_stops,
        s.slowdown_s,
        s.below_protective_s,
        s.contacts_while_moving(),
        s.exceedances(),
        100.0 * s.worst_force_fraction(),
        s.contacts_by_person()
    );
    for r in s
        .regions
        .iter()
        .filter(|r| r.contacts + r.person_contacts > 0)
    {
        println!(
            "    {:<9} {} contacts ({} clamped), largest {:.0} N of {:.0} N; {} the person caused \
             (largest {:.0} N)",
            r.region.name(),
            r.contacts,
            r.clamped,
            r.max_force_n,
            r.limit_n,
            r.person_contacts,
            r.max_person_force_n
        );
    }
    if let Some(d) = s.min_arm_separation_m {
        println!(
            "  arms: closest {d:.3} m apart; {} starts held back (their paths would meet)",
            s.arm_path_waits
        );
    }
    if timing {
        println!("  planner time {:.2} ms", 1e3 * r.planner_time_s);
    }
    Ok(())
}

fn output<'a>(r: &'a EpisodeResult, setup: &'a Setup, timing: bool) -> Output<'a> {
    Output {
        completed: r.completed,
        completion_s: r.completion_s,
        actions: r
            .actions
            .iter()
            .map(|a| Action {
                name: &a.name,
                agent: a.agent.to_string(),
                start_s: a.start_s,
                end_s: a.end_s,
                estimated_s: a.estimated_s,
                half_width_s: a.half_width_s,
                planned_s: a.planned_s,
                tracking_error_rad: a.tracking_error_rad,
            })
            .collect(),
        replans: r.replans,
        failed_actions: r.failures.failed_actions,
        conflicts: r.failures.conflicts,
        revisions: r.failures.revisions,
        min_hand_arm_distance_m: r.safety.min_separation_m,
        recognized: r.recognized,
        recognized_correctly: r.recognized_correctly,
        safety: Safety::from(&r.safety),
        decisions: decisions(setup, &r.dispatched),
        unfinished: r
            .unfinished
            .iter()
            .map(|u| UnfinishedOut {
                action: &u.action,
                why: u.why.name(),
            })
            .collect(),
        planner_time_s: timing.then_some(r.planner_time_s),
    }
}
