//! One episode of the closed loop: truth → sensors → belief → planner → robot, every step.

use std::sync::Arc;

use crate::calibrate::CalibrationSet;
pub use crate::config::{EpisodeConfig, TIME_LIMIT_S};
use crate::decide::Decider;
use crate::plant::Plant;
use crate::policy::Policy;
use crate::record::{NoRecorder, Recorder};
use crate::replay::{step_line, LogHeader, LogStep, PerceptLog, Recording};
use crate::result::EpisodeResult;
use crate::seeds::Streams;
use crate::setup::{CosimError, Setup};
use crate::truth::Truth;

/// The seeds of the cycles [`warm_up`] runs: disjoint from an experiment's episode seeds
/// (0, 1, 2, ...) by starting far from them.
pub const WARM_UP_SEEDS: u64 = 1 << 40;

/// The line's earlier cycles before an episode of `cfg`: `cycles` episodes of its worker
/// and planner run one after another, on seeds from [`WARM_UP_SEEDS`] on, each calibrated on
/// the ones before it; every cycle's scores, for the episodes that follow them. Cycles that
/// fail to run are an error; incomplete ones count (their scores are what was seen).
pub fn warm_up(
    setup: &Setup,
    cfg: &EpisodeConfig,
    cycles: u64,
) -> Result<Arc<CalibrationSet>, CosimError> {
    let mut scores = (*cfg.earlier).clone();
    for k in 0..cycles {
        let cycle = EpisodeConfig {
            seed: WARM_UP_SEEDS + k,
            earlier: Arc::new(scores.clone()),
            ..cfg.clone()
        };
        scores.extend(&run_episode(setup, &cycle)?.calibration);
    }
    Ok(Arc::new(scores))
}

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
    run_loop(setup, cfg, recorder, None, None, &mut |_, _| {})
}

/// Runs one episode with `policy` in the planner's seat ([`crate::policy`]): the planner
/// still plans (what the person is shown, and its own choice, which the policy is told), the
/// policy chooses what the idle robots start.
pub fn run_with_policy(
    setup: &Setup,
    cfg: &EpisodeConfig,
    policy: &mut dyn Policy,
    recorder: &mut dyn Recorder,
) -> Result<EpisodeResult, CosimError> {
    run_loop(setup, cfg, recorder, None, Some(policy), &mut |_, _| {})
}

/// Runs one episode, showing it to `recorder`, and returns its percept log too (what its
/// decisions were made from: [`crate::replay`]).
pub fn run_logged(
    setup: &Setup,
    cfg: &EpisodeConfig,
    recorder: &mut dyn Recorder,
) -> Result<(EpisodeResult, PerceptLog), CosimError> {
    let mut steps = Vec::new();
    let result = run_loop(setup, cfg, recorder, Some(&mut steps), None, &mut |_, _| {})?;
    let header = log_header(setup, cfg);
    Ok((result, PerceptLog { header, steps }))
}

/// The header of an episode's percept log (the scene's path and digest are the caller's).
fn log_header(setup: &Setup, cfg: &EpisodeConfig) -> LogHeader {
    LogHeader {
        format: crate::replay::FORMAT.into(),
        version: crate::replay::VERSION,
        scene: None,
        scene_fnv64: None,
        planner: cfg.planner.name().into(),
        safety: Some(setup.safety.mode.name().into()),
        replan_period_s: cfg.replan_period_s,
        decision_seed: Streams::new(cfg.seed).decision().value(),
        robots: setup.robots.len(),
        answers: true,
        calibration: (!cfg.earlier.is_empty()).then(|| (*cfg.earlier).clone()),
    }
}

/// The loop; `meddle` is called before every step (the tests inject faults through it);
/// `log` collects the percept log's steps.
pub(crate) fn run_loop(
    setup: &Setup,
    cfg: &EpisodeConfig,
    recorder: &mut dyn Recorder,
    mut log: Option<&mut Vec<LogStep>>,
    policy: Option<&mut dyn Policy>,
    meddle: &mut dyn FnMut(&mut Truth, &mut Decider),
) -> Result<EpisodeResult, CosimError> {
    let mut plant = Plant::new(setup, cfg)?;
    let mut decider = Decider::new(
        setup,
        cfg.planner,
        cfg.replan_period_s,
        Streams::new(cfg.seed).decision(),
        &cfg.earlier,
    );
    if let Some(p) = policy {
        decider = decider.with_policy(p);
    }
    recorder.start(setup, plant.truth.world());
    for _ in 0..plant.max_steps(cfg) {
        if plant.ended() || decider.stopped() {
            break;
        }
        meddle(&mut plant.truth, &mut decider);
        let (percepts, events) = plant.sense(decider.objects_seen(), recorder);
        match log.as_deref_mut() {
            Some(steps) => {
                let mut io = Recording {
                    inner: &mut plant,
                    setup,
                    answers: Vec::new(),
                };
                decider.step(&percepts, &events, &mut io, recorder);
                steps.push(step_line(setup, &percepts, &events, io.answers));
            }
            None => decider.step(&percepts, &events, &mut plant, recorder),
        }
        recorder.step(plant.truth.world());
        // The worker chooses after the plan is made, so that at the start it has one.
        plant.show(decider.view());
    }
    let result = plant.finish(decider);
    recorder.end(&result);
    Ok(result)
}

#[cfg(test)]
mod tests {
    //! The loop's honesty: the belief cannot read the truth, a failure is not a success, and a
    //! misrecognition has consequences.

    use super::*;
    use crate::plan::PlanEvent;
    use crate::plan::Planner;
    use crate::result::Dispatched;
    use crate::testing::Plans;
    use tandem_human::worker::WorkerProfile;

    fn setup() -> Setup {
        crate::setup::scene("desktop_assembly.toml")
    }

    fn decisions(
        setup: &Setup,
        cfg: &EpisodeConfig,
        meddle: &mut dyn FnMut(&mut Truth, &mut Decider),
    ) -> (EpisodeResult, Vec<PlanEvent>) {
        crate::testing::episode_and_plans(setup, cfg, None, meddle)
    }

    /// Every action of the desktop task done exactly once, every object resting in its area.
    fn each_action_done_once(r: &EpisodeResult) {
        let mut names: Vec<&str> = r.actions.iter().map(|a| a.name.as_str()).collect();
        names.sort();
        assert_eq!(
            names,
            ["fan", "hood", "label", "memory", "tape"],
            "each once"
        );
        assert!(r.placed.iter().all(|p| p.1), "{:?}", r.placed);
    }

    /// The speeds SSM assumes are bounds the simulated workers respect: at every step of
    /// episodes of every preset worker, no part of the hand or arm moves faster than v_h
    /// (ISO 13855's 2.0 m/s) and no part of the trunk or head faster than the trunk's.
    #[test]
    fn the_simulated_workers_respect_the_speeds_safety_assumes() {
        use tandem_sim::body::Keypoints;
        let setup = setup();
        let s = &setup.safety;
        for worker in WorkerProfile::PRESETS {
            for seed in 0..3 {
                let cfg = EpisodeConfig::new(
                    WorkerProfile::named(worker).unwrap(),
                    Planner::Robust,
                    seed,
                );
                let mut before: Option<Keypoints> = None;
                let (mut limb, mut trunk) = (0.0f64, 0.0f64);
                let mut steps = 0;
                decisions(&setup, &cfg, &mut |t, _| {
                    let now = t.body();
                    if let Some(b) = before {
                        let v = |a: tandem_sim::world::Vector3, b: tandem_sim::world::Vector3| {
                            ((a - b).length() * 240.0) as f64
                        };
                        limb = limb
                            .max(v(now.hand, b.hand))
                            .max(v(now.elbow, b.elbow))
                            .max(v(now.shoulder, b.shoulder));
                        trunk = trunk
                            .max(v(now.neck, b.neck))
                            .max(v(now.head, b.head))
                            .max(v(now.pelvis, b.pelvis));
                        steps += 1;
                    }
                    before = Some(now);
                });
                assert!(steps > 1000);
                assert!(
                    limb <= s.human_speed_mps,
                    "{worker} {seed}: limb {limb} m/s"
                );
                assert!(
                    trunk <= s.trunk_speed_mps + 1e-3,
                    "{worker} {seed}: trunk {trunk}"
                );
                // Not vacuous: the hands come near the bound, and the trunk leans.
                if worker == "efficient" {
                    assert!(limb > 1.5, "{limb}");
                }
            }
        }
    }

    /// The run's robot starts, its plans and its percept log.
    fn logged(
        setup: &Setup,
        cfg: &EpisodeConfig,
        meddle: &mut dyn FnMut(&mut Truth, &mut Decider),
    ) -> (Vec<Dispatched>, Vec<PlanEvent>, Vec<LogStep>) {
        let mut steps = Vec::new();
        let mut plans = Plans(Vec::new());
        let r = run_loop(setup, cfg, &mut plans, Some(&mut steps), None, meddle).unwrap();
        (r.dispatched, plans.0, steps)
    }

    /// Two truths whose percepts agree up to a time give the same decisions up to that time:
    /// in one of them the tape is three times as heavy once it rests (no sensor sees it before
    /// someone lifts it or a body touching it moves; nobody comes near the tape before the cut) and the hand 5 mm off from a cut on (the cut between the first and
    /// second plans). The logs are the same line for line before the cut and differ after; so do
    /// the plans — and a replay of the first log cut there makes the same robot starts.
    #[test]
    fn percepts_that_agree_up_to_a_time_give_the_same_decisions_up_to_it() {
        let setup = setup().without_forecast();
        for (worker, seed) in [(WorkerProfile::lazy(), 2), (WorkerProfile::lazy(), 1)] {
            let cfg = EpisodeConfig::new(worker, Planner::Robust, seed);
            let (plain, plain_plans, a) = logged(&setup, &cfg, &mut |_, _| {});
            assert!(plain_plans.len() >= 2, "{}", plain_plans.len());
            let cut = 0.5 * (plain_plans[0].t + plain_plans[1].t);
            // The other truth: the tape three times as heavy once it rests (nobody touches it
            // before the cut), and the hand 5 mm off from the cut on.
            let tape = setup.scene.object_index("tape").unwrap();
            let mut heavier_at = None;
            let (moved, moved_plans, b) = logged(&setup, &cfg, &mut |t, _| {
                if heavier_at.is_none() && t.scale_mass_if_asleep(tape, 3.0) {
                    heavier_at = Some(t.time());
                }
                t.shift_hand(if t.time() >= cut { 0.005 } else { 0.0 });
            });
            assert!(heavier_at.is_some_and(|h| h < cut - 1.0), "{heavier_at:?}");
            let before = |s: &[LogStep]| s.iter().take_while(|x| x.t < cut).count();
            assert!(before(&a) > 240);
            assert_eq!(
                a[..before(&a)],
                b[..before(&b)],
                "the percepts agree before the cut"
            );
            assert_ne!(a[before(&a)..], b[before(&b)..], "and differ after it");
            let early =
                |d: &[Dispatched]| d.iter().filter(|d| d.t < cut).cloned().collect::<Vec<_>>();
            let early_plans =
                |p: &[PlanEvent]| p.iter().filter(|e| e.t < cut).cloned().collect::<Vec<_>>();
            assert!(!early(&plain).is_empty(), "a robot start before the cut");
            assert_eq!(early(&plain), early(&moved));
            assert_eq!(early_plans(&plain_plans).len(), 1);
            assert_eq!(early_plans(&plain_plans), early_plans(&moved_plans));
            assert_ne!(plain_plans, moved_plans, "the plans differ after it");
            // The decision side alone, on the first log cut at the same time.
            let log = crate::replay::PerceptLog {
                header: log_header(&setup, &cfg),
                steps: a[..before(&a)].to_vec(),
            };
            let text = log.to_json_lines();
            let replayed = crate::replay::replay(&setup, text.as_bytes()).unwrap();
            assert_eq!(replayed.dispatched, early(&plain));
        }
    }

    /// Two UR5s at one desk: with their paths checked against each other they keep more than
    /// the checked clearance apart; started unchecked, they come closer than it (into each
    /// other, on some seeds), so the check is what keeps them apart.
    #[test]
    fn two_arms_keep_apart_because_their_paths_are_checked() {
        let setup = crate::setup::scene("desktop_two_arms.toml").without_forecast();
        let closest = |unchecked: bool, seed: u64| {
            let cfg = EpisodeConfig::new(WorkerProfile::lazy(), Planner::Robust, seed);
            let (r, _) = decisions(&setup, &cfg, &mut |t, _| t.unchecked_paths = unchecked);
            assert!(r.completed, "{r:?}");
            let waits = r.safety.arm_path_waits;
            (r.safety.min_arm_separation_m.unwrap(), waits)
        };
        let mut unchecked_min = f64::INFINITY;
        for seed in 0..4 {
            let (checked, waits) = closest(false, seed);
            assert!(checked > 0.02, "seed {seed}: {checked} m");
            assert!(waits > 0, "seed {seed}: the check held nothing back");
            let (free, no_waits) = closest(true, seed);
            assert_eq!(no_waits, 0);
            eprintln!("seed {seed}: checked {checked:.3} m, unchecked {free:.3} m");
            unchecked_min = unchecked_min.min(free);
        }
        assert!(
            unchecked_min < 0.02,
            "unchecked, the arms still kept {unchecked_min} m apart"
        );
    }

    /// The robot's verdict is its sensors', not the world's: with the camera seeing the fan
    /// 30 cm off once the robot carries it, the robot reports it missed though it lies in its
    /// area — and the truth books it placed; with its vacuum sensor stuck at 0, it stops at the
    /// grasp with no seal though the cup sealed.
    #[test]
    fn the_robots_verdict_comes_from_its_camera_not_from_the_world() {
        struct Lines(Vec<String>);
        impl Recorder for Lines {
            fn log(&mut self, _t: f64, text: &str) {
                self.0.push(text.to_string());
            }
        }
        let setup = setup().without_forecast();
        let cfg = EpisodeConfig::new(WorkerProfile::efficient(), Planner::Robust, 0);
        // Biases the camera on `object` from the moment the cup holds it.
        let run = |bias: Option<usize>| {
            let mut lines = Lines(Vec::new());
            let r = run_loop(&setup, &cfg, &mut lines, None, None, &mut |t, _| {
                if let Some(o) = bias.filter(|o| t.world().held_by_robot[0] == Some(*o)) {
                    t.bias_camera(o, [0.3, 0.0, 0.0]);
                }
            })
            .unwrap();
            (r, lines.0)
        };
        let (plain, plain_lines) = run(None);
        // The first part the robot placed (the planner chooses which).
        let placed = plain_lines
            .iter()
            .find_map(|l| l.strip_prefix("robot placed "))
            .expect("the robot places a part")
            .to_string();
        let action = setup.tree.find(&placed).unwrap();
        let (biased, lines) = run(Some(setup.layout.object[action.0]));
        // A vacuum sensor stuck at 0: the cup seals (the truth), the robot never learns it, and
        // stops at the grasp with no seal.
        let mut stuck = Lines(Vec::new());
        run_loop(&setup, &cfg, &mut stuck, None, None, &mut |t, _| {
            t.break_vacuum_sensor(0.0)
        })
        .unwrap();
        let verdict = stuck.0.iter().find(|l| l.starts_with("robot "));
        assert!(
            verdict.is_some_and(|v| v.ends_with(": no_seal")),
            "{:?}",
            stuck.0
        );
        let by_robot = |r: &EpisodeResult| {
            r.actions
                .iter()
                .any(|a| a.name == placed && matches!(a.agent, tandem_task::Agent::Robot(_)))
        };
        assert!(by_robot(&plain), "{plain:?}");
        assert!(
            lines
                .iter()
                .any(|l| *l == format!("robot {placed}: missed")),
            "{lines:?}"
        );
        assert!(
            by_robot(&biased),
            "the truth books the robot's placement: {biased:?}"
        );
    }

    /// On every desk worker and planner, the decision side alone on an episode's percept log
    /// makes every plan of the episode again (the plans hold the planner's floats: durations,
    /// σ, makespan) and every robot start.
    #[test]
    fn replay_makes_every_plan_of_every_desk_cell_again() {
        let setup = setup();
        for worker in WorkerProfile::PRESETS {
            for planner in Planner::ALL {
                let profile = WorkerProfile::named(worker).unwrap();
                let cfg = EpisodeConfig::new(profile, planner, 1);
                let mut plans = Plans(Vec::new());
                let (r, log) = run_logged(&setup, &cfg, &mut plans).unwrap();
                let text = log.to_json_lines();
                let mut again = Plans(Vec::new());
                let replayed =
                    crate::replay::replay_recorded(&setup, text.as_bytes(), &mut again).unwrap();
                assert!(!plans.0.is_empty());
                assert_eq!(plans.0, again.0, "{worker} {planner}");
                assert_eq!(r.dispatched, replayed.dispatched, "{worker} {planner}");
            }
        }
    }

    /// A log of an episode after earlier cycles carries their scores in its header, and the
    /// replay starts its calibration from them: the same plans, down to the intervals.
    #[test]
    fn replay_starts_from_the_earlier_cycles_the_run_started_from() {
        let setup = setup();
        let cfg = EpisodeConfig::new(WorkerProfile::slacking(), Planner::Robust, 4);
        let earlier = warm_up(&setup, &cfg, 3).unwrap();
        assert!(!earlier.is_empty());
        let mut plans = Plans(Vec::new());
        let (r, log) = run_logged(&setup, &cfg.clone().after(earlier.clone()), &mut plans).unwrap();
        assert_eq!(log.header.calibration.as_ref(), Some(&*earlier));
        let text = log.to_json_lines();
        let mut again = Plans(Vec::new());
        let replayed = crate::replay::replay_recorded(&setup, text.as_bytes(), &mut again).unwrap();
        assert_eq!(plans.0, again.0);
        assert_eq!(r.dispatched, replayed.dispatched);
        // Without them the same percepts give other plans: the header is what made them.
        let cold: String = text
            .lines()
            .enumerate()
            .map(|(i, l)| match i {
                0 => {
                    let mut h: LogHeader = serde_json::from_str(l).unwrap();
                    h.calibration = None;
                    serde_json::to_string(&h).unwrap() + "\n"
                }
                _ => format!("{l}\n"),
            })
            .collect();
        // (It diverges from the log's answers at its first different start, after the plans
        // before it.)
        let mut cold_plans = Plans(Vec::new());
        let _diverged = crate::replay::replay_recorded(&setup, cold.as_bytes(), &mut cold_plans);
        assert!(!cold_plans.0.is_empty());
        assert_ne!(plans.0[0], cold_plans.0[0]);
    }

    /// A part that falls off the table ends the episode once nothing else can be done, and
    /// the result says why each action is not done (it does not run out the clock).
    #[test]
    fn an_episode_that_cannot_go_on_ends_and_says_why() {
        use crate::result::Stall;
        let setup = setup();
        let cfg = EpisodeConfig::new(WorkerProfile::efficient(), Planner::Robust, 1);
        let hood = setup.scene.object_index("hood").unwrap();
        let (r, _) = decisions(&setup, &cfg, &mut |t, _| {
            if t.time() == 0.0 {
                t.drop_off_the_table(hood);
            }
        });
        assert!(!r.completed);
        assert!(r.completion_s < 60.0, "ended at {}", r.completion_s);
        let why: Vec<(&str, Stall)> = r
            .unfinished
            .iter()
            .map(|u| (u.action.as_str(), u.why))
            .collect();
        assert_eq!(why, [("hood", Stall::PartLost)], "{:?}", r.unfinished);
        // Everything else got done.
        assert_eq!(r.actions.len(), 4, "{:?}", r.actions);
    }

    #[test]
    fn a_dropped_object_is_not_done_and_is_redone() {
        let setup = setup().without_forecast();
        let cfg = EpisodeConfig::new(WorkerProfile::efficient(), Planner::Robust, 2);
        let mut dropped = false;
        let (r, _) = decisions(&setup, &cfg, &mut |t, _| {
            // The first moment after 1.5 s that it holds its part.
            if !dropped && t.time() > 1.5 {
                dropped = t.drop_robot_grasp();
            }
        });
        assert!(dropped, "the robot carried something after 1.5 s");
        assert!(r.completed, "{r:?}");
        assert!(r.failures.failed_actions >= 1, "{:?}", r.failures);
        each_action_done_once(&r);
    }

    #[test]
    fn a_misrecognition_has_consequences_and_nothing_is_lost() {
        let setup = setup();
        let cfg = EpisodeConfig::new(WorkerProfile::lazy(), Planner::Robust, 1);
        let (right, _) = decisions(&setup, &cfg, &mut |_, _| {});
        let mut once = true;
        let (wrong, _) = decisions(&setup, &cfg, &mut |_, b| {
            if std::mem::take(&mut once) {
                b.belief.mislabel_next = true;
            }
        });
        assert_ne!(right, wrong, "a wrong name changes the episode");

        assert!(
            wrong.recognized_correctly < wrong.recognized,
            "the tally sees it: {} of {}",
            wrong.recognized_correctly,
            wrong.recognized
        );
        assert!(
            wrong.failures.revisions + wrong.failures.conflicts >= 1,
            "the belief corrects itself or the robot runs into the human: {:?}",
            wrong.failures
        );
        assert!(wrong.completed);
        each_action_done_once(&wrong);
    }

    /// The worker sees the first plan before it starts: it never goes first for the action
    /// that plan sends the robot to. (Choosing before any plan, the efficient worker took the
    /// fan on seed 0, and the first plan sent the robot for it too.)
    #[test]
    fn the_worker_starts_from_the_first_plan() {
        let setup = setup().without_forecast();
        for seed in 0..6 {
            let cfg = EpisodeConfig::new(WorkerProfile::efficient(), Planner::Robust, seed);
            let (r, plans) = decisions(&setup, &cfg, &mut |_, _| {});
            let robot_first = &plans[0].robot_starts[0].action;
            let human_first = r
                .actions
                .iter()
                .filter(|a| a.agent == tandem_task::Agent::Human)
                .min_by(|a, b| a.start_s.total_cmp(&b.start_s))
                .map(|a| a.name.clone());
            assert_ne!(human_first.as_ref(), Some(robot_first), "seed {seed}");
            assert_eq!(r.failures.conflicts, 0, "seed {seed}: {:?}", r.failures);
        }
    }

    #[test]
    fn a_robot_sent_for_what_the_human_took_stops_and_nothing_is_done_twice() {
        let setup = setup().without_forecast();
        let cfg = EpisodeConfig::new(WorkerProfile::efficient(), Planner::Robust, 0);
        // The worker goes at once, before any plan, for the action the first plan gives the
        // robot: that plan has seen nothing yet, so it sends the robot there too.
        let (_, plain) = decisions(&setup, &cfg, &mut |_, _| {});
        let target = plain[0].robot_starts[0].action.clone();
        let id = setup.tree.find(&target).unwrap();
        let mut first = true;
        let (r, plans) = decisions(&setup, &cfg, &mut |t, _| {
            if std::mem::take(&mut first) {
                t.force_choice = Some(id);
                t.worker_chooses(&crate::plan::PlanView::default());
            }
        });
        assert_eq!(plans[0].robot_starts[0].action, target);
        // Stopped once, it is not sent back while the hand has the part (it was sent again
        // and again, 7 times on this seed), and the camera's naming of the part sticks (the
        // recogniser renamed it 17 times).
        assert_eq!(r.failures.conflicts, 1, "{:?}", r.failures);
        assert!(r.failures.revisions <= 1, "{:?}", r.failures);
        assert!(r.completed, "{r:?}");
        let l = r.actions.iter().find(|a| a.name == target).unwrap();
        assert_eq!(l.agent, tandem_task::Agent::Human, "{r:?}");
        each_action_done_once(&r);
    }
}
