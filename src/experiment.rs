//! The default job: the paper's experiment on the default scene — every worker × every planner.

use std::path::Path;

use crate::progress::Progress;
use crate::shard::Shard;
use crate::UsageError;
use tandem_lab::compare::{run_cells, Earlier};
use tandem_lab::sweep::{PLANNERS, WORKERS};

/// Where the default job writes its recordings (relative to the working directory).
pub const RECORDINGS: &str = "recordings";

pub fn run(scene: &Path, seeds: u64, recordings: &Path) -> Result<(), UsageError> {
    println!(
        "The experiment of Leu et al. (ISFA 2022) on {}: every worker x every planner (three allocators and the human alone).",
        scene.display()
    );
    std::fs::create_dir_all(recordings)
        .map_err(|e| UsageError(format!("{}: {e}", recordings.display())))?;
    let setup = tandem_lab::setup(scene, None)?;
    let earlier = Earlier::run(&setup, tandem_lab::WARM_UP_CYCLES)?;
    // One recorded episode per cell (seed 0), for the viewer.
    println!("Recordings (seed 0), open with `rerun FILE.rrd`:");
    for worker in WORKERS {
        for planner in PLANNERS {
            let name = planner.name();
            let path = recordings.join(format!("{worker}_{name}.rrd"));
            let files = tandem_lab::Files {
                record: Some(&path),
                ..Default::default()
            };
            let r = tandem_lab::episode(&setup, &earlier.episode(worker, planner, 0)?, files)?;
            let who: Vec<String> = r
                .actions
                .iter()
                .map(|a| {
                    format!(
                        "{}:{}",
                        a.name,
                        if a.agent == tandem_cosim::Agent::Human {
                            "h"
                        } else {
                            "r"
                        }
                    )
                })
                .collect();
            println!(
                "  {:<40} {:>6.2} s  {}",
                path.display().to_string(),
                r.completion_s,
                who.join(" ")
            );
        }
    }
    let rows = run_cells(
        &setup,
        seeds,
        &earlier,
        Shard::ALL,
        &Progress::new("episodes", Shard::ALL),
    )?;
    let summary = tandem_lab::stats::summarise(&rows);
    println!();
    crate::tables::print_table(&summary, seeds);
    println!("(More seeds: `tandem compare --seeds 100`. One episode: `tandem run --worker lazy --planner robust --seed 3`.)");
    Ok(())
}
