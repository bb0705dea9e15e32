//! Whole episodes of the closed loop on the desktop scene.

use std::path::Path;

use tandem_cosim::{run_episode, warm_up, Agent, EpisodeConfig, EpisodeResult, Planner, Setup};
use tandem_human::worker::{IdleSpec, WorkerProfile};

fn setup() -> Setup {
    Setup::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes/desktop_assembly.toml"))
        .unwrap()
}

#[test]
fn an_episode_of_each_worker_completes_with_every_action_done() {
    let setup = setup();
    let mut robot_worked = Vec::new();
    for worker in WorkerProfile::PRESETS {
        for planner in Planner::ALL {
            let r = run_episode(
                &setup,
                &EpisodeConfig::new(WorkerProfile::named(worker).unwrap(), planner, 3),
            )
            .unwrap();
            assert!(r.completed, "{worker} {planner:?}: {r:?}");
            assert!(
                r.placed.iter().all(|p| p.1),
                "{worker} {planner:?}: every object in its area: {:?}",
                r.placed
            );
            let mut names: Vec<&str> = r.actions.iter().map(|a| a.name.as_str()).collect();
            names.sort();
            assert_eq!(
                names,
                ["fan", "hood", "label", "memory", "tape"],
                "{worker} {planner:?}"
            );
            // Only the human closes the hood, and it comes after the motherboard.
            let hood = r.actions.iter().find(|a| a.name == "hood").unwrap();
            assert_eq!(hood.agent, Agent::Human);
            for part in ["fan", "memory", "tape"] {
                let p = r.actions.iter().find(|a| a.name == part).unwrap();
                assert!(
                    p.end_s <= hood.start_s + 1e-9,
                    "{worker}: {part} ends {} after the hood starts {}",
                    p.end_s,
                    hood.start_s
                );
            }
            if planner == Planner::Human {
                // Every action here is one the person can do: the person does them all.
                assert!(r.actions.iter().all(|a| a.agent == Agent::Human), "{r:?}");
            }
            if r.actions.iter().any(|a| a.agent == Agent::Robot(0)) {
                robot_worked.push((worker, planner));
            }
            // The clearance is measured (zero when the hand and the arm touched).
            assert!(
                r.replans > 0
                    && r.safety.min_separation_m >= 0.0
                    && r.safety.min_separation_m < 1.0,
                "{r:?}"
            );
            assert_eq!(
                r.completion_s,
                r.actions.iter().map(|a| a.end_s).fold(0.0, f64::max)
            );
        }
    }
    // The robot works where it gains: beside the slow worker, for the planners that see the
    // worker is slow (the baseline takes everyone for the nominal person, whom the forecast
    // leaves to work alone at this desk); never for the human alone.
    for planner in [Planner::Robust, Planner::Adaptive] {
        assert!(
            robot_worked.contains(&("lazy", planner)),
            "{planner}: {robot_worked:?}"
        );
    }
    assert!(robot_worked.iter().all(|(_, p)| *p != Planner::Human));
}

#[test]
fn the_same_seed_gives_the_same_episode() {
    let setup = setup();
    let cfg = EpisodeConfig::new(WorkerProfile::slacking(), Planner::Robust, 11);
    let (mut a, mut b) = (
        run_episode(&setup, &cfg).unwrap(),
        run_episode(&setup, &cfg).unwrap(),
    );
    // Everything but the planner's wall time is simulated, hence identical.
    a.planner_time_s = 0.0;
    b.planner_time_s = 0.0;
    a.plan_times_s.clear();
    b.plan_times_s.clear();
    assert_eq!(a, b);
}

#[test]
fn a_worker_who_stops_for_good_ends_as_an_incomplete_episode() {
    let setup = setup();
    let quitter = WorkerProfile {
        idle: Some(IdleSpec {
            action: [1, 1],
            duration_s: [1e6, 1e6],
        }),
        ..WorkerProfile::efficient()
    };
    let cfg = EpisodeConfig {
        time_limit_s: 25.0,
        ..EpisodeConfig::new(quitter, Planner::Robust, 2)
    };
    let r = run_episode(&setup, &cfg).unwrap();
    assert!(!r.completed, "{r:?}");
    assert!(
        (r.completion_s - 25.0).abs() < 0.01,
        "ends at the time limit: {}",
        r.completion_s
    );
    assert!(
        !r.actions.iter().any(|a| a.name == "hood"),
        "the hood waits for the human forever"
    );
}

#[test]
fn every_object_ends_in_its_area_and_recognition_mostly_names_the_right_action() {
    let setup = setup();
    for worker in ["efficient", "lazy"] {
        let r = run_episode(
            &setup,
            &EpisodeConfig::new(WorkerProfile::named(worker).unwrap(), Planner::Robust, 5),
        )
        .unwrap();
        assert!(r.completed);
        for (name, inside) in &r.placed {
            assert!(
                inside,
                "{worker}: {name} is not in its area at the end: {r:?}"
            );
        }
        assert!(
            r.recognized >= 3 && r.recognized_correctly as f64 >= 0.6 * r.recognized as f64,
            "{r:?}"
        );
    }
}

#[test]
fn robust_beats_baseline_for_a_lazy_worker_on_a_fixed_seed_set() {
    // The paper's result, in the paper's cell: no safety layer slowing the robot (the planner
    // does not yet know what safety costs, so under PFL the advantage shrinks; see the
    // README). Over 100 seeds the robust planner is faster for the lazy worker; on this fixed
    // set of ten seeds too. A change that lost it would show here.
    let setup = with_safety(tandem_cosim::SafetyMode::Off);
    let mean = |planner| {
        let total: f64 = (0..10)
            .map(|seed| {
                run_episode(
                    &setup,
                    &EpisodeConfig::new(WorkerProfile::lazy(), planner, seed),
                )
                .unwrap()
                .completion_s
            })
            .sum();
        total / 10.0
    };
    let (robust, baseline) = (mean(Planner::Robust), mean(Planner::Baseline));
    let adaptive = mean(Planner::Adaptive);
    eprintln!(
        "lazy worker, seeds 0-9: robust {robust:.3} s, baseline {baseline:.3} s, adaptive {adaptive:.3} s"
    );
    assert!(robust < baseline, "robust {robust} vs baseline {baseline}");
    // The adapted means alone already beat the nominal ones.
    assert!(
        adaptive < baseline,
        "adaptive {adaptive} vs baseline {baseline}"
    );
}

#[test]
fn the_nominal_model_fitted_to_the_demonstrations_is_what_the_baseline_plans_with() {
    use tandem_cosim::{run_recorded, PlanEvent, Recorder};
    struct FirstPlan(Option<PlanEvent>);
    impl Recorder for FirstPlan {
        fn plan(&mut self, e: &PlanEvent) {
            self.0.get_or_insert_with(|| e.clone());
        }
    }
    let setup = setup();
    let cfg = EpisodeConfig::new(WorkerProfile::efficient(), Planner::Baseline, 0);
    let first = |s: &Setup| {
        let mut rec = FirstPlan(None);
        run_recorded(s, &cfg, &mut rec).unwrap();
        rec.0.expect("a plan at the start")
    };
    // The same scene with demonstrations of a person twice as slow.
    let mut slow = setup.clone();
    let timing = &mut slow.nominal.timing;
    for a in timing
        .axes
        .iter_mut()
        .chain(timing.further.iter_mut().flatten())
    {
        a.mu += 2f64.ln();
        a.t0 *= 2.0;
    }
    slow.nominal.dwell_s *= 2.0;
    let (fast_plan, slow_plan) = (first(&setup), first(&slow));
    let human = |e: &PlanEvent| -> Vec<(String, f64)> {
        e.assignment
            .iter()
            .zip(&e.planned)
            .filter(|((_, _, who), _)| *who == Agent::Human)
            .map(|((name, _, _), p)| (name.clone(), p.0))
            .collect()
    };
    let slow_human = human(&slow_plan);
    // The baseline's person sets a part down in the belief's prior, whatever their strokes.
    let strokes = |d: f64| d - tandem_cosim::RELEASE_PRIOR_S;
    let common: Vec<f64> = human(&fast_plan)
        .iter()
        .filter_map(|(a, d)| {
            Some(strokes(slow_human.iter().find(|(b, _)| b == a)?.1) / strokes(*d))
        })
        .collect();
    assert!(!common.is_empty(), "{fast_plan:?} {slow_plan:?}");
    for ratio in common {
        // Twice as slow strokes and dwell: every stroke-and-dwell duration doubles.
        assert!(
            (ratio - 2.0).abs() < 1e-6,
            "the durations follow the model: {ratio}"
        );
    }
}

#[test]
fn the_belief_predicts_an_efficient_workers_remaining_time_closely() {
    let setup = setup();
    let r = run_episode(
        &setup,
        &EpisodeConfig::new(WorkerProfile::efficient(), Planner::Robust, 2),
    )
    .unwrap();
    assert!(r.predictions.len() > 10, "{}", r.predictions.len());
    let error = r
        .predictions
        .iter()
        .map(|p| (p.predicted_s - p.true_s).abs())
        .sum::<f64>()
        / r.predictions.len() as f64;
    // Measured 0.12 s over 100 seeds; a belief whose phase clocks or goals were off would be
    // out by the length of a stroke.
    assert!(error < 0.3, "mean |error| {error} s");
    assert!(r.predictions.iter().all(|p| p.recognised_correctly));
}

/// The desktop scene with another safety mode.
fn with_safety(mode: tandem_cosim::SafetyMode) -> Setup {
    let mut s = setup();
    s.set_safety_mode(mode).unwrap();
    s
}

/// Under SSM the UR5 cannot start beside the seated person (its home pose is 0.27 m from the
/// resting forearm, inside S_p and the look-ahead). A planner blind to that sends it anyway: it
/// is held at override 0 until it gives up (10 s) and the person does the action, SSM's promise
/// kept throughout. The forecast sees it coming: the robot is sent nowhere, and the cell runs
/// as fast as the person alone.
#[test]
fn under_ssm_the_planner_foresees_that_the_arm_cannot_work_beside_the_person() {
    use tandem_cosim::SafetyMode;
    let ssm = with_safety(SafetyMode::Ssm);
    let blind = ssm.clone().without_forecast();
    let cfg = |planner, seed| {
        let mut c = EpisodeConfig::new(WorkerProfile::lazy(), planner, seed);
        c.time_limit_s = 60.0;
        c
    };
    for seed in 0..3 {
        let sent = run_episode(&blind, &cfg(Planner::Adaptive, seed)).unwrap();
        let s = &sent.safety;
        assert_eq!(s.contacts_while_moving(), 0, "seed {seed}: {s:?}");
        // S ≥ S_p held at every step the arm moved.
        assert_eq!(s.below_protective_s, 0.0, "seed {seed}: {s:?}");
        assert!(
            s.slowdown_s > 5.0 && s.separation_stops >= 1 && sent.failures.failed_actions >= 1,
            "seed {seed}: the blind planner's robot was held and gave up: {s:?}"
        );
        let foreseen = run_episode(&ssm, &cfg(Planner::Adaptive, seed)).unwrap();
        let alone = run_episode(&ssm, &cfg(Planner::Human, seed)).unwrap();
        assert!(
            foreseen.dispatched.is_empty(),
            "seed {seed}: {:?}",
            foreseen.dispatched
        );
        assert_eq!(foreseen.failures.failed_actions, 0);
        assert!(
            (foreseen.completion_s - alone.completion_s).abs() < 0.2
                && foreseen.completion_s + 3.0 < sent.completion_s,
            "seed {seed}: foreseen {} s, alone {} s, blind {} s",
            foreseen.completion_s,
            alone.completion_s,
            sent.completion_s
        );
    }
}

#[test]
fn the_robots_estimates_learn_from_its_executions() {
    // The adaptive planner takes the robot's duration as planned × the mean ratio executed /
    // planned (prior 1, worth two actions): the second action's estimate carries the first's.
    // (Without the safety forecast, whose factor multiplies both: see the next test's note.)
    let cfg = EpisodeConfig::new(WorkerProfile::lazy(), Planner::Adaptive, 0);
    let r = run_episode(&setup().without_forecast(), &cfg).unwrap();
    let robot: Vec<_> = r
        .actions
        .iter()
        .filter(|a| a.agent != Agent::Human)
        .collect();
    assert!(robot.len() >= 2, "{r:?}");
    let ratio = |a: &tandem_cosim::ActionRecord| (a.end_s - a.start_s) / a.planned_s.unwrap();
    let learned = (2.0 + ratio(robot[0])) / 3.0;
    let used = robot[1].estimated_s.unwrap() / robot[1].planned_s.unwrap();
    eprintln!(
        "first ratio {:.4}, learned {learned:.4}, used {used:.4}",
        ratio(robot[0])
    );
    assert!(
        (used - learned).abs() < 2e-3,
        "used {used}, learned {learned}"
    );
    assert!(
        (used - 1.0).abs() > 5e-3,
        "the correction did something: {used}"
    );
}

#[test]
fn a_part_dropped_by_too_fast_a_robot_is_redone() {
    // The memory, the tape and the label made as heavy as the fan (0.15 kg), whichever of them
    // the plan gives the robot: the 4.7 N cup holds them at the scene's speed, but at 4× the
    // robot's acceleration asks more than the cup holds. The part falls, the action is a
    // failure, and it is done again. (No safety layer: PFL slows the arm near the person, and
    // so shakes fewer parts off.)
    let failures = |scale: f64| {
        let mut s = with_safety(tandem_cosim::SafetyMode::Off);
        for part in 1..=3 {
            s.scene.spec.objects[part].mass = 0.15;
        }
        s.scene.spec.robots[0].speed_scale = scale;
        let mut failed = 0;
        for seed in 0..3 {
            let cfg = EpisodeConfig::new(WorkerProfile::lazy(), Planner::Robust, seed);
            let r = run_episode(&s, &cfg).unwrap();
            assert!(r.completed, "{scale}x seed {seed}: {r:?}");
            assert!(r.placed.iter().all(|p| p.1), "{:?}", r.placed);
            let mut names: Vec<&str> = r.actions.iter().map(|a| a.name.as_str()).collect();
            names.sort();
            assert_eq!(names, ["fan", "hood", "label", "memory", "tape"]);
            failed += r.failures.failed_actions;
        }
        failed
    };
    assert_eq!(failures(1.0), 0);
    assert!(failures(4.0) >= 1, "no part fell at 4x");
}

#[test]
fn the_robust_planner_takes_the_robots_durations_at_the_top_of_their_calibrated_interval() {
    // With no safety forecast the person's pace cannot move the robot's duration (no spread),
    // so its interval is the calibrated margin alone: before the robot has executed anything,
    // the prior's 3 × 0.1 s; then what its own record says. The adaptive planner trusts the mean.
    let setup = setup().without_forecast();
    let robot_actions = |planner| {
        let r = run_episode(
            &setup,
            &EpisodeConfig::new(WorkerProfile::lazy(), planner, 0),
        )
        .unwrap();
        let mut robot: Vec<_> = r
            .actions
            .into_iter()
            .filter(|a| a.agent != Agent::Human)
            .collect();
        robot.sort_by(|a, b| a.start_s.total_cmp(&b.start_s));
        robot
    };
    let robust = robot_actions(Planner::Robust);
    assert!(robust.len() >= 2, "{robust:?}");
    let (first, second) = (&robust[0], &robust[1]);
    let half = |a: &tandem_cosim::ActionRecord| a.half_width_s.unwrap();
    let mean = |a: &tandem_cosim::ActionRecord| a.estimated_s.unwrap() - half(a);
    assert!((half(first) - 0.3).abs() < 1e-9, "{first:?}");
    assert!(
        (mean(first) - first.planned_s.unwrap()).abs() < 1e-9,
        "{first:?}"
    );
    // One score so far, so the margin is that error: the second interval is as wide as the
    // first action was off (its duration as the robot measured it, to a physics step).
    let first_error = (first.end_s - first.start_s - mean(first)).abs();
    assert!(
        (half(second) - first_error).abs() < 0.01,
        "{second:?} after {first:?}"
    );
    let adaptive = robot_actions(Planner::Adaptive);
    let a = &adaptive[0];
    assert_eq!(a.half_width_s, Some(0.0));
    assert!(
        (a.estimated_s.unwrap() - a.planned_s.unwrap()).abs() < 1e-9,
        "{a:?}"
    );
}

/// PFL's promise, at every contact of a small seeded sweep of the desk: the workers that bring
/// the hand nearest the arm, and a planner blind to the safety layer, which sends the arm beside
/// them whatever it will cost (the forecasting planners now mostly keep it away; `compare
/// --seeds 100` is the full version, see the README). Contacts happen and none the robot causes
/// goes over its region's limit; each one stops the arm.
#[test]
fn power_and_force_limiting_keeps_every_contact_under_its_regions_limit() {
    let setup = with_safety(tandem_cosim::SafetyMode::Pfl).without_forecast();
    let (mut contacts, mut stops) = (0, 0);
    for (name, worker) in [
        ("lazy", WorkerProfile::lazy()),
        ("slacking", WorkerProfile::slacking()),
    ] {
        for seed in 0..4 {
            let cfg = EpisodeConfig::new(worker.clone(), Planner::Adaptive, seed);
            let r = run_episode(&setup, &cfg).unwrap();
            let s = &r.safety;
            assert_eq!(s.exceedances(), 0, "{name} seed {seed}: {s:?}");
            for region in &s.regions {
                assert!(region.max_force_n <= region.limit_n, "{region:?}");
            }
            contacts += s.contacts_while_moving();
            stops += s.contact_stops;
        }
    }
    assert!(
        contacts > 0,
        "no contact at all: the promise was not tested"
    );
    assert!(stops > 0, "contacts stop the arm");
}

/// Under PFL the forecast predicts what working beside the person costs the robot: beside the
/// efficient worker the label's carry passes near the person's reaches and is slowed to about
/// twice its planned motion, and the planner's estimate (the forecast, before anything has been
/// learned) is within 10 % of what it took. Beside the lazy worker the robot gains.
#[test]
fn under_pfl_the_forecast_predicts_the_slowing_and_the_robot_gains() {
    let setup = setup();
    let run = |s: &Setup, worker: WorkerProfile, planner, seed| {
        run_episode(s, &EpisodeConfig::new(worker, planner, seed)).unwrap()
    };
    let mut checked = 0;
    for seed in 0..4 {
        let r = run(&setup, WorkerProfile::efficient(), Planner::Adaptive, seed);
        // The robot's first action: nothing learned yet, the forecast alone.
        let first = r
            .actions
            .iter()
            .filter(|a| a.agent != Agent::Human)
            .min_by(|a, b| a.start_s.total_cmp(&b.start_s));
        if let Some(a) = first {
            let took = a.end_s - a.start_s;
            let (estimated, planned) = (a.estimated_s.unwrap(), a.planned_s.unwrap());
            assert!(
                planned < 0.6 * took && (estimated - took).abs() <= 0.1 * took,
                "seed {seed}, {}: planned {planned} s, estimated {estimated} s, took {took} s",
                a.name
            );
            checked += 1;
        }
    }
    assert!(checked >= 2, "the robot worked in {checked} of 4 episodes");
    let completion = |s: &Setup, worker: WorkerProfile, planner, seed| {
        run(s, worker, planner, seed).completion_s
    };
    let mean = |planner| {
        (0..4)
            .map(|seed| completion(&setup, WorkerProfile::lazy(), planner, seed))
            .sum::<f64>()
            / 4.0
    };
    let (robust, alone) = (mean(Planner::Robust), mean(Planner::Human));
    assert!(
        robust + 1.0 < alone,
        "lazy: robust {robust} s, alone {alone} s"
    );
    // Each start carries the forecast it was planned with: beside the person, slower than
    // the motion as planned.
    let r = run_episode(
        &setup,
        &EpisodeConfig::new(WorkerProfile::lazy(), Planner::Robust, 0),
    )
    .unwrap();
    assert!(!r.dispatched.is_empty());
    assert!(
        r.dispatched.iter().all(|d| d.safety_factor > 1.05),
        "{:?}",
        r.dispatched
    );
}

/// The robust planner's interval is calibrated against when the person is free again: the
/// set-down seen and the hand back up (the person withdraws ~0.1 s after letting go). Scored
/// against the truth's ends, its top holds most predictions for the efficient worker (two-sided, against the
/// set-down alone it covered 69 % over 100 seeds, the set-down being seen 0.09–0.13 s early).
#[test]
fn the_interval_is_calibrated_against_when_the_person_is_free() {
    let setup = setup();
    let (mut inside, mut all) = (0, 0);
    for seed in 0..6 {
        let cfg = EpisodeConfig::new(WorkerProfile::efficient(), Planner::Robust, seed);
        let r = run_episode(&setup, &cfg).unwrap();
        inside += r.predictions.iter().filter(|p| p.within_top()).count();
        all += r.predictions.len();
    }
    let coverage = inside as f64 / all as f64;
    assert!(all > 100, "{all} predictions");
    assert!(coverage >= 0.8, "{inside} of {all} inside ({coverage:.3})");
}

/// How many of the predictions of episodes on seeds 0..6 had their truth at most the top of
/// the robust planner's interval, and how many there were.
fn coverage(setup: &Setup, cfg: &EpisodeConfig) -> (usize, usize) {
    let (mut inside, mut all) = (0, 0);
    for seed in 0..6 {
        let r = run_episode(
            setup,
            &EpisodeConfig {
                seed,
                ..cfg.clone()
            },
        )
        .unwrap();
        inside += r.predictions.iter().filter(|p| p.within_top()).count();
        all += r.predictions.len();
    }
    assert!(all > 100, "{all} predictions");
    (inside, all)
}

/// The line's earlier cycles calibrate the interval, for every worker: after ten of them (on
/// seeds the episodes do not use) the top of the person's interval holds the truth in 95 % of the
/// predictions of six episodes of each worker taken together, and in at least 90 % for each
/// worker alone (six episodes are a small sample of a marginal guarantee). Beside the slacking
/// worker, whose pause no model foresees, the interval calibrated on the episode alone misses
/// about half (a pause is scored only once the action it interrupted has ended); the earlier
/// cycles' predictions made in a pause have their own scores.
#[test]
fn the_earlier_cycles_calibrate_the_interval_to_its_nominal_rate() {
    let setup = setup();
    let (mut inside, mut all) = (0, 0);
    for worker in WorkerProfile::PRESETS {
        let cold = EpisodeConfig::new(WorkerProfile::named(worker).unwrap(), Planner::Robust, 0);
        let earlier = warm_up(&setup, &cold, 10).unwrap();
        // The robot's record is carried too (up to one placed action a cycle; four beside
        // the efficient worker).
        assert!(
            earlier.robot(0).len() >= 4,
            "{worker}: {:?}",
            earlier.robots
        );
        let (i, n) = coverage(&setup, &cold.clone().after(earlier.clone()));
        assert!(i as f64 >= 0.9 * n as f64, "{worker}: {i} of {n}");
        (inside, all) = (inside + i, all + n);
        if worker == "slacking" {
            let paused = earlier.person.iter().filter(|(s, _)| s.paused).count();
            assert!(
                paused >= 19,
                "{paused} of {} scores in a pause",
                earlier.person.len()
            );
            let (i, n) = coverage(&setup, &cold);
            assert!((i as f64) < 0.75 * n as f64, "cold: {i} of {n}");
        }
    }
    assert!(inside as f64 >= 0.95 * all as f64, "{inside} of {all}");
}

/// Telling the situations apart has a consequence: beside the lazy worker the predictions
/// made before the belief has seen the person finish anything are the nominal model's (the
/// person is two to three times slower), and the interval the robust planner guards against
/// then is several times wider, in units of σ, than after, when the adapter has caught up.
#[test]
fn before_the_first_action_ends_the_interval_is_wider_than_after() {
    let setup = setup();
    let cold = EpisodeConfig::new(WorkerProfile::lazy(), Planner::Robust, 0);
    let earlier = warm_up(&setup, &cold, 10).unwrap();
    let r = run_episode(&setup, &cold.clone().after(earlier)).unwrap();
    let first_end = r
        .actions
        .iter()
        .filter(|a| a.agent == Agent::Human)
        .map(|a| a.end_s)
        .fold(f64::INFINITY, f64::min);
    // The multiplier q of each prediction's interval's top, t̄ + q (σ + 0.1 s).
    let q = |before: bool| {
        let q: Vec<f64> = r
            .predictions
            .iter()
            .filter(|p| (p.t < first_end) == before)
            .map(|p| p.half_width_s / (p.sigma_s + 0.1))
            .collect();
        assert!(q.len() > 4, "{before}: {q:?}");
        q.iter().sum::<f64>() / q.len() as f64
    };
    let (first, after) = (q(true), q(false));
    assert!(first > 2.0 * after, "{first} vs {after}");
}

/// The belief's adapted time scale through an episode, sampled by a recorder.
struct TimeScales(Vec<f64>);

impl tandem_cosim::Recorder for TimeScales {
    fn belief_period_s(&self) -> Option<f64> {
        Some(0.25)
    }
    fn belief(&mut self, sample: &tandem_cosim::BeliefSample) {
        self.0.push(sample.beta[0]);
    }
}

/// A pause is not slowness, and slowness is still seen: the slacking worker stops for 4–9 s
/// in the middle of a reach, and the belief's time scale stays nearer the efficient worker's
/// than the lazy one's (the stroke's clock stops while the hand rests short of its goal),
/// while the lazy worker, who moves slowly throughout, is seen as slow.
#[test]
fn a_pause_is_not_taken_for_a_slow_person() {
    let setup = setup();
    let largest_time_scale = |worker: WorkerProfile, seed: u64| {
        let mut scales = TimeScales(Vec::new());
        let cfg = EpisodeConfig::new(worker, Planner::Adaptive, seed);
        tandem_cosim::run_recorded(&setup, &cfg, &mut scales).unwrap();
        scales.0.iter().copied().fold(0.0, f64::max)
    };
    for seed in 0..3 {
        let efficient = largest_time_scale(WorkerProfile::efficient(), seed);
        let slacking = largest_time_scale(WorkerProfile::slacking(), seed);
        let lazy = largest_time_scale(WorkerProfile::lazy(), seed);
        // Measured 1.09–1.10 efficient, 1.50–1.64 slacking (the hand slowing into the pause and
        // out of it still reads as slow), 2.30–2.76 lazy; with the clock running through the
        // pause the slacking worker's reached 4.6–6.9.
        assert!(
            lazy > efficient + 0.5,
            "seed {seed}: lazy {lazy} vs {efficient}"
        );
        assert!(
            slacking - efficient < 0.5 * (lazy - efficient),
            "seed {seed}: slacking {slacking}, efficient {efficient}, lazy {lazy}"
        );
    }
}

/// The desk with the UR5's base moved `back_m` farther from the person, under SSM, scene
/// written to a temporary folder (the repository's robot and demonstrations by absolute path).
fn ssm_desk_with_base_back(back_m: f64) -> Setup {
    let scenes = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes");
    let text = std::fs::read_to_string(scenes.join("desktop_assembly.toml")).unwrap();
    let base = "base = [0.0, 0.42, 0.0]";
    assert!(text.contains(base));
    let robots = scenes.join("../robots").canonicalize().unwrap();
    let demos = scenes
        .join("desktop_demonstrations.csv")
        .canonicalize()
        .unwrap();
    let text = text
        .replace(base, &format!("base = [0.0, {}, 0.0]", 0.42 + back_m))
        .replace("\"../robots/", &format!("\"{}/", robots.display()))
        .replace(
            "\"desktop_demonstrations.csv\"",
            &format!("\"{}\"", demos.display()),
        );
    let dir = std::env::temp_dir().join(format!("tandem-ssm-{}-{back_m}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("scene.toml");
    std::fs::write(&path, text).unwrap();
    let mut s = Setup::load(&path).unwrap();
    s.set_safety_mode(tandem_cosim::SafetyMode::Ssm).unwrap();
    s
}

/// Every step's safety sample: how long the arm moved (faster than 1 cm/s), how long it did
/// so with the nearest region within 25 cm of its S_p, and the least margin S − S_p then.
struct CloseCalls {
    last_t: f64,
    moving_s: f64,
    moving_near_s: f64,
    least_margin_m: f64,
}

impl tandem_cosim::Recorder for CloseCalls {
    fn safety(&mut self, s: &tandem_cosim::SafetySample) {
        let dt = s.t - self.last_t;
        self.last_t = s.t;
        if s.robot_speed_mps <= tandem_cosim::MOVING_MPS {
            return;
        }
        let margin = s.separation_m - s.protective_distance_m;
        self.moving_s += dt;
        if margin < 0.25 {
            self.moving_near_s += dt;
        }
        self.least_margin_m = self.least_margin_m.min(margin);
    }
}

/// An episode under SSM with SSM's promise checked at every step: while the arm moves (faster
/// than 1 cm/s) every body region is at least its S_p away (the tally, from the true body, and
/// the recorder's least margin) and nothing touches it. The result and the close calls.
fn keeping_s_p(setup: &Setup, cfg: &EpisodeConfig, at: &str) -> (EpisodeResult, CloseCalls) {
    let mut calls = CloseCalls {
        last_t: 0.0,
        moving_s: 0.0,
        moving_near_s: 0.0,
        least_margin_m: f64::INFINITY,
    };
    let r = tandem_cosim::run_recorded(setup, cfg, &mut calls).unwrap();
    let s = &r.safety;
    assert_eq!(s.below_protective_s, 0.0, "{at}: {s:?}");
    assert!(
        calls.least_margin_m >= -1e-3,
        "{at}: {}",
        calls.least_margin_m
    );
    assert_eq!(s.contacts_while_moving(), 0, "{at}: {s:?}");
    (r, calls)
}

/// SSM's promise where the arm does move beside the person. The desk's UR5 stands 30 cm
/// farther back (so it can start) and the planner is blind to the safety layer (it sends the
/// arm anyway), beside three workers on three seeds each. At every step the arm moves (faster
/// than 1 cm/s) every body region is at least its S_p away (the tally, from the true body) and
/// nothing touches it. Not vacuous: in every episode the arm moves for over a second and the
/// monitor stops it; over all of them it moves for seconds with a region within 25 cm of its
/// S_p (measured: 1.4–7.2 s moving an episode, 9–212 stops, the least margin while moving
/// 0.16 m: the look-ahead's). And live: an arm held back (stopped and released many times a
/// second at the edge of S_p) gives its action up after the executor's limit and the person
/// does it, so every episode ends within 10 s of the one with the arm set back only 10 cm,
/// where it is held at once.
#[test]
fn under_ssm_an_arm_moving_beside_the_person_keeps_s_p_and_gives_up_when_held() {
    let setup = ssm_desk_with_base_back(0.3).without_forecast();
    let held_at_once = ssm_desk_with_base_back(0.1).without_forecast();
    let mut moving_near_s = 0.0;
    for worker in ["efficient", "lazy", "natural"] {
        for seed in 0..3 {
            let profile = WorkerProfile::named(worker).unwrap();
            let mut cfg = EpisodeConfig::new(profile, Planner::Adaptive, seed);
            cfg.time_limit_s = 60.0;
            let (r, calls) = keeping_s_p(&setup, &cfg, &format!("{worker} seed {seed}"));
            let s = &r.safety;
            let at = format!("{worker} seed {seed}: {s:?}");
            assert!(calls.moving_s > 1.0 && s.separation_stops >= 1, "{at}");
            assert!(r.completed && r.failures.failed_actions >= 1, "{at}");
            let alone = run_episode(&held_at_once, &cfg).unwrap();
            assert!(
                r.completion_s < alone.completion_s + 10.0,
                "{at}: {} s against {} s",
                r.completion_s,
                alone.completion_s
            );
            moving_near_s += calls.moving_near_s;
        }
    }
    assert!(moving_near_s > 1.0, "{moving_near_s} s");
}

fn bench() -> Setup {
    Setup::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes/bench_two_stations.toml"))
        .unwrap()
}

/// PFL's promise on the bench, where the person reaches down for parts beside the working arm:
/// every contact the robot causes stays under its region's limit, in every episode (the tiring
/// worker, three planners, 16 seeds). Not vacuous: seed 87 (robust and adaptive) pressed a hand
/// onto the bracket at 157 % of its quasi-static limit while a hand hovering over the table
/// counted as free: it came down onto the part beside the arm faster than the arm could brake.
#[test]
fn under_pfl_on_the_bench_every_contact_stays_under_its_limit() {
    let mut setup = bench();
    setup
        .set_safety_mode(tandem_cosim::SafetyMode::Pfl)
        .unwrap();
    for seed in 80..96 {
        for planner in [Planner::Robust, Planner::Adaptive, Planner::Baseline] {
            let cfg = EpisodeConfig::new(WorkerProfile::named("tiring").unwrap(), planner, seed);
            let r = run_episode(&setup, &cfg).unwrap();
            assert!(r.completed, "{planner:?} seed {seed}");
            assert_eq!(
                r.safety.exceedances(),
                0,
                "{planner:?} seed {seed}: {:?}",
                r.safety.regions
            );
        }
    }
}

/// The two-station bench (`scenes/bench_two_stations.toml`), laid out for SSM: its arm works
/// 1.1–1.5 m from the resting person, and the safety-aware planner (the forecast of what SSM
/// will cost beside the person) sends it. SSM's promise, with the arm moving and the person
/// reaching into its station, beside every preset worker on three seeds: at every step the arm
/// moves, every body region is at least its S_p away, and nothing touches it. And its
/// consequence: beside the lazy worker the cell ends more than 3 s before the person working
/// alone would, on every seed, with the arm moving for seconds each episode.
#[test]
fn under_ssm_the_bench_arm_works_beside_the_person_and_keeps_s_p() {
    let setup = bench();
    assert_eq!(setup.safety.mode, tandem_cosim::SafetyMode::Ssm);
    for worker in WorkerProfile::PRESETS {
        for seed in 0..3 {
            let profile = WorkerProfile::named(worker).unwrap();
            let cfg = EpisodeConfig::new(profile.clone(), Planner::Robust, seed);
            let (r, calls) = keeping_s_p(&setup, &cfg, &format!("{worker} seed {seed}"));
            let at = format!("{worker} seed {seed}: {:?}", r.safety);
            assert!(r.completed, "{at}");
            assert!(calls.moving_s > 1.0, "{at}: moved {} s", calls.moving_s);
            let robot_did = r
                .actions
                .iter()
                .filter(|a| matches!(a.agent, Agent::Robot(_)))
                .count();
            assert!(robot_did >= 1, "{at}");
            if worker == "lazy" {
                let alone = EpisodeConfig::new(profile, Planner::Human, seed);
                let alone = run_episode(&setup, &alone).unwrap();
                assert!(
                    r.completion_s < alone.completion_s - 3.0,
                    "{at}: {} s against {} s alone",
                    r.completion_s,
                    alone.completion_s
                );
            }
        }
    }
}

/// Calibrated on their tops, the intervals beside the natural worker (whom the model predicts
/// too slow, and beside whom the arm is faster than forecast) leave the robust planner deciding
/// as the adaptive one, and its robot's interval narrow. Calibrated on |error| they did not: the
/// robot's was ±7 s after ten earlier cycles, and robust lost to adaptive on 100 of 100 seeds.
/// Beside the efficient and slacking workers it decides as the adaptive one too, once the
/// actions ahead have tops of their own, the plan a calibrated budget of them, and the scores
/// are in seconds: with the actions ahead at the current action's tops (too narrow beside the
/// efficient worker: 24 % held) the robust planner kept the label from the robot and lost
/// 0.21 s on 93 of 100 seeds; with every top in the box and in units of σ (16.6 s above the
/// 2.0 s it expected of a slacking worker's action as they resumed; 1.4 s remained) it sent the
/// arm for the tape beside that worker and lost on 55.
#[test]
fn beside_these_workers_the_robust_planner_decides_as_the_adaptive_one() {
    let setup = setup();
    for worker in ["efficient", "slacking", "natural"] {
        let profile = WorkerProfile::named(worker).unwrap();
        let cold = EpisodeConfig::new(profile, Planner::Robust, 0);
        let earlier = warm_up(&setup, &cold, 10).unwrap();
        for seed in 0..4 {
            let at = |planner| EpisodeConfig {
                seed,
                planner,
                ..cold.clone().after(earlier.clone())
            };
            let robust = run_episode(&setup, &at(Planner::Robust)).unwrap();
            let adaptive = run_episode(&setup, &at(Planner::Adaptive)).unwrap();
            assert_eq!(
                robust.completion_s, adaptive.completion_s,
                "{worker} seed {seed}"
            );
            // Deciding alike with intervals that are there: the plans' tops of the actions
            // ahead are above their means.
            let ahead = robust.ahead.iter().map(|a| a.half_width_s);
            assert!(
                ahead.clone().count() > 0 && ahead.clone().all(|w| w > 0.0),
                "{worker} seed {seed}: {:?}",
                robust.ahead
            );
            if worker != "natural" {
                continue;
            }
            let robot: Vec<f64> = robust
                .actions
                .iter()
                .filter_map(|a| a.half_width_s.filter(|_| a.agent != Agent::Human))
                .collect();
            assert!(!robot.is_empty(), "seed {seed}: the robot did nothing");
            assert!(robot.iter().all(|h| *h < 1.0), "seed {seed}: {robot:?}");
        }
    }
}
