//! `tandem tune`: the robot's actions of a scene, in the physics world, at several speeds; with
//! `--episodes N`, N co-simulated episodes of a worker and a planner at each speed too (the
//! line engineer's question: is a faster robot worth it with a person at the bench?).
//!
//! The sweep is the library's ([`tandem_lab::tune`]). Here: the options, the shard files
//! (`--shard I/N` runs every N-th speed scale and writes its rows for `tandem merge`, which
//! prints exactly what the unsharded run prints), the plot and the report.

use std::path::Path;

use tandem_lab::tune::{tune, EpisodeRequest, Request, Run, Runs, ROW_HEADER, SHARD_KIND};

use crate::progress::Progress;
use crate::shard::{self, Shard};
use crate::UsageError;

/// What `tandem tune` is asked for.
pub struct Options<'a> {
    pub scales: &'a [f64],
    pub json: bool,
    pub csv: Option<&'a Path>,
    pub shard: Shard,
    pub episodes: Option<EpisodeRequest>,
    /// Plot completion time and the safety figures against the speed scale (needs episodes).
    pub svg: Option<&'a Path>,
}

pub fn run(path: &Path, o: Options) -> Result<(), UsageError> {
    let request = Request {
        scales: o.scales,
        episodes: o.episodes,
        shard: o.shard,
    };
    // In the order the command line has always refused them.
    request.check_scales()?;
    shard::needs_csv(o.shard, o.csv)?;
    if o.svg.is_some() && request.episodes.is_none() {
        return Err(UsageError(
            "--svg plots the episodes: give --episodes N".into(),
        ));
    }
    request.check()?;
    let identity = request.identity(path)?;
    let unit = if request.episodes.is_some() {
        "episodes"
    } else {
        "speed scales"
    };
    let runs = tune(path, &request, None, &Progress::new(unit, o.shard))?;
    if let Some(csv_path) = o.csv {
        let rows = Run::shard_lines(&runs)?;
        if shard::write_rows(csv_path, SHARD_KIND, &identity, o.shard, ROW_HEADER, &rows)? {
            return Ok(());
        }
    }
    let runs: Vec<Run> = runs.into_iter().map(|r| r.1).collect();
    if let Some(svg) = o.svg {
        crate::tune_plot::write(svg, &runs)?;
    }
    report(path, &runs, o.json)
}

/// Prints the runs: the table, or the JSON.
pub fn report(path: &Path, runs: &[Run], json: bool) -> Result<(), UsageError> {
    if json {
        let text = serde_json::to_string(&Runs { runs })
            .map_err(|e| UsageError(format!("writing the results: {e}")))?;
        println!("{text}");
        return Ok(());
    }
    println!(
        "Robot actions of {}, one after another from the home pose (durations in simulated seconds):",
        path.display()
    );
    for r in runs {
        println!("  speed scale {}:", r.speed_scale);
        for a in &r.actions {
            println!(
                "    {:<8} planned {:>5.2} s  dry run {:>5.2} s  executed {:>5.2} s  tracking {:>5.1} mrad  {}",
                a.name,
                a.estimated_s,
                a.dry_run_s,
                a.executed_s,
                1e3 * a.tracking_error_rad,
                a.outcome
            );
        }
        let total: f64 = r.actions.iter().map(|a| a.executed_s).sum();
        println!("    {:<8} {:>57.2} s", "total", total);
        if let Some(e) = &r.episodes {
            println!(
                "    {} episodes: {:.2} s [{:.2}, {:.2}], {} incomplete; slowed {:.2} s/episode, \
                 {} protective stops, {} drops, {} contacts while moving, closest {:.3} m; \
                 robot executed − estimated {:+.2} s, tracking error up to {:.1} mrad",
                e.n,
                e.mean_s,
                e.ci95_s[0],
                e.ci95_s[1],
                e.incomplete,
                e.ssm_slowdown_s,
                e.protective_stops,
                e.drops,
                e.contacts_while_moving,
                e.min_separation_m,
                e.estimate_error_s,
                1e3 * e.tracking_error_rad
            );
        }
    }
    Ok(())
}
