//! A tune sweep: the robot's actions of a scene in the physics world at several speed scales
//! (the scale multiplies every joint's velocity and acceleration limit) and, when asked, seeded
//! co-simulated episodes of a worker and a planner at each scale too: the line engineer's
//! question, is a faster robot worth it with a person at the bench?
//!
//! Each speed scale is one job (its index in the list of scales), so a [`Shard`] runs every
//! N-th scale; a [`Run`] round-trips through its shard row ([`Run::to_row`], [`Run::from_row`]).

use std::path::Path;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use tandem_cosim::{
    run_episode, ActionRecord, Agent, EpisodeConfig, EpisodeResult, Planner, SafetyMode, Setup,
};
use tandem_human::worker::WorkerProfile;
use tandem_sim::pick::estimate_and_execute;
use tandem_sim::scene::{AreaSpec, Scene};
use tandem_sim::world::World;
use tandem_task::TaskTree;

use crate::shard::Shard;
use crate::{LabError, Watch};

/// One robot action of the lone-robot run: the estimate the planner starts from (the planned
/// motion), the full-physics dry run, the execution.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Action {
    pub name: String,
    /// The planned motion at this speed (IK and the time law): the timing model's prior.
    pub estimated_s: f64,
    /// A dry run of the action in a copy of the world: with nobody near, the execution.
    pub dry_run_s: f64,
    pub executed_s: f64,
    /// The largest joint tracking error while it moved, rad.
    pub tracking_error_rad: f64,
    pub placed: bool,
    /// What happened, in words.
    pub outcome: String,
}

/// Co-simulated episodes at one speed scale.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Episodes {
    pub n: usize,
    /// Completion time: mean and 95% interval (an incomplete episode counts with its limit).
    pub mean_s: f64,
    pub ci95_s: [f64; 2],
    pub incomplete: usize,
    /// Mean time per episode the safety override cost the robot, s.
    pub ssm_slowdown_s: f64,
    /// Over all episodes: protective stops, parts the cup dropped, contacts while the arm moved.
    pub protective_stops: usize,
    pub drops: usize,
    pub contacts_while_moving: usize,
    /// The smallest hand–arm separation of any episode, m.
    pub min_separation_m: f64,
    /// Robot actions placed: mean of executed − estimated (s), and the largest tracking error.
    pub estimate_error_s: f64,
    pub tracking_error_rad: f64,
}

/// What one speed scale gave: the lone robot's actions and, when asked, the episodes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Run {
    pub speed_scale: f64,
    pub actions: Vec<Action>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub episodes: Option<Episodes>,
}

/// The whole sweep as `tandem tune --json` prints it.
#[derive(Serialize)]
pub struct Runs<'a> {
    pub runs: &'a [Run],
}

/// Co-simulated episodes at each speed scale: how many, with whom.
#[derive(Debug, Clone)]
pub struct EpisodeRequest {
    /// Seeds 0 to `n` − 1 at each scale.
    pub n: u64,
    pub worker: WorkerProfile,
    /// The worker's name, as the shard files record it.
    pub worker_name: String,
    pub planner: Planner,
    /// The safety mode instead of the scene's.
    pub safety: Option<SafetyMode>,
    /// The earlier cycles the calibration starts from (at each speed).
    pub warm_up: u64,
}

/// What a tune sweep is asked for.
#[derive(Debug, Clone)]
pub struct Request<'a> {
    pub scales: &'a [f64],
    pub episodes: Option<EpisodeRequest>,
    /// Which of the scales this process runs.
    pub shard: Shard,
}

impl Request<'_> {
    /// At least one scale, each above zero.
    pub fn check_scales(&self) -> Result<(), LabError> {
        if self.scales.is_empty() {
            return Err(LabError::Option(
                "--speed-scale needs at least one speed scale".into(),
            ));
        }
        if let Some(bad) = self.scales.iter().find(|s| !(s.is_finite() && **s > 0.0)) {
            return Err(LabError::Option(format!(
                "--speed-scale values must be > 0, got {bad}"
            )));
        }
        Ok(())
    }

    /// [`Request::check_scales`]; at least two seeded episodes (an interval needs two), all
    /// below the earlier cycles' seeds.
    pub fn check(&self) -> Result<(), LabError> {
        self.check_scales()?;
        if let Some(e) = &self.episodes {
            crate::check_seed(e.n.saturating_sub(1))?;
            if e.n < 2 {
                return Err(LabError::Option(
                    "--episodes must be at least 2 (an interval needs two episodes)".into(),
                ));
            }
        }
        Ok(())
    }

    /// The parameters that make the sweep, as its shard files record them (merging refuses
    /// shards of different sweeps).
    pub fn identity(&self, path: &Path) -> Result<String, LabError> {
        let episodes = self.episodes.as_ref().map(|e| {
            serde_json::json!({
                "n": e.n,
                "worker": e.worker_name,
                "planner": e.planner.name(),
                "safety": e.safety.map(|m| m.name()),
                "warm_up": e.warm_up,
            })
        });
        Ok(serde_json::json!({
            "scene": path.display().to_string(),
            "scene_fnv64": crate::identity::scene_digest(path)?,
            "speed_scales": self.scales,
            "episodes": episodes,
            "version": env!("CARGO_PKG_VERSION"),
        })
        .to_string())
    }

    /// How many units of progress the shard's jobs make: episodes, or speed scales.
    fn units(&self) -> usize {
        let per_scale = self.episodes.as_ref().map_or(1, |e| e.n as usize);
        let mine = (0..self.scales.len())
            .filter(|i| self.shard.takes(*i))
            .count();
        mine * per_scale
    }
}

/// Runs this shard's speed scales of the scene at `path` in parallel; the runs with their job
/// index (the scale's place in the request), in job order. The episodes start from `setup`
/// (the scene's, under the request's safety mode) when one is given, else from one loaded
/// here. `watch` is told of each episode, or of each scale when there are no episodes.
pub fn tune(
    path: &Path,
    request: &Request,
    setup: Option<&Setup>,
    watch: &dyn Watch,
) -> Result<Vec<(usize, Run)>, LabError> {
    request.check()?;
    let scene = Scene::load(path).map_err(|e| LabError::Scene(e.to_string()))?;
    let work = robot_work(path, &scene)?;
    let loaded;
    let setup = match (&request.episodes, setup) {
        (Some(_), Some(s)) => Some(s),
        (Some(e), None) => {
            loaded = crate::setup(path, e.safety)?;
            Some(&loaded)
        }
        (None, _) => None,
    };
    let mine: Vec<(usize, f64)> = request
        .scales
        .iter()
        .copied()
        .enumerate()
        .filter(|(i, _)| request.shard.takes(*i))
        .collect();
    watch.start(request.units());
    let runs = mine
        .par_iter()
        .map(|&(i, scale)| {
            crate::watch::unless_stopped(watch)?;
            let actions = lone_robot(path, &scene, &work, scale)?;
            let episodes = match (setup, &request.episodes) {
                (Some(s), Some(e)) => Some(episodes(s, e, scale, watch)?),
                _ => {
                    watch.done_one();
                    None
                }
            };
            let run = Run {
                speed_scale: scale,
                actions,
                episodes,
            };
            Ok((i, run))
        })
        .collect::<Result<_, LabError>>();
    watch.finish();
    runs
}

/// A robot action of the scene: its name, object and area.
struct RobotWork {
    name: String,
    object: usize,
    area: AreaSpec,
}

/// The robot's actions of the scene, in the task's order, with their objects and areas.
fn robot_work(path: &Path, scene: &Scene) -> Result<Vec<RobotWork>, LabError> {
    let shown = path.display();
    let text = std::fs::read_to_string(path).map_err(|e| LabError::file(path, e))?;
    let tree = TaskTree::from_toml(&text).map_err(|e| LabError::file(path, e))?;
    let mut work = Vec::new();
    for a in tree.actions().iter().filter(|a| a.capability.robot) {
        let object = scene.object_index(&a.object).ok_or_else(|| {
            LabError::Scene(format!(
                "{shown}: action `{}`: object `{}` has no physical description under [[objects]]",
                a.name, a.object
            ))
        })?;
        let area = scene.area(&a.area).ok_or_else(|| {
            LabError::Scene(format!(
                "{shown}: action `{}`: area `{}` is not declared under [[areas]]",
                a.name, a.area
            ))
        })?;
        work.push(RobotWork {
            name: a.name.clone(),
            object,
            area: area.clone(),
        });
    }
    Ok(work)
}

/// One speed scale: every robot action one after another from the home pose, by the scene's
/// first robot.
fn lone_robot(
    path: &Path,
    scene: &Scene,
    work: &[RobotWork],
    scale: f64,
) -> Result<Vec<Action>, LabError> {
    let mut scene = scene.clone();
    for r in &mut scene.spec.robots {
        r.speed_scale = scale;
    }
    let mut world = World::new(&scene).map_err(|e| LabError::file(path, e))?;
    Ok(work
        .iter()
        .map(|w| {
            let r = estimate_and_execute(&mut world, 0, w.object, &w.area);
            Action {
                name: w.name.clone(),
                estimated_s: r.executed.planned_s,
                dry_run_s: r.estimate.duration_s,
                executed_s: r.executed.duration_s,
                tracking_error_rad: r.executed.tracking_error as f64,
                placed: r.executed.placed(),
                outcome: r.executed.outcome.to_string(),
            }
        })
        .collect())
}

/// `e.n` seeded episodes of the worker and planner with the robot at `scale`.
fn episodes(
    setup: &Setup,
    e: &EpisodeRequest,
    scale: f64,
    watch: &dyn Watch,
) -> Result<Episodes, LabError> {
    let mut setup = setup.clone();
    for r in &mut setup.scene.spec.robots {
        r.speed_scale = scale;
    }
    // A faster arm is slowed differently beside the person: forecast it at this speed.
    setup.refresh_forecast()?;
    // The line's earlier cycles at this speed: the robot's errors depend on it.
    let earlier = crate::earlier_cycles(&setup, &e.worker, e.warm_up)?;
    let results: Vec<EpisodeResult> = (0..e.n)
        .into_par_iter()
        .map(|seed| {
            crate::watch::unless_stopped(watch)?;
            let cfg = EpisodeConfig::new(e.worker.clone(), e.planner, seed).after(earlier.clone());
            let r = run_episode(&setup, &cfg).map_err(LabError::from);
            watch.done_one();
            r
        })
        .collect::<Result<_, _>>()?;
    Ok(Episodes::of(&results))
}

impl Episodes {
    /// The figures of a speed's episodes.
    fn of(results: &[EpisodeResult]) -> Episodes {
        let times: Vec<f64> = results.iter().map(|r| r.completion_s).collect();
        let (mean_s, _, ci95_s) = crate::stats::mean_ci(&times);
        let robot: Vec<&ActionRecord> = results
            .iter()
            .flat_map(|r| r.actions.iter().filter(|a| a.agent != Agent::Human))
            .collect();
        let errors: Vec<f64> = robot
            .iter()
            .filter_map(|a| Some(a.end_s - a.start_s - a.estimated_s?))
            .collect();
        let sum = |f: fn(&EpisodeResult) -> usize| results.iter().map(f).sum::<usize>();
        Episodes {
            n: results.len(),
            mean_s,
            ci95_s,
            incomplete: results.iter().filter(|r| !r.completed).count(),
            ssm_slowdown_s: results.iter().map(|r| r.safety.slowdown_s).sum::<f64>()
                / results.len().max(1) as f64,
            protective_stops: sum(|r| r.safety.separation_stops + r.safety.contact_stops),
            drops: sum(|r| r.failures.drops),
            contacts_while_moving: sum(|r| r.safety.contacts_while_moving()),
            min_separation_m: results
                .iter()
                .map(|r| r.safety.min_separation_m)
                .fold(f64::INFINITY, f64::min),
            estimate_error_s: errors.iter().sum::<f64>() / errors.len().max(1) as f64,
            tracking_error_rad: robot
                .iter()
                .filter_map(|a| a.tracking_error_rad)
                .fold(0.0, f64::max),
        }
    }
}

/// A shard row's header: one column, the run as JSON.
pub const ROW_HEADER: &str = "run";

/// What a tune sweep's shard files say they hold (`# kind`).
pub const SHARD_KIND: &str = "tune";

impl Run {
    /// The run as one shard row: its JSON, CSV-quoted (serde_json writes floats in their
    /// shortest round-trip form, so the merge reads back the same numbers).
    pub fn to_row(&self) -> Result<String, LabError> {
        let json = serde_json::to_string(self)
            .map_err(|e| LabError::Option(format!("writing a row: {e}")))?;
        Ok(format!("\"{}\"", json.replace('"', "\"\"")))
    }

    /// Runs with their job indices as a shard file holds them: (job index, the row).
    pub fn shard_lines(runs: &[(usize, Run)]) -> Result<Vec<(usize, String)>, LabError> {
        runs.iter().map(|(i, r)| Ok((*i, r.to_row()?))).collect()
    }

    /// The run of job `job` from its shard row.
    pub fn from_row(job: usize, text: &str) -> Result<Run, String> {
        let bad = |why: &str| format!("job {job}: {why}");
        let mut r = csv::ReaderBuilder::new()
            .has_headers(false)
            .from_reader(text.as_bytes());
        let rec = r
            .records()
            .next()
            .ok_or_else(|| bad("empty row"))?
            .map_err(|e| bad(&e.to_string()))?;
        let field = rec.get(0).ok_or_else(|| bad("empty row"))?;
        serde_json::from_str(field).map_err(|e| bad(&e.to_string()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(scale: f64) -> Run {
        Run {
            speed_scale: scale,
            actions: vec![Action {
                name: "label \"A\", left".into(),
                estimated_s: 1.0 / 3.0,
                dry_run_s: 2.5,
                executed_s: 2.75,
                tracking_error_rad: 0.1,
                placed: true,
                outcome: "placed".into(),
            }],
            episodes: Some(Episodes {
                n: 20,
                mean_s: 17.123456789012345,
                ci95_s: [16.9, 17.4],
                incomplete: 1,
                ssm_slowdown_s: 0.1 + 0.2,
                protective_stops: 3,
                drops: 0,
                contacts_while_moving: 0,
                min_separation_m: 0.012,
                estimate_error_s: -0.05,
                tracking_error_rad: 0.07,
            }),
        }
    }

    #[test]
    fn a_run_comes_back_from_its_shard_row_exactly() {
        for r in [
            run(1.5),
            Run {
                episodes: None,
                ..run(2.0)
            },
        ] {
            let row = r.to_row().expect("serialises");
            assert_eq!(Run::from_row(3, &row), Ok(r));
        }
        let broken = Run::from_row(7, "\"{not json\"").expect_err("refused");
        assert!(broken.starts_with("job 7: "), "{broken}");
    }

    /// A watcher whose caller was interrupted.
    struct Interrupted;

    impl Watch for Interrupted {
        fn stop_asked(&self) -> bool {
            true
        }
    }

    #[test]
    fn a_sweep_told_to_stop_ends_stopped_and_one_not_told_runs() {
        let desk = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes/desktop_assembly.toml");
        let r = Request {
            scales: &[1.0],
            episodes: None,
            shard: Shard::ALL,
        };
        assert!(matches!(
            tune(&desk, &r, None, &Interrupted),
            Err(LabError::Stopped)
        ));
        let runs = tune(&desk, &r, None, &crate::Quietly).expect("runs");
        assert_eq!(runs.len(), 1);
        assert!(!runs[0].1.actions.is_empty());
    }

    #[test]
    fn a_request_refuses_scales_not_above_zero_and_a_single_episode() {
        let lazy = |n| EpisodeRequest {
            n,
            worker: WorkerProfile::named("lazy").expect("a preset"),
            worker_name: "lazy".into(),
            planner: Planner::Robust,
            safety: None,
            warm_up: 0,
        };
        let cases = [
            (&[][..], None),
            (&[1.0, 0.0][..], None),
            (&[f64::NAN][..], None),
            (&[1.0][..], Some(lazy(1))),
        ];
        for (scales, episodes) in cases {
            let r = Request {
                scales,
                episodes,
                shard: Shard::ALL,
            };
            assert!(matches!(r.check(), Err(LabError::Option(_))), "{r:?}");
        }
        let fine = Request {
            scales: &[0.5, 2.0],
            episodes: Some(lazy(2)),
            shard: Shard::ALL,
        };
        assert!(fine.check().is_ok());
    }
}
