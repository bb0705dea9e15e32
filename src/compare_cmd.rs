//! `tandem compare`: Monte Carlo over seeded workers for every worker × planner.
//!
//! The sweep itself is the library's ([`tandem_lab::compare`]): every planner meets the same
//! worker with the same seed, so planners are compared seed by seed. Here: the options, the
//! shard files (`--shard I/N` runs every N-th job and writes their rows for `tandem merge`),
//! the recordings of each cell's best and worst episode, and the report.

use std::path::Path;
use std::time::Instant;

use rayon::prelude::*;
use tandem_cosim::{SafetyMode, Setup};
use tandem_lab::compare::{check_seeds, sweep, Earlier};
use tandem_lab::sweep::{Row, PLANNERS, WORKERS};

use crate::progress::Progress;
use crate::shard::{self, Shard};
use crate::UsageError;

/// What `tandem compare` is asked for.
pub struct Options<'a> {
    pub seeds: u64,
    pub csv: Option<&'a Path>,
    pub json: bool,
    pub timing: bool,
    pub shard: Shard,
    /// Record the best and the worst episode of each cell into this folder.
    pub record_dir: Option<&'a Path>,
    /// The safety mode instead of the scene's.
    pub safety: Option<SafetyMode>,
    /// The earlier cycles each worker's calibration starts from.
    pub warm_up: u64,
}

/// Records the best and the worst episode (by completion time; the lower seed on a tie) of
/// every cell again, into `dir` as `WORKER_PLANNER_best_seedS.rrd` and `..._worst_...`: the
/// same seed gives the same episode, so these are the episodes the table counted.
fn record_extremes(
    setup: &Setup,
    earlier: &Earlier,
    rows: &[Row],
    dir: &Path,
) -> Result<(), UsageError> {
    std::fs::create_dir_all(dir).map_err(|e| UsageError(format!("{}: {e}", dir.display())))?;
    let mut wanted = Vec::new();
    for worker in WORKERS {
        for planner in PLANNERS {
            let cell: Vec<&Row> = rows
                .iter()
                .filter(|r| r.worker == worker && r.planner == planner.name())
                .collect();
            let by_time = |a: &&&Row, b: &&&Row| {
                a.completion_s
                    .total_cmp(&b.completion_s)
                    .then(a.seed.cmp(&b.seed))
            };
            let best = cell.iter().min_by(by_time);
            let worst = cell
                .iter()
                .max_by(|a, b| by_time(a, b).then(b.seed.cmp(&a.seed)));
            for (which, row) in [("best", best), ("worst", worst)] {
                if let Some(r) = row {
                    wanted.push((worker, planner, which, r.seed));
                }
            }
        }
    }
    wanted
        .par_iter()
        .map(|&(worker, planner, which, seed)| {
            let path = dir.join(format!("{worker}_{planner}_{which}_seed{seed}.rrd"));
            let files = tandem_lab::Files {
                record: Some(&path),
                ..Default::default()
            };
            tandem_lab::episode(setup, &earlier.episode(worker, planner, seed)?, files)?;
            eprintln!("recorded {}", path.display());
            Ok(())
        })
        .collect::<Result<Vec<()>, UsageError>>()?;
    Ok(())
}

pub fn run(scene: &Path, o: Options) -> Result<(), UsageError> {
    check_seeds(o.seeds)?;
    if o.shard != Shard::ALL && o.record_dir.is_some() {
        return Err(UsageError(
            "--record-dir needs the whole sweep (a shard does not know each cell's best and worst)"
                .into(),
        ));
    }
    shard::needs_csv(o.shard, o.csv)?;
    let setup = tandem_lab::setup(scene, o.safety)?;
    let identity = tandem_lab::compare::identity(scene, &setup, o.seeds, o.warm_up)?;
    let started = Instant::now();
    let progress = Progress::new("episodes", o.shard);
    let (earlier, rows) = sweep(&setup, o.seeds, o.warm_up, o.shard, &progress)?;
    let wall = started.elapsed().as_secs_f64();
    if let Some(path) = o.csv {
        let (kind, lines) = (tandem_lab::compare::SHARD_KIND, Row::shard_lines(&rows));
        if shard::write_rows(path, kind, &identity, o.shard, &Row::header(), &lines)? {
            return Ok(());
        }
    }
    if let Some(dir) = o.record_dir {
        record_extremes(&setup, &earlier, &rows, dir)?;
    }
    crate::tables::report(&rows, o.seeds, o.json, o.timing.then_some(wall))
}
