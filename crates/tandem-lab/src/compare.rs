//! A compare sweep: every preset worker × planner over the same seeds, each worker's episodes
//! after its earlier cycles at the line. The design is paired: every planner meets the same
//! worker with the same seed (common random numbers), so planners are compared seed by seed
//! ([`crate::stats`]).

use std::path::Path;
use std::sync::Arc;

use rayon::prelude::*;
use tandem_cosim::{run_paired, CalibrationSet, EpisodeConfig, Planner, Setup};
use tandem_human::worker::WorkerProfile;

use crate::shard::Shard;
use crate::sweep::{jobs, Job, Row, PLANNERS, ROW_FORMAT, WORKERS};
use crate::LabError;
use crate::Watch;

fn unknown(name: &str) -> LabError {
    LabError::UnknownWorker {
        name: name.to_string(),
        known: WORKERS.join(", "),
    }
}

/// A whole compare sweep of `setup` over `seeds` seeds (this shard's jobs), each preset
/// worker's episodes after `warm_up` earlier cycles: the earlier cycles (to record episodes of
/// the sweep again) and the rows, in job order.
pub fn sweep(
    setup: &Setup,
    seeds: u64,
    warm_up: u64,
    shard: Shard,
    watch: &dyn Watch,
) -> Result<(Earlier, Vec<Row>), LabError> {
    check_seeds(seeds)?;
    let earlier = Earlier::run(setup, warm_up)?;
    let rows = run_cells(setup, seeds, &earlier, shard, watch)?;
    Ok((earlier, rows))
}

/// What a compare sweep's shard files say they hold (`# kind`).
pub const SHARD_KIND: &str = "compare";

/// The parameters that make a compare sweep of the scene file `scene` (its setup `setup`), as
/// its shard files record them (merging refuses shards of different sweeps).
pub fn identity(scene: &Path, setup: &Setup, seeds: u64, warm_up: u64) -> Result<String, LabError> {
    Ok(serde_json::json!({
        "scene": scene.display().to_string(),
        "scene_fnv64": crate::identity::scene_digest(scene)?,
        "safety": setup.safety.mode.name(),
        "seeds": seeds,
        "warm_up": warm_up,
        "workers": WORKERS,
        "planners": PLANNERS.map(|p| p.name()),
        "version": env!("CARGO_PKG_VERSION"),
        "row_format": ROW_FORMAT,
    })
    .to_string())
}

/// A sweep's seeds: at least two (a spread needs two episodes), all below the earlier
/// cycles' seeds.
pub fn check_seeds(seeds: u64) -> Result<(), LabError> {
    crate::check_seed(seeds.saturating_sub(1))?;
    if seeds < 2 {
        return Err(LabError::TooFewSeeds(seeds));
    }
    Ok(())
}

/// Each preset worker with its earlier cycles at this line (run in parallel).
pub struct Earlier(Vec<(&'static str, WorkerProfile, Arc<CalibrationSet>)>);

impl Earlier {
    pub fn run(setup: &Setup, cycles: u64) -> Result<Earlier, LabError> {
        let workers = WORKERS
            .par_iter()
            .map(|&name| {
                let profile = WorkerProfile::named(name).ok_or_else(|| unknown(name))?;
                let earlier = crate::earlier_cycles(setup, &profile, cycles)?;
                Ok((name, profile, earlier))
            })
            .collect::<Result<Vec<_>, LabError>>()?;
        Ok(Earlier(workers))
    }

    /// The episode of `worker` (a preset), `planner` and `seed` after its earlier cycles.
    pub fn episode(
        &self,
        worker: &str,
        planner: Planner,
        seed: u64,
    ) -> Result<EpisodeConfig, LabError> {
        let (_, profile, earlier) = self
            .0
            .iter()
            .find(|(name, ..)| *name == worker)
            .ok_or_else(|| unknown(worker))?;
        Ok(EpisodeConfig::new(profile.clone(), planner, seed).after(earlier.clone()))
    }
}

/// Runs this shard's episodes, each after its worker's earlier cycles; rows in job order.
/// The planners of one worker and seed run side by side on one simulation while they decide
/// alike ([`run_paired`]: the same episodes, computed once where they agree); the worker and
/// seed groups run in parallel.
pub fn run_cells(
    setup: &Setup,
    seeds: u64,
    earlier: &Earlier,
    shard: Shard,
    watch: &dyn Watch,
) -> Result<Vec<Row>, LabError> {
    let mine: Vec<Job> = jobs(seeds)
        .into_iter()
        .filter(|j| shard.takes(j.index))
        .collect();
    watch.start(mine.len());
    let groups = paired(&mine);
    let rows: Result<Vec<Vec<Row>>, LabError> = groups
        .par_iter()
        .map(|group| {
            crate::watch::unless_stopped(watch)?;
            let cfgs = group
                .iter()
                .map(|job| earlier.episode(job.worker, job.planner, job.seed))
                .collect::<Result<Vec<_>, LabError>>()?;
            let results = run_paired(setup, &cfgs)?;
            group.iter().for_each(|_| watch.done_one());
            Ok(group
                .iter()
                .zip(&results)
                .map(|(job, r)| Row::new(job, r))
                .collect())
        })
        .collect();
    watch.finish();
    let mut rows: Vec<Row> = rows?.into_iter().flatten().collect();
    rows.sort_by_key(|r| r.job);
    Ok(rows)
}

/// The jobs grouped by worker and seed (each group's planners in job order), the groups in
/// the order of their first job.
fn paired(jobs: &[Job]) -> Vec<Vec<Job>> {
    let mut groups: Vec<Vec<Job>> = Vec::new();
    let mut index = std::collections::HashMap::new();
    for job in jobs {
        let k = *index.entry((job.worker, job.seed)).or_insert_with(|| {
            groups.push(Vec::new());
            groups.len() - 1
        });
        groups[k].push(*job);
    }
    groups
}
