//! `tandem`: the command-line program.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::{Parser, Subcommand};

mod compare_cmd;
mod demo;
mod demonstrate_cmd;
mod experiment;
mod fit_cmd;
mod gantt;
mod generate_cmd;
mod ik_bench;
mod merge_cmd;
mod plan_cmd;
mod progress;
mod replay_cmd;
mod robot_cmd;
mod run_cmd;
mod shard;
mod tables;
mod tune_cmd;
mod tune_plot;

/// The default scene, relative to the workspace root.
const DEFAULT_SCENE: &str = "scenes/desktop_assembly.toml";

#[derive(Parser)]
#[command(
    name = "tandem",
    version,
    about = "Human-robot assembly co-simulation and robust task planning"
)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand)]
enum Command {
    /// Scenes: `tandem scene generate` writes a random assembly line.
    Scene {
        #[command(subcommand)]
        action: SceneCommand,
    },
    /// Solve one allocation problem given as JSON (a file, or `-` for stdin); print the plan as JSON.
    Plan {
        /// The problem file, or `-` to read standard input.
        problem: String,
        /// Stop after this many seconds with the best plan found, `"optimal":false` and the
        /// proven relative `"gap"`.
        #[arg(long)]
        time_limit: Option<f64>,
        /// The relative optimality gap: a plan counts as optimal once no other can beat it by
        /// more than this fraction (default 1e-6; MILP solvers' usual default is 1e-4).
        #[arg(long)]
        gap: Option<f64>,
    },
    /// Extract sigma-lognormal strokes from recorded hand trajectories (CSV columns trial,t,x,y).
    Fit {
        /// The trajectory file: one row a sample, seconds and metres.
        trajectories: PathBuf,
        /// Print JSON instead of a table.
        #[arg(long)]
        json: bool,
        /// Report each trial (with `--strokes per-axis`: fit each trial on its own instead of
        /// one model over all of them).
        #[arg(long)]
        per_trial: bool,
        /// `auto` (add planar strokes while each gains 1 dB), a number of planar strokes, or
        /// `per-axis` (one lognormal per axis: the stroke a scene's `[human] strokes` reads).
        #[arg(long, default_value = "auto")]
        strokes: fit_cmd::Strokes,
    },
    /// Run one episode of the co-simulation.
    Run {
        /// The scene file.
        #[arg(default_value = DEFAULT_SCENE)]
        scene: PathBuf,
        /// `efficient`, `lazy`, `slacking`, `natural`, `tiring`, or a worker described under [workers.NAME] in the scene.
        #[arg(long, default_value = "efficient")]
        worker: String,
        /// `robust`, `baseline`, `adaptive` or `human` (every action the person can do is theirs).
        #[arg(long, default_value = "robust")]
        planner: String,
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Also report wall-clock figures (the planner's time), which differ between runs.
        #[arg(long)]
        timing: bool,
        /// Write a chart of who did what when (SVG).
        #[arg(long)]
        gantt: Option<PathBuf>,
        /// Record the episode for the rerun viewer (`.rrd`).
        #[arg(long)]
        record: Option<PathBuf>,
        /// Write one CSV row per physics step: the hand, the arm's speed, the separation, the
        /// protective distance, the speed override and the robot's state.
        #[arg(long)]
        trace: Option<PathBuf>,
        /// `ssm`, `pfl` or `off` instead of the scene's `[safety] mode`.
        #[arg(long)]
        safety: Option<String>,
        /// The line's earlier cycles (episodes of the same worker on other seeds) whose
        /// prediction errors the robust planner's intervals are calibrated on; 0: none.
        #[arg(long, default_value_t = tandem_lab::WARM_UP_CYCLES)]
        warm_up: u64,
        /// Write the percept log (JSON Lines): what the episode's decisions were made from,
        /// for `tandem replay`.
        #[arg(long)]
        percepts: Option<PathBuf>,
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Run the decision side (belief, timing, planner, dispatch) on a percept log with no
    /// simulator behind it, and print its decisions
    Replay {
        /// The percept log (JSON Lines, as `run --percepts` writes it).
        log: PathBuf,
        /// The scene, instead of the one the log's header names.
        #[arg(long)]
        scene: Option<PathBuf>,
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Monte Carlo over seeded workers for every worker × planner, in parallel.
    Compare {
        /// The scene file.
        #[arg(default_value = DEFAULT_SCENE)]
        scene: PathBuf,
        /// Episodes per worker × planner cell.
        #[arg(long, default_value_t = 100)]
        seeds: u64,
        /// Also write every episode as a CSV row.
        #[arg(long)]
        csv: Option<PathBuf>,
        /// Print JSON instead of a table.
        #[arg(long)]
        json: bool,
        /// Also report the wall-clock time, which differs between runs.
        #[arg(long)]
        timing: bool,
        /// Run only shard I of N of the episodes (`auto/N`: I from SLURM_ARRAY_TASK_ID or
        /// JOB_COMPLETION_INDEX) and write their rows to --csv for `tandem merge`.
        #[arg(long)]
        shard: Option<String>,
        /// The line's earlier cycles (episodes of the same worker on other seeds) whose
        /// prediction errors the robust planner's intervals are calibrated on; 0: none.
        #[arg(long, default_value_t = tandem_lab::WARM_UP_CYCLES)]
        warm_up: u64,
        /// Record the best and the worst episode of each cell (by completion time) into this
        /// folder, named after worker, planner and seed.
        #[arg(long)]
        record_dir: Option<PathBuf>,
        /// `ssm`, `pfl` or `off` instead of the scene's `[safety] mode`.
        #[arg(long)]
        safety: Option<String>,
    },
    /// Combine the shard files of one `compare` or `tune` sweep into what the unsharded run prints.
    Merge {
        /// The shard files (every shard of the run, once each).
        #[arg(required = true)]
        files: Vec<PathBuf>,
        /// Print JSON instead of a table.
        #[arg(long)]
        json: bool,
        /// Also write the merged rows (as the unsharded run's --csv would).
        #[arg(long)]
        csv: Option<PathBuf>,
    },
    /// Record demonstrations of a simulated worker doing a scene's actions (trial,t,x,y CSV,
    /// the format `tandem fit` and a scene's `[human] demonstrations` read).
    Demonstrate {
        /// The scene file.
        #[arg(default_value = DEFAULT_SCENE)]
        scene: PathBuf,
        /// The worker to record.
        #[arg(long, default_value = "efficient")]
        worker: String,
        /// How many demonstrations (each one action, from a random start, object and area of the scene).
        #[arg(long, default_value_t = 24)]
        trials: usize,
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Sample rate of the recording, Hz, and its noise, metres.
        #[arg(long, default_value_t = 120.0)]
        rate_hz: f64,
        #[arg(long, default_value_t = 0.001)]
        noise_m: f64,
        /// Where to write the CSV.
        #[arg(long)]
        out: PathBuf,
    },
    /// Describe a URDF robot: what the file holds and what was loaded.
    Robot {
        /// The URDF file.
        urdf: PathBuf,
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
        /// Benchmark IK instead: solve N reachable tool-down targets from the home pose.
        #[arg(long, value_name = "N")]
        ik: Option<usize>,
        /// The seed of the benchmark's targets.
        #[arg(long, default_value_t = 0)]
        seed: u64,
    },
    /// Run every robot action of a scene in the physics world at several speed scales: estimated
    /// and executed durations, and whether each object ended in its area.
    Tune {
        /// The scene file.
        #[arg(default_value = DEFAULT_SCENE)]
        scene: PathBuf,
        /// Comma-separated speed scales (multiplying the joint velocity and acceleration limits).
        #[arg(long, value_delimiter = ',', default_value = "1")]
        speed_scale: Vec<f64>,
        /// Print JSON instead of a table.
        #[arg(long)]
        json: bool,
        /// Also write one row per speed scale (the file `tandem merge` reads).
        #[arg(long)]
        csv: Option<PathBuf>,
        /// Run only shard I of N of the speed scales (`auto/N` as for compare); needs --csv.
        #[arg(long)]
        shard: Option<String>,
        /// Also run N seeded co-simulated episodes at each speed scale.
        #[arg(long)]
        episodes: Option<u64>,
        /// The worker of the episodes (as for `run`).
        #[arg(long, default_value = "efficient")]
        worker: String,
        /// The planner of the episodes.
        #[arg(long, default_value = "robust")]
        planner: String,
        /// `ssm`, `pfl` or `off` instead of the scene's `[safety] mode`, for the episodes.
        #[arg(long)]
        safety: Option<String>,
        /// The line's earlier cycles (episodes of the same worker on other seeds) whose
        /// prediction errors the robust planner's intervals are calibrated on; 0: none.
        #[arg(long, default_value_t = tandem_lab::WARM_UP_CYCLES)]
        warm_up: u64,
        /// Plot completion time and the safety figures against the speed scale (SVG; needs
        /// --episodes).
        #[arg(long)]
        svg: Option<PathBuf>,
    },
    /// Show a scene's task, the robot's measured durations, and the baseline and robust plans at its start (the default command).
    Task {
        /// The scene file.
        #[arg(default_value = DEFAULT_SCENE)]
        scene: PathBuf,
        /// Uncertainty half-width σ of each human duration, as a fraction of it.
        #[arg(long, default_value_t = 0.3)]
        sigma_factor: f64,
    },
}

#[derive(Subcommand)]
enum SceneCommand {
    /// Write a random assembly line as a self-contained scene folder (scene.toml, the UR5's
    /// description, demonstrations for the human model) that `tandem run DIR/scene.toml` runs.
    Generate {
        /// How many pick-and-place actions.
        #[arg(long)]
        actions: usize,
        /// How many robot arms: UR5s side by side along the far edge (1 to 3).
        #[arg(long, default_value_t = 1)]
        robots: usize,
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// The folder to write.
        #[arg(long)]
        out: PathBuf,
    },
}

/// The default scene: relative to the working directory, else in the source tree this binary
/// was built from (so `cargo run` works from any folder of the workspace).
fn default_scene() -> PathBuf {
    let relative = PathBuf::from(DEFAULT_SCENE);
    if relative.exists() {
        return relative;
    }
    let built = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(DEFAULT_SCENE);
    if built.exists() {
        built
    } else {
        relative
    }
}

/// The scene given, with the default one found wherever `cargo run` starts from.
fn locate(scene: PathBuf) -> PathBuf {
    if scene.as_os_str() == DEFAULT_SCENE {
        default_scene()
    } else {
        scene
    }
}

/// The `--shard` option: all of the sweep when absent.
fn shard_of(text: Option<&str>) -> Result<shard::Shard, UsageError> {
    Ok(text.map_or(Ok(shard::Shard::ALL), shard::Shard::parse)?)
}

/// A failure caused by the user's input: reported on one line, exit code 2.
#[derive(Debug)]
pub struct UsageError(pub String);

impl From<tandem_lab::LabError> for UsageError {
    fn from(e: tandem_lab::LabError) -> UsageError {
        UsageError(e.to_string())
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Some(Command::Plan {
            problem,
            time_limit,
            gap,
        }) => plan_cmd::run(&problem, time_limit, gap),
        Some(Command::Robot {
            urdf,
            json,
            ik,
            seed,
        }) => robot_cmd::run(&urdf, json, ik.map(|n| (n, seed))),
        Some(Command::Run {
            scene,
            worker,
            planner,
            seed,
            gantt,
            record,
            trace,
            percepts,
            safety,
            warm_up,
            json,
            timing,
        }) => safety
            .as_deref()
            .map(tandem_lab::safety_mode)
            .transpose()
            .map_err(UsageError::from)
            .and_then(|safety| {
                run_cmd::run(
                    &locate(scene),
                    &worker,
                    &planner,
                    seed,
                    run_cmd::Outputs {
                        gantt: gantt.as_deref(),
                        record: record.as_deref(),
                        trace: trace.as_deref(),
                        percepts: percepts.as_deref(),
                        safety,
                        warm_up,
                        json,
                        timing,
                    },
                )
            }),
        Some(Command::Compare {
            scene,
            seeds,
            csv,
            json,
            timing,
            shard,
            record_dir,
            safety,
            warm_up,
        }) => shard_of(shard.as_deref()).and_then(|shard| {
            let safety = safety.as_deref().map(tandem_lab::safety_mode).transpose()?;
            compare_cmd::run(
                &locate(scene),
                compare_cmd::Options {
                    seeds,
                    csv: csv.as_deref(),
                    json,
                    timing,
                    shard,
                    record_dir: record_dir.as_deref(),
                    safety,
                    warm_up,
                },
            )
        }),
        Some(Command::Replay { log, scene, json }) => replay_cmd::run(&log, scene.as_deref(), json),
        Some(Command::Merge { files, json, csv }) => merge_cmd::run(&files, json, csv.as_deref()),
        Some(Command::Scene {
            action:
                SceneCommand::Generate {
                    actions,
                    robots,
                    seed,
                    out,
                },
        }) => generate_cmd::run(generate_cmd::Request {
            actions,
            robots,
            seed,
            out: &out,
        }),
        Some(Command::Demonstrate {
            scene,
            worker,
            trials,
            seed,
            rate_hz,
            noise_m,
            out,
        }) => demonstrate_cmd::run(
            &locate(scene),
            &worker,
            demonstrate_cmd::Recording {
                trials,
                seed,
                rate_hz,
                noise_m,
            },
            &out,
        ),
        Some(Command::Tune {
            scene,
            speed_scale,
            json,
            csv,
            shard,
            episodes,
            worker,
            planner,
            safety,
            warm_up,
            svg,
        }) => shard_of(shard.as_deref()).and_then(|shard| {
            let scene = locate(scene);
            let episodes = match episodes {
                Some(n) => Some(tandem_lab::tune::EpisodeRequest {
                    n,
                    worker: tandem_lab::worker(&scene, &worker)?,
                    worker_name: worker,
                    planner: tandem_lab::planner(&planner)?,
                    safety: safety.as_deref().map(tandem_lab::safety_mode).transpose()?,
                    warm_up,
                }),
                None => None,
            };
            tune_cmd::run(
                &scene,
                tune_cmd::Options {
                    scales: &speed_scale,
                    json,
                    csv: csv.as_deref(),
                    shard,
                    episodes,
                    svg: svg.as_deref(),
                },
            )
        }),
        Some(Command::Fit {
            trajectories,
            json,
            per_trial,
            strokes,
        }) => fit_cmd::run(&trajectories, json, per_trial, strokes),
        Some(Command::Task {
            scene,
            sigma_factor,
        }) => demo::run(&locate(scene), sigma_factor),
        None => experiment::run(&default_scene(), 30, Path::new(experiment::RECORDINGS)),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(UsageError(message)) => {
            eprintln!("error: {message}");
            ExitCode::from(2)
        }
    }
}
