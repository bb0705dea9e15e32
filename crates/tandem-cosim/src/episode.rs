//! One episode of the closed loop.

use std::collections::HashMap;
use std::path::Path;
use std::time::Instant;

use tandem_human::adapt::{AdaptConfig, Adapter, Observation};
use tandem_human::lognormal::Lognormal;
use tandem_human::model::{ActionModel, Beta, Phase, Stroke, DEFAULT_TOLERANCE_M};
use tandem_human::observe::Observer;
use tandem_human::recognize::{Recognizer, RecognizerConfig};
use tandem_human::uncertainty::{CurrentAction, Estimator, EstimatorConfig};
use tandem_human::worker::{ActionGeometry, Performance, Worker, WorkerProfile};
use tandem_plan::{
    robot_next_action, solve, Agent as PlanAgent, Mode, PlanAction, Problem, UncertainDuration,
    DEFAULT_EPSILON,
};
use tandem_sim::pick::{estimate, PickPlace};
use tandem_sim::resolve::SearchPath;
use tandem_sim::robot::RobotModel;
use tandem_sim::scene::Scene;
use tandem_sim::world::World;
use tandem_task::{ActionId, Agent, Progress, TaskTree};

/// Which planner assigns the horizon.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Planner {
    /// Eq. 2 with the nominal human durations, trusted as constants.
    Baseline,
    /// Eq. 7 with the adapted durations and the estimated uncertainty.
    Robust,
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CosimError {
    #[error("{0}")]
    Scene(String),
}

/// What an episode needs that does not change between episodes: the task, the scene, the
/// robot, and the nominal human timing.
#[derive(Clone)]
pub struct Setup {
    pub tree: TaskTree,
    pub scene: Scene,
    pub robot: RobotModel,
    /// The nominal stroke timing (one lognormal per table axis; amplitudes from the scene).
    pub timing: Stroke,
    /// The nominal grasp dwell, seconds.
    pub dwell_s: f64,
    /// The robot's dry-run duration of each action it can do from the scene's start (arm at
    /// home, every object where it starts): the same in every episode, so measured once.
    pub home_estimates: HashMap<ActionId, f64>,
}

impl Setup {
    /// Reads the scene file at `path`: its task, its physical scene, its robot.
    pub fn load(path: &Path) -> Result<Setup, CosimError> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| CosimError::Scene(format!("{}: {e}", path.display())))?;
        let tree = TaskTree::from_toml(&text)
            .map_err(|e| CosimError::Scene(format!("{}: {e}", path.display())))?;
        let scene = Scene::load(path).map_err(|e| CosimError::Scene(e.to_string()))?;
        let robot = RobotModel::load(&scene.urdf, &SearchPath::from_env())
            .map_err(|e| CosimError::Scene(e.to_string()))?;
        for a in tree.actions() {
            if scene.object_index(&a.object).is_none() || scene.area(&a.area).is_none() {
                return Err(CosimError::Scene(format!(
                    "{}: action `{}` needs object `{}` and area `{}` in the physical scene",
                    path.display(),
                    a.name,
                    a.object,
                    a.area
                )));
            }
        }
        // The nominal worker: strokes of about 0.8 s whatever their length (lognormal timing
        // describes the motor response; the amplitude comes from the scene).
        let axis = Lognormal {
            d: 1.0,
            t0: -0.05,
            mu: -0.9,
            sigma: 0.3,
        };
        let timing = Stroke {
            axes: vec![
                axis,
                Lognormal {
                    t0: -0.04,
                    mu: -0.92,
                    ..axis
                },
            ],
        };
        let world =
            World::with_robot(&scene, &robot).map_err(|e| CosimError::Scene(e.to_string()))?;
        let mut home_estimates = HashMap::new();
        for id in tree.ids().filter(|a| tree.action(*a).capability.robot) {
            let a = tree.action(id);
            let (Some(object), Some(area)) = (scene.object_index(&a.object), scene.area(&a.area))
            else {
                continue;
            };
            let report = estimate(&world, object, area);
            home_estimates.insert(
                id,
                if report.placed() {
                    report.duration_s
                } else {
                    f64::NAN
                },
            );
        }
        Ok(Setup {
            tree,
            scene,
            robot,
            timing,
            dwell_s: 0.25,
            home_estimates,
        })
    }

    /// The nominal model of an action done from `from` (hand position) on the present scene.
    fn model(&self, from: [f64; 2], object: [f64; 2], area: [f64; 2]) -> ActionModel {
        ActionModel {
            reach: Stroke::toward(&self.timing, &[object[0] - from[0], object[1] - from[1]]),
            dwell_s: self.dwell_s,
            carry: Stroke::toward(&self.timing, &[area[0] - object[0], area[1] - object[1]]),
        }
    }
}

/// One episode's settings.
#[derive(Debug, Clone, PartialEq)]
pub struct EpisodeConfig {
    pub worker: WorkerProfile,
    pub planner: Planner,
    pub seed: u64,
    /// The episode ends, incomplete, at this simulated time.
    pub time_limit_s: f64,
    /// While the robot waits, plan again this often.
    pub replan_period_s: f64,
}

impl EpisodeConfig {
    pub fn new(worker: WorkerProfile, planner: Planner, seed: u64) -> EpisodeConfig {
        EpisodeConfig {
            worker,
            planner,
            seed,
            time_limit_s: 120.0,
            replan_period_s: 0.5,
        }
    }
}

/// Who did an action, and when.
#[derive(Debug, Clone, PartialEq)]
pub struct ActionRecord {
    pub name: String,
    pub agent: String,
    pub start_s: f64,
    pub end_s: f64,
}

/// What an episode measured.
#[derive(Debug, Clone, PartialEq)]
pub struct EpisodeResult {
    pub completed: bool,
    /// When the last action ended (or the time limit, if incomplete).
    pub completion_s: f64,
    pub actions: Vec<ActionRecord>,
    pub replans: usize,
    /// Wall time spent in the planner's solves, seconds.
    pub planner_time_s: f64,
    /// The smallest hand–arm distance over the episode, metres.
    pub min_hand_arm_distance_m: f64,
    /// Human actions the recogniser named correctly, of those it named.
    pub recognized_correctly: usize,
    pub recognized: usize,
    /// For each action, whether its object ended inside its area (x, y).
    pub placed: Vec<(String, bool)>,
}

/// How high the hand lifts what it carries, metres, and how long it takes, seconds.
const LIFT_M: f32 = 0.05;
const LIFT_RAMP_S: f64 = 0.15;

struct HumanJob {
    action: ActionId,
    object: usize,
    perf: Performance,
    model: ActionModel,
    recognizer: Recognizer,
    recognized: Option<ActionId>,
    grasped: bool,
    released: bool,
    phase: Option<Phase>,
}

struct RobotJob {
    action: ActionId,
    pick: PickPlace,
    start_s: f64,
}

/// A plan the planner made, as a recorder sees it.
#[derive(Debug, Clone, PartialEq)]
pub struct PlanEvent {
    pub t: f64,
    /// Each horizon action, its object's index in the scene, and who the plan gives it to.
    pub assignment: Vec<(String, usize, String)>,
    pub makespan_s: f64,
    /// t̄_0 and σ_0 (the planner's, i.e. 3σ in robust mode) of the human's current action.
    pub current: Option<(f64, f64)>,
    /// The mean σ_h over the horizon's human actions.
    pub sigma_h_mean_s: f64,
    /// The action the robot starts, if any.
    pub robot_starts: Option<String>,
}

/// Sees an episode as it runs (a recording, a live view). Every method has a default that
/// does nothing.
pub trait Recorder {
    /// Before the first step.
    fn start(&mut self, _setup: &Setup, _world: &World) {}
    /// After every physics step.
    fn step(&mut self, _world: &World) {}
    /// After every plan.
    fn plan(&mut self, _event: &PlanEvent) {}
    /// A line of the episode's log.
    fn log(&mut self, _t: f64, _text: &str) {}
}

/// A recorder that records nothing.
pub struct NoRecorder;

impl Recorder for NoRecorder {}

/// Runs one episode to completion or to its time limit.
pub fn run_episode(setup: &Setup, cfg: &EpisodeConfig) -> Result<EpisodeResult, CosimError> {
    run_recorded(setup, cfg, &mut NoRecorder)
}

/// Runs one episode, showing it to `recorder`.
pub fn run_recorded(
    setup: &Setup,
    cfg: &EpisodeConfig,
    recorder: &mut dyn Recorder,
) -> Result<EpisodeResult, CosimError> {
    let tree = &setup.tree;
    let scene = &setup.scene;
    let mut world =
        World::with_robot(scene, &setup.robot).map_err(|e| CosimError::Scene(e.to_string()))?;
    let mut progress = Progress::new(tree);
    let mut worker =
        Worker::new(cfg.worker.clone(), cfg.seed).map_err(|e| CosimError::Scene(e.to_string()))?;
    let mut observer = Observer::new(cfg.worker.noise_m, 9, cfg.seed.wrapping_add(1));
    let mut adapter = Adapter::new(2, AdaptConfig::default());
    let mut estimator = Estimator::new(EstimatorConfig::default(), cfg.seed.wrapping_add(2));
    let hover = scene.spec.hand.start[2] as f32;
    let object_of: Vec<usize> = tree
        .actions()
        .iter()
        .map(|a| scene.object_index(&a.object).unwrap_or(0))
        .collect();
    let area_of: Vec<[f64; 2]> = tree
        .actions()
        .iter()
        .map(|a| scene.area(&a.area).map_or([0.0; 2], |x| x.center))
        .collect();
    let area_spec: Vec<_> = tree
        .actions()
        .iter()
        .map(|a| scene.area(&a.area).cloned())
        .collect();

    let mut human: Option<HumanJob> = None;
    let mut robot: Option<RobotJob> = None;
    let mut plan: Vec<(ActionId, PlanAgent)> = Vec::new();
    let mut plan_event = true;
    let mut next_plan = 0.0;
    let mut robot_cannot: Vec<bool> = vec![false; tree.len()];
    // Dry-run durations, valid while the arm stays where it is (cleared when it finishes an
    // action); at the start they are the setup's.
    let mut estimates: HashMap<ActionId, f64> = setup.home_estimates.clone();
    let mut records = Vec::new();
    let (mut replans, mut planner_time) = (0, 0.0);
    let (mut recognized, mut recognized_correctly) = (0, 0);

    recorder.start(setup, &world);
    let max_steps = (cfg.time_limit_s / world.dt as f64).ceil() as u64 + 1;
    for _ in 0..max_steps {
        let t = world.time;
        if progress.all_done() {
            break;
        }

        // The human takes the next action the plan gives them (or the only one they may do).
        if human.is_none() {
            let enabled: Vec<ActionId> = progress
                .enabled(tree)
                .into_iter()
                .filter(|a| tree.action(*a).capability.human)
                .collect();
            let planned = enabled
                .iter()
                .copied()
                .find(|a| plan.contains(&(*a, PlanAgent::Human)));
            let only_mine = enabled
                .iter()
                .copied()
                .find(|a| !tree.action(*a).capability.robot || robot_cannot[a.0]);
            let unplanned = plan.is_empty().then(|| enabled.first().copied()).flatten();
            if let Some(a) = planned.or(only_mine).or(unplanned) {
                if progress.start(tree, a, Agent::Human).is_ok() {
                    let hand = world.hand_position();
                    let o = world.object_position(object_of[a.0]);
                    let from = [hand.x as f64, hand.y as f64];
                    let object = [o.x as f64, o.y as f64];
                    let model = setup.model(from, object, area_of[a.0]);
                    let perf = worker.perform(
                        &model,
                        &ActionGeometry {
                            start: from,
                            object,
                            area: area_of[a.0],
                        },
                        t,
                    );
                    let candidates = enabled
                        .iter()
                        .map(|c| {
                            let p = world.object_position(object_of[c.0]);
                            (c.0, [p.x as f64, p.y as f64])
                        })
                        .collect();
                    human = Some(HumanJob {
                        action: a,
                        object: object_of[a.0],
                        perf,
                        model,
                        recognizer: Recognizer::new(candidates, RecognizerConfig::default()),
                        recognized: None,
                        grasped: false,
                        released: false,
                        phase: None,
                    });
                    observer.reset();
                    recorder.log(t, &format!("human starts {}", tree.action(a).name));
                }
            }
        }

        // The hand follows the worker's path; it takes and lets go of its object.
        let mut human_done = false;
        if let Some(job) = human.as_mut() {
            let (xy, _) = job.perf.path.state(t);
            // The hand moves at its hover height; holding an object, it lifts it clear of the
            // table (ramping up after the grasp, down before the release).
            let ramp = |x: f64| (x / LIFT_RAMP_S).clamp(0.0, 1.0) as f32;
            let lift = if job.grasped {
                ramp(t - job.perf.grasp_s) * ramp(job.perf.release_s - t)
            } else {
                0.0
            };
            world.move_hand(rapier_vec(xy, hover + LIFT_M * lift));
            if !job.grasped && t >= job.perf.grasp_s {
                job.grasped = world.hand_grasp(job.object);
            }
            if job.grasped && !job.released && t >= job.perf.release_s {
                world.hand_release();
                job.released = true;
            }
            human_done = job.released && t >= job.perf.end_s + 0.1;

            // Observation, recognition, adaptation.
            if let Some(e) = observer.sample(t, {
                let p = world.hand_position();
                [p.x as f64, p.y as f64]
            }) {
                if job.recognized.is_none() {
                    if let Some(id) = job.recognizer.observe(&e) {
                        job.recognized = Some(ActionId(id));
                        recognized += 1;
                        recognized_correctly += usize::from(id == job.action.0);
                        plan_event = true;
                        recorder.log(
                            t,
                            &format!(
                                "recognised the human's action as {}",
                                tree.action(ActionId(id)).name
                            ),
                        );
                    }
                }
                let dwell_end = job.perf.grasp_s + job.model.dwell_s * job.perf.beta[0].time_scale;
                let (phase, clock, goal, stroke) = if e.t < job.perf.grasp_s {
                    (
                        Phase::Reach,
                        e.t - job.perf.path.start_s(),
                        job.perf.path.segments()[1].state(job.perf.grasp_s).0,
                        &job.model.reach,
                    )
                } else if e.t >= dwell_end {
                    (
                        Phase::Carry,
                        e.t - dwell_end,
                        area_of[job.action.0],
                        &job.model.carry,
                    )
                } else {
                    (
                        Phase::Dwell,
                        e.t - job.perf.grasp_s,
                        [0.0; 2],
                        &job.model.reach,
                    )
                };
                if job.phase != Some(phase) {
                    adapter.start_stroke();
                    job.phase = Some(phase);
                }
                if phase != Phase::Dwell && clock > 0.0 {
                    let obs = Observation {
                        t: clock,
                        to_go: vec![goal[0] - e.position[0], goal[1] - e.position[1]],
                        velocity: e.velocity.to_vec(),
                    };
                    adapter.observe(stroke, &obs);
                }
            }
        }
        if human_done {
            if let Some(job) = human.take() {
                let _ = progress.finish(tree, job.action);
                recorder.log(
                    t,
                    &format!("human finished {}", tree.action(job.action).name),
                );
                records.push(ActionRecord {
                    name: tree.action(job.action).name.clone(),
                    agent: "human".into(),
                    start_s: job.perf.path.start_s(),
                    end_s: t,
                });
                // The robot's estimates stand: its arm has not moved, and the object the human moved
                // is done with.

                plan_event = true;
            }
        }

        // The robot works, or the world just steps.
        match robot.as_mut() {
            Some(job) => {
                if let Some(report) = job.pick.step(&mut world) {
                    let a = job.action;
                    let start_s = job.start_s;
                    robot = None;
                    let _ = progress.finish(tree, a);
                    if !report.placed() {
                        robot_cannot[a.0] = true;
                    }
                    recorder.log(
                        world.time,
                        &format!(
                            "robot finished {}: {:?}",
                            tree.action(a).name,
                            report.outcome
                        ),
                    );
                    records.push(ActionRecord {
                        name: tree.action(a).name.clone(),
                        agent: "robot0".into(),
                        start_s,
                        end_s: world.time,
                    });
                    estimates.clear();
                    plan_event = true;
                }
            }
            None => world.step(),
        }
        recorder.step(&world);

        // Plan when something happened, and every so often while the robot waits.
        if robot.is_none() && (plan_event || world.time >= next_plan) {
            plan_event = false;
            next_plan = world.time + cfg.replan_period_s;
            let current = human.as_ref().and_then(|h| h.recognized.map(|r| (r, h)));
            let horizon = progress.horizon(tree, current.map(|c| c.0));
            if horizon
                .iter()
                .any(|a| tree.action(*a).capability.robot && !robot_cannot[a.0])
            {
                let hand = world.hand_position();
                let from = current.map_or([hand.x as f64, hand.y as f64], |(r, _)| area_of[r.0]);
                let models: Vec<ActionModel> = horizon
                    .iter()
                    .map(|a| {
                        let o = world.object_position(object_of[a.0]);
                        setup.model(from, [o.x as f64, o.y as f64], area_of[a.0])
                    })
                    .collect();
                let r = DEFAULT_TOLERANCE_M;
                let nominal = [Beta::NOMINAL; 2];
                let (current_u, future): (Option<UncertainDuration>, Vec<(f64, f64)>) =
                    match cfg.planner {
                        Planner::Baseline => (
                            current.map(|(_, h)| {
                                let elapsed = world.time - h.perf.path.start_s();
                                UncertainDuration {
                                    mean_s: (h.model.duration(&nominal, r) - elapsed).max(0.0),
                                    sigma_s: 0.0,
                                }
                            }),
                            models
                                .iter()
                                .map(|m| (m.duration(&nominal, r), 0.0))
                                .collect(),
                        ),
                        Planner::Robust => {
                            let (model, phase, clock) = match current {
                                Some((_, h)) => {
                                    let phase = h.phase.unwrap_or(Phase::Reach);
                                    let clock = match phase {
                                        Phase::Reach => world.time - h.perf.path.start_s(),
                                        Phase::Dwell => world.time - h.perf.grasp_s,
                                        Phase::Carry => {
                                            world.time
                                                - (h.perf.grasp_s
                                                    + h.model.dwell_s * h.perf.beta[0].time_scale)
                                        }
                                    };
                                    (h.model.clone(), phase, clock)
                                }
                                None => (
                                    models
                                        .first()
                                        .cloned()
                                        .unwrap_or_else(|| setup.model(from, from, from)),
                                    Phase::Carry,
                                    f64::INFINITY,
                                ),
                            };
                            let est = estimator.estimate(
                                &adapter,
                                CurrentAction {
                                    model: &model,
                                    phase,
                                    clock,
                                },
                                &models,
                            );
                            let cur = current.map(|_| UncertainDuration {
                                mean_s: est.remaining_s,
                                sigma_s: 3.0 * est.remaining_sigma_s,
                            });
                            (cur, est.future.iter().map(|(m, s)| (*m, 3.0 * s)).collect())
                        }
                    };
                let mut actions = Vec::with_capacity(horizon.len());
                for (k, a) in horizon.iter().enumerate() {
                    let spec = tree.action(*a);
                    let robot_s = if spec.capability.robot && !robot_cannot[a.0] {
                        let d = *estimates
                            .entry(*a)
                            .or_insert_with(|| match &area_spec[a.0] {
                                Some(area) => {
                                    let rep = estimate(&world, object_of[a.0], area);
                                    if rep.placed() {
                                        rep.duration_s
                                    } else {
                                        f64::NAN
                                    }
                                }
                                None => f64::NAN,
                            });
                        d.is_finite().then_some(d)
                    } else {
                        None
                    };
                    if spec.capability.robot && robot_s.is_none() {
                        robot_cannot[a.0] = true;
                    }
                    let human_u = spec.capability.human.then(|| UncertainDuration {
                        mean_s: future[k].0,
                        sigma_s: future[k].1,
                    });
                    if human_u.is_none() && robot_s.is_none() {
                        continue;
                    }
                    actions.push((
                        *a,
                        PlanAction {
                            name: spec.name.clone(),
                            human: human_u,
                            robot_s: vec![robot_s],
                        },
                    ));
                }
                let mode = if cfg.planner == Planner::Robust {
                    Mode::Robust
                } else {
                    Mode::Baseline
                };
                let ids: Vec<ActionId> = actions.iter().map(|a| a.0).collect();
                if let Ok(problem) = Problem::new(
                    mode,
                    DEFAULT_EPSILON,
                    current_u,
                    actions.into_iter().map(|a| a.1).collect(),
                ) {
                    let started = Instant::now();
                    let allocation = solve(&problem);
                    planner_time += started.elapsed().as_secs_f64();
                    replans += 1;
                    plan = ids
                        .iter()
                        .copied()
                        .zip(allocation.assignment.iter().copied())
                        .collect();
                    let next = robot_next_action(&problem, &allocation, 0);
                    let sigmas: Vec<f64> = problem
                        .actions()
                        .iter()
                        .filter_map(|a| a.human.map(|h| h.sigma_s))
                        .collect();
                    recorder.plan(&PlanEvent {
                        t: world.time,
                        assignment: plan
                            .iter()
                            .map(|(a, who)| {
                                (
                                    tree.action(*a).name.clone(),
                                    object_of[a.0],
                                    who.to_string(),
                                )
                            })
                            .collect(),
                        makespan_s: allocation.makespan_s,
                        current: current_u.map(|c| (c.mean_s, c.sigma_s)),
                        sigma_h_mean_s: if sigmas.is_empty() {
                            0.0
                        } else {
                            sigmas.iter().sum::<f64>() / sigmas.len() as f64
                        },
                        robot_starts: next.map(|i| tree.action(ids[i]).name.clone()),
                    });
                    if let Some(i) = next {
                        let a = ids[i];
                        if let (Some(area), true) = (&area_spec[a.0], progress.is_enabled(tree, a))
                        {
                            match PickPlace::plan(&world, object_of[a.0], area) {
                                Ok(pick) => {
                                    if progress.start(tree, a, Agent::Robot(0)).is_ok() {
                                        robot = Some(RobotJob {
                                            action: a,
                                            pick,
                                            start_s: world.time,
                                        });
                                    }
                                }
                                Err(_) => robot_cannot[a.0] = true,
                            }
                        }
                    }
                }
            }
        }
    }

    let placed = tree
        .ids()
        .map(|a| {
            let c = world.object_position(object_of[a.0]);
            let inside = area_spec[a.0].as_ref().is_some_and(|area| {
                (c.x as f64 - area.center[0]).abs() <= area.size[0] / 2.0
                    && (c.y as f64 - area.center[1]).abs() <= area.size[1] / 2.0
            });
            (tree.action(a).name.clone(), inside)
        })
        .collect();
    let completed = progress.all_done();
    let completion_s = if completed {
        records.iter().map(|r| r.end_s).fold(0.0, f64::max)
    } else {
        world.time
    };
    Ok(EpisodeResult {
        completed,
        completion_s,
        actions: records,
        replans,
        planner_time_s: planner_time,
        min_hand_arm_distance_m: world.min_hand_arm_distance as f64,
        recognized_correctly,
        recognized,
        placed,
    })
}

fn rapier_vec(xy: [f64; 2], z: f32) -> tandem_sim::world::Vector3 {
    tandem_sim::world::Vector3::new(xy[0] as f32, xy[1] as f32, z)
}
