//! `tandem run`: one episode of the co-simulation.

use std::path::Path;

use tandem_cosim::{EpisodeConfig, SafetyMode};
use tandem_lab::{EpisodeReport, Files};

use crate::UsageError;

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
    tandem_lab::check_seed(seed)?;
    let worker = tandem_lab::worker(scene, worker_name)?;
    let setup = tandem_lab::setup(scene, safety)?;
    let earlier = tandem_lab::earlier_cycles(&setup, &worker, warm_up)?;
    let planner = tandem_lab::planner(planner_name)?;
    let cfg = EpisodeConfig::new(worker, planner, seed).after(earlier);
    let files = Files {
        record,
        trace,
        percepts: percepts.map(|p| (p, scene)),
    };
    let r = tandem_lab::episode(&setup, &cfg, files)?;
    if let Some(path) = gantt {
        let title = format!("{worker_name} worker, {planner_name} planner, seed {seed}");
        std::fs::write(path, crate::gantt::svg(&r, setup.robots.len(), &title))
            .map_err(|e| UsageError(format!("{}: {e}", path.display())))?;
    }
    if json {
        println!(
            "{}",
            serde_json::to_string(&EpisodeReport::new(&r, &setup, timing))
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
