//! Branch-and-bound against the exhaustive reference on random instances.

use proptest::prelude::*;
use tandem_plan::{
    makespan, solve, solve_exhaustive, solve_with, Mode, PlanAction, Problem, SolveOptions,
    UncertainDuration,
};

/// A generated action: the human's (duration, σ) if able, then each robot's duration if able.
type RawAction = (Option<(f64, f64)>, Vec<Option<f64>>);

/// A random action: the human can do it with probability `p_human`, each robot with 0.8.
fn action(robots: usize, p_human: f64) -> impl Strategy<Value = RawAction> {
    let human = prop::option::weighted(p_human, (0.1f64..10.0, 0.0f64..3.0));
    let robot = prop::collection::vec(prop::option::weighted(0.8, 0.1f64..10.0), robots);
    (human, robot)
}

fn problem(mode: Mode, epsilon: f64, current: Option<(f64, f64)>, raw: Vec<RawAction>) -> Problem {
    let actions = raw
        .into_iter()
        .enumerate()
        .map(|(i, (human, robot_s))| {
            // Nobody able is not a solvable instance: give it to the human.
            let human = if human.is_none() && robot_s.iter().all(Option::is_none) {
                Some((1.0, 0.5))
            } else {
                human
            };
            PlanAction {
                name: format!("a{i}"),
                human: human.map(|(mean_s, sigma_s)| UncertainDuration { mean_s, sigma_s }),
                robot_s,
            }
        })
        .collect();
    let current = current.map(|(mean_s, sigma_s)| UncertainDuration { mean_s, sigma_s });
    Problem::new(mode, epsilon, current, actions).unwrap()
}

fn check(p: &Problem) -> Result<(), TestCaseError> {
    let reference = solve_exhaustive(p);
    for options in [
        SolveOptions::default(),
        SolveOptions {
            lp_bounds: false,
            ..SolveOptions::default()
        },
    ] {
        let a = solve_with(p, options);
        prop_assert!(a.optimal, "search stopped early: {a:?}");
        let tol = 1e-6 * reference.makespan_s.max(1.0);
        prop_assert!(
            (a.makespan_s - reference.makespan_s).abs() <= tol,
            "B&B {} vs exhaustive {} ({:?})",
            a.makespan_s,
            reference.makespan_s,
            options
        );
        // The reported makespan is the exact value of the reported assignment.
        let exact = makespan(p, &a.assignment).expect("feasible assignment");
        prop_assert!((exact - a.makespan_s).abs() <= 1e-12 * exact.max(1.0));
    }
    // A looser gap: optimal within it, no assignment better by more than 5% of its makespan.
    let loose = solve_with(
        p,
        SolveOptions {
            relative_gap: 0.05,
            ..SolveOptions::default()
        },
    );
    prop_assert!(loose.optimal);
    prop_assert!(
        loose.makespan_s * (1.0 - 0.05) <= reference.makespan_s + 1e-9,
        "gap 5%: {} vs exhaustive {}",
        loose.makespan_s,
        reference.makespan_s
    );
    Ok(())
}

fn mode() -> impl Strategy<Value = Mode> {
    prop_oneof![Just(Mode::Baseline), Just(Mode::Robust)]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 200, ..ProptestConfig::default() })]

    /// L ≤ 10 with ε = 0.005: γ ≥ L, every deviation counts (the box regime).
    #[test]
    fn box_regime_one_robot(mode in mode(), current in prop::option::of((0.0f64..5.0, 0.0f64..2.0)),
                            raw in prop::collection::vec(action(1, 0.8), 0..=9)) {
        let p = problem(mode, 0.005, current, raw);
        prop_assume!(p.uncertain_terms() <= 10);
        check(&p)?;
    }

    /// L > 10 (or a larger ε): γ < L and the budget bites.
    #[test]
    fn budget_regime_one_robot(current in prop::option::of((0.0f64..5.0, 0.0f64..2.0)),
                               epsilon in prop_oneof![Just(0.005), 0.01f64..0.6],
                               raw in prop::collection::vec(action(1, 0.95), 4..=12)) {
        let p = problem(Mode::Robust, epsilon, current, raw);
        let gamma = (2.0 * (1.0 / epsilon).ln() * p.uncertain_terms() as f64).sqrt();
        prop_assume!(gamma < p.uncertain_terms() as f64);
        check(&p)?;
    }

    #[test]
    fn several_robots(mode in mode(), robots in 2usize..=3, epsilon in prop_oneof![Just(0.005), 0.05f64..0.6],
                      current in prop::option::of((0.0f64..5.0, 0.0f64..2.0)),
                      raw in prop::collection::vec(action(3, 0.8), 0..=7)) {
        let raw = raw.into_iter().map(|(h, mut r)| { r.truncate(robots); (h, r) }).collect();
        check(&problem(mode, epsilon, current, raw))?;
    }

    /// Interchangeable robots (the same durations, or all unable, action by action), with a
    /// third, different one sometimes: symmetric copies are pruned, the answer stays exact.
    #[test]
    fn identical_robots(mode in mode(), twins in 2usize..=3, other in any::<bool>(),
                        epsilon in prop_oneof![Just(0.005), 0.05f64..0.6],
                        current in prop::option::of((0.0f64..5.0, 0.0f64..2.0)),
                        raw in prop::collection::vec(action(2, 0.8), 1..=7)) {
        let raw = raw
            .into_iter()
            .map(|(h, r)| {
                let mut robots = vec![r[0]; twins];
                if other {
                    robots.insert(0, r[1]);
                }
                (h, robots)
            })
            .collect();
        check(&problem(mode, epsilon, current, raw))?;
    }

    /// Interchangeable actions (copies of a few, as a line with repeated parts has), with one
    /// to three robots, sometimes themselves identical (side by side, or with a different
    /// robot between the twins): the copies are pruned, the answer stays exact.
    #[test]
    fn identical_actions(mode in mode(), robots in 1usize..=3, twin in any::<bool>(),
                         epsilon in prop_oneof![Just(0.005), 0.05f64..0.6],
                         current in prop::option::of((0.0f64..5.0, 0.0f64..2.0)),
                         kinds in prop::collection::vec(action(2, 0.8), 1..=3),
                         copies in prop::collection::vec(1usize..=3, 3)) {
        let mut raw = Vec::new();
        for ((h, r), n) in kinds.into_iter().zip(copies) {
            let robots = match (robots, twin) {
                (1, _) => vec![r[0]],
                (2, true) => vec![r[0], r[0]],
                (2, false) => r,
                (_, true) => vec![r[0], r[1], r[0]],
                (_, false) => vec![r[0], r[1], r[0].map(|d| d * 1.5)],
            };
            raw.extend(std::iter::repeat_n((h, robots), n));
        }
        check(&problem(mode, epsilon, current, raw))?;
    }
}

/// Twelve actions in the budget regime with two robots, solved twice: the same answer, with
/// the Lagrangian bounds in use.
#[test]
fn twelve_actions_budget_regime_two_robots_is_deterministic() {
    let raw: Vec<_> = (0..12)
        .map(|i| {
            let x = i as f64;
            let robot1 = (i % 3 != 0).then_some(2.0 + (x * 0.29) % 2.0);
            (
                Some((1.0 + (x * 0.37) % 2.0, 0.2 + (x * 0.53) % 1.0)),
                vec![Some(1.5 + (x * 0.71) % 2.5), robot1],
            )
        })
        .collect();
    let p = problem(Mode::Robust, 0.005, Some((1.0, 0.4)), raw);
    assert!(p.uncertain_terms() > 10);
    let a = solve(&p);
    assert!(a.optimal && a.lagrangian_bounds > 0, "{a:?}");
    assert_eq!(a, solve(&p));
    assert!((a.makespan_s - solve_exhaustive(&p).makespan_s).abs() < 1e-6);
}
