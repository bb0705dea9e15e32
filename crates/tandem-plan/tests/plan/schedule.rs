//! The scheduling search against an oracle that shares no code with it: every assignment and
//! every dispatch order enumerated, each schedule's worst case found by listing every path of
//! its precedence graph and taking the budget set's worst case of each (the closed-form
//! fractional knapsack, itself checked against the paper's z/w LP in `oracle.rs`).

use proptest::prelude::*;
use tandem_plan::{
    robust_margin, schedule, schedule_with, solve, Agent, Job, Mode, PlanAction, PlanError,
    Problem, ScheduleOptions, ScheduleProblem, UncertainDuration,
};

/// A job's options: the human's (mean, σ) and each robot's duration.
fn options(job: &Job) -> Vec<(Agent, f64, f64)> {
    let a = &job.action;
    let human = a.human.map(|h| (Agent::Human, h.mean_s, h.sigma_s));
    let robots = a
        .robot_s
        .iter()
        .enumerate()
        .filter_map(|(r, d)| d.map(|d| (Agent::Robot(r), d, 0.0)));
    human.into_iter().chain(robots).collect()
}

/// The worst-case makespan of one assignment in one dispatch order, path by path.
fn worst_case(p: &ScheduleProblem, who: &[(Agent, f64, f64)], order: &[usize]) -> f64 {
    let n = order.len();
    let robust = p.mode() == Mode::Robust;
    let gamma = p.gamma();
    let at: Vec<usize> = (0..n)
        .map(|j| order.iter().position(|&k| k == j).unwrap())
        .collect();
    // Edge i → j: i ends before j starts.
    let edge = |i: usize, j: usize| {
        let jj = &p.jobs()[j];
        if jj.under_way.is_some() || at[i] >= at[j] {
            return false;
        }
        jj.after.contains(&i) || who[i].0 == who[j].0 || p.conflict(i, j)
    };
    let mut worst = 0.0f64;
    // Every path, depth first from every job.
    let mut stack: Vec<(usize, f64, Vec<f64>)> = (0..n)
        .map(|j| (j, who[j].1, vec![if robust { who[j].2 } else { 0.0 }]))
        .collect();
    while let Some((j, length, mut sigmas)) = stack.pop() {
        worst = worst.max(length + robust_margin(&mut sigmas.clone(), gamma));
        for (k, (_, mean, sigma)) in who.iter().enumerate() {
            if edge(j, k) {
                sigmas.push(if robust { *sigma } else { 0.0 });
                stack.push((k, length + mean, sigmas.clone()));
                sigmas.pop();
            }
        }
    }
    worst
}

/// Every order in which jobs under way come first and each job after those it follows.
fn orders(p: &ScheduleProblem) -> Vec<Vec<usize>> {
    let n = p.jobs().len();
    let first: Vec<usize> = (0..n)
        .filter(|&j| p.jobs()[j].under_way.is_some())
        .collect();
    let mut out = Vec::new();
    let mut stack = vec![first];
    while let Some(prefix) = stack.pop() {
        if prefix.len() == n {
            out.push(prefix);
            continue;
        }
        for j in 0..n {
            if !prefix.contains(&j) && p.jobs()[j].after.iter().all(|a| prefix.contains(a)) {
                let mut next = prefix.clone();
                next.push(j);
                stack.push(next);
            }
        }
    }
    out
}

/// The best worst-case makespan over every assignment and order.
fn oracle(p: &ScheduleProblem) -> f64 {
    let n = p.jobs().len();
    let choices: Vec<Vec<(Agent, f64, f64)>> = p
        .jobs()
        .iter()
        .map(|j| match j.under_way {
            Some(a) => options(j).into_iter().filter(|o| o.0 == a).collect(),
            None => options(j),
        })
        .collect();
    let orders = orders(p);
    let mut best = f64::INFINITY;
    let mut pick = vec![0usize; n];
    loop {
        let who: Vec<(Agent, f64, f64)> = (0..n).map(|j| choices[j][pick[j]]).collect();
        for order in &orders {
            best = best.min(worst_case(p, &who, order));
        }
        // The next assignment, odometer style.
        let mut i = 0;
        while i < n {
            pick[i] += 1;
            if pick[i] < choices[i].len() {
                break;
            }
            pick[i] = 0;
            i += 1;
        }
        if i == n {
            return if n == 0 { 0.0 } else { best };
        }
    }
}

/// A generated job: the human's (mean, σ) if able, each robot's duration if able, which lower
/// jobs it follows (bits), which lower jobs it conflicts with (bits).
type RawJob = (Option<(f64, f64)>, Vec<Option<f64>>, u8, u8);

fn raw_job(robots: usize) -> impl Strategy<Value = RawJob> {
    (
        prop::option::weighted(0.8, (0.1f64..6.0, 0.0f64..3.0)),
        prop::collection::vec(prop::option::weighted(0.7, 0.1f64..6.0), robots),
        any::<u8>(),
        any::<u8>(),
    )
}

/// A problem of generated jobs; `under_way`: whether the person is into job 0 and robot 0 into
/// job 1 (when they can do them).
fn build(mode: Mode, epsilon: f64, raw: Vec<RawJob>, under_way: (bool, bool)) -> ScheduleProblem {
    let (human_under_way, robot_under_way) = under_way;
    let mut conflicts = Vec::new();
    let jobs: Vec<Job> = raw
        .into_iter()
        .enumerate()
        .map(|(i, (human, robot_s, follows, conflicts_with))| {
            let human = if human.is_none() && robot_s.iter().all(Option::is_none) {
                Some((1.0, 0.5))
            } else {
                human
            };
            for k in (0..i).filter(|k| conflicts_with >> k & 1 == 1) {
                conflicts.push((k, i));
            }
            // The person into job 0, and robot 0 into job 1 when it can do it (whatever else
            // is under way).
            let under_way = if i == 0 && human_under_way && human.is_some() {
                Some(Agent::Human)
            } else if i == 1 && robot_under_way && robot_s[0].is_some() {
                Some(Agent::Robot(0))
            } else {
                None
            };
            // A job under way follows nothing still to do; the others follow the lower jobs
            // their bits name, but for every third.
            let after = if under_way.is_some() {
                Vec::new()
            } else {
                (0..i)
                    .filter(|k| follows >> k & 1 == 1 && k % 3 != 2)
                    .collect()
            };
            Job {
                action: PlanAction {
                    name: format!("j{i}"),
                    human: human.map(|(mean_s, sigma_s)| UncertainDuration { mean_s, sigma_s }),
                    robot_s,
                },
                after,
                under_way,
            }
        })
        .collect();
    ScheduleProblem::new(mode, epsilon, jobs, &conflicts).unwrap()
}

fn check(p: &ScheduleProblem) -> Result<(), TestCaseError> {
    let reference = oracle(p);
    for pruning in [true, false] {
        let s = schedule_with(
            p,
            ScheduleOptions {
                pruning,
                ..ScheduleOptions::default()
            },
        );
        prop_assert!(s.optimal);
        let tol = 1e-6 * reference.max(1.0);
        prop_assert!(
            (s.makespan_s - reference).abs() <= tol,
            "search {} vs oracle {} (pruning {pruning})",
            s.makespan_s,
            reference
        );
        // The reported value is the oracle's value of the reported schedule.
        let who: Vec<(Agent, f64, f64)> = p
            .jobs()
            .iter()
            .zip(&s.assignment)
            .map(|(j, a)| options(j).into_iter().find(|o| o.0 == *a).unwrap())
            .collect();
        let own = worst_case(p, &who, &s.order);
        prop_assert!(
            (own - s.makespan_s).abs() <= tol,
            "{own} vs {}",
            s.makespan_s
        );
        // Nominal times keep every constraint.
        for (j, job) in p.jobs().iter().enumerate() {
            for &k in &job.after {
                prop_assert!(s.start_s[j] >= s.end_s[k] - 1e-9);
            }
            for k in 0..p.jobs().len() {
                let same = k != j && s.assignment[k] == s.assignment[j];
                let overlap = s.start_s[j] < s.end_s[k] - 1e-9 && s.start_s[k] < s.end_s[j] - 1e-9;
                let both_under_way = job.under_way.is_some() && p.jobs()[k].under_way.is_some();
                if (same || p.conflict(j, k)) && !both_under_way {
                    prop_assert!(!overlap, "{j} and {k} overlap: {s:?}");
                }
            }
        }
    }
    Ok(())
}

fn mode() -> impl Strategy<Value = Mode> {
    prop_oneof![Just(Mode::Baseline), Just(Mode::Robust)]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 150, ..ProptestConfig::default() })]

    /// ε = 0.005: every σ counts in full (the box).
    #[test]
    fn box_regime(mode in mode(), current in any::<(bool, bool)>(),
                  raw in prop::collection::vec(raw_job(1), 0..=5)) {
        check(&build(mode, 0.005, raw, current))?;
    }

    /// A large ε makes γ < L: the budget set's worst case, path by path.
    #[test]
    fn budget_regime(epsilon in prop_oneof![Just(0.3), Just(0.6), Just(0.9)], current in any::<(bool, bool)>(),
                     raw in prop::collection::vec(raw_job(1), 2..=5)) {
        check(&build(Mode::Robust, epsilon, raw, current))?;
    }

    /// A budget given (calibrated from a record) instead of ε's, fractional or whole, below
    /// L and above it.
    #[test]
    fn given_budget(gamma in prop_oneof![Just(0.0), Just(0.5), Just(1.0), Just(1.7), Just(2.5), Just(9.0)],
                    current in any::<(bool, bool)>(),
                    raw in prop::collection::vec(raw_job(1), 2..=5)) {
        check(&build(Mode::Robust, 0.005, raw, current).with_budget(Some(gamma)).unwrap())?;
    }

    #[test]
    fn two_robots(mode in mode(), epsilon in prop_oneof![Just(0.005), Just(0.6)], current in any::<(bool, bool)>(),
                  raw in prop::collection::vec(raw_job(2), 0..=4)) {
        check(&build(mode, epsilon, raw, current))?;
    }

    /// With nothing to follow and nothing in conflict, the schedule is the allocation: its
    /// worst case is the human's worst-case load or a robot's load.
    #[test]
    fn without_order_it_is_the_allocation(mode in mode(), epsilon in prop_oneof![Just(0.005), Just(0.6)],
                                          current in prop::option::of((0.0f64..5.0, 0.0f64..2.0)),
                                          raw in prop::collection::vec(raw_job(2), 1..=6)) {
        let raw: Vec<RawJob> = raw.into_iter().map(|(h, r, _, _)| (h, r, 0, 0)).collect();
        let free = build(mode, epsilon, raw, (false, false));
        let actions: Vec<PlanAction> = free.jobs().iter().map(|j| j.action.clone()).collect();
        let current_u = current.map(|(mean_s, sigma_s)| UncertainDuration { mean_s, sigma_s });
        let allocation = solve(&Problem::new(mode, epsilon, current_u, actions).unwrap());
        let mut jobs = free.jobs().to_vec();
        if let Some(c) = current_u {
            jobs.push(Job {
                action: PlanAction { name: "current".into(), human: Some(c), robot_s: vec![None; free.robots()] },
                after: Vec::new(),
                under_way: Some(Agent::Human),
            });
        }
        let s = schedule(&ScheduleProblem::new(mode, epsilon, jobs, &[]).unwrap());
        let tol = 1e-6 * allocation.makespan_s.max(1.0);
        prop_assert!((s.makespan_s - allocation.makespan_s).abs() <= tol,
                     "schedule {} vs allocation {}", s.makespan_s, allocation.makespan_s);
    }
}

fn job(name: &str, human: Option<f64>, robot: Option<f64>, after: &[usize]) -> Job {
    Job {
        action: PlanAction {
            name: name.into(),
            human: human.map(|mean_s| UncertainDuration {
                mean_s,
                sigma_s: 0.0,
            }),
            robot_s: vec![robot],
        },
        after: after.to_vec(),
        under_way: None,
    }
}

/// The desk with screws: the person tapes (2 s left); the label is open, beside the tape; the
/// screws follow the tape and the robot drives them five times as fast; the hood (the person's
/// only) follows both and may not overlap the label. By the loads of the horizon alone the
/// robot labels beside the tape (3.8 s < 2 + 2 s), but then the screws wait for it and the hood
/// for them: seen past the horizon, the person labels and the robot drives the screws.
#[test]
fn the_robot_is_kept_for_what_follows() {
    let mut tape = job("tape", Some(2.0), None, &[]);
    tape.under_way = Some(Agent::Human);
    let jobs = vec![
        tape,
        job("label", Some(2.0), Some(3.8), &[]),
        job("screws", Some(5.0), Some(1.0), &[0]),
        job("hood", Some(2.5), None, &[0, 2]),
    ];
    let p = ScheduleProblem::new(Mode::Baseline, 0.005, jobs, &[(1, 3)]).unwrap();
    let s = schedule(&p);
    assert!(s.optimal);
    let (h, r) = (Agent::Human, Agent::Robot(0));
    assert_eq!(s.assignment, vec![h, h, r, h], "{s:?}");
    assert!((s.makespan_s - 6.5).abs() < 1e-9, "{s:?}");
    // The horizon alone gives the robot the label.
    let current = UncertainDuration {
        mean_s: 2.0,
        sigma_s: 0.0,
    };
    let horizon = vec![p.jobs()[1].action.clone()];
    let horizon = Problem::new(Mode::Baseline, 0.005, Some(current), horizon).unwrap();
    assert_eq!(solve(&horizon).assignment, vec![r]);
    // With a robot that labels fast, it labels first and drives the screws after.
    let mut fast = p.jobs().to_vec();
    fast[1].action.robot_s = vec![Some(1.0)];
    let s = schedule(&ScheduleProblem::new(Mode::Baseline, 0.005, fast, &[(1, 3)]).unwrap());
    assert_eq!(s.assignment, vec![h, r, r, h], "{s:?}");
    assert!((s.makespan_s - 5.5).abs() < 1e-9, "{s:?}");
}

/// Of tied optima the schedule keeps the task's order: the person's three actions, which any
/// order finishes at 6 s, in index order (the search, earliest end first, found 1, 2, 0).
#[test]
fn ties_keep_the_task_order() {
    let jobs = vec![
        job("a", Some(3.0), None, &[]),
        job("b", Some(1.0), None, &[]),
        job("c", Some(2.0), None, &[]),
    ];
    let s = schedule(&ScheduleProblem::new(Mode::Baseline, 0.005, jobs, &[]).unwrap());
    assert!((s.makespan_s - 6.0).abs() < 1e-9);
    assert_eq!(s.start_s, vec![0.0, 3.0, 4.0], "{s:?}");
}

/// ...but never by holding an arm back: the person is 3 s into C, which A conflicts with; the
/// arm does B now and A after C (a tie at 9 s either way, and A first would leave it idle).
#[test]
fn the_task_order_never_holds_an_arm_back() {
    let mut c = job("c", Some(3.0), None, &[]);
    c.under_way = Some(Agent::Human);
    let jobs = vec![
        job("a", None, Some(2.0), &[]),
        job("b", None, Some(2.0), &[]),
        c,
        job("d", Some(6.0), None, &[2]),
    ];
    let s = schedule(&ScheduleProblem::new(Mode::Baseline, 0.005, jobs, &[(0, 2)]).unwrap());
    assert!((s.makespan_s - 9.0).abs() < 1e-9);
    assert_eq!(s.start_s[1], 0.0, "{s:?}");
    assert_eq!(s.start_s[0], 3.0, "{s:?}");
}

#[test]
fn bad_problems_are_named() {
    let err = |jobs: Vec<Job>, conflicts: &[(usize, usize)]| {
        ScheduleProblem::new(Mode::Baseline, 0.005, jobs, conflicts).unwrap_err()
    };
    let a = || job("a", Some(1.0), Some(1.0), &[]);
    assert!(matches!(
        err(vec![job("a", Some(1.0), None, &[3])], &[]),
        PlanError::UnknownPredecessor { index: 3, .. }
    ));
    assert!(matches!(
        err(vec![a()], &[(0, 2)]),
        PlanError::UnknownConflict { index: 2, .. }
    ));
    let cycle = vec![
        job("a", Some(1.0), None, &[1]),
        job("b", Some(1.0), None, &[0]),
    ];
    assert!(matches!(err(cycle, &[]), PlanError::Cycle(_)));
    let mut robot_only = job("r", None, Some(1.0), &[]);
    robot_only.under_way = Some(Agent::Human);
    assert!(matches!(
        err(vec![robot_only], &[]),
        PlanError::UnderWay {
            reason: "that agent cannot do it",
            ..
        }
    ));
    let (mut x, mut y) = (a(), job("b", Some(1.0), None, &[]));
    x.under_way = Some(Agent::Human);
    y.under_way = Some(Agent::Human);
    y.action.name = "b".into();
    assert!(matches!(err(vec![x, y], &[]), PlanError::UnderWay { .. }));
}
