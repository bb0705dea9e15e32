//! Hand-computed allocations.

#[path = "../../benches/instances.rs"]
mod instances;

use tandem_plan::{
    makespan, robot_next_action, solve, solve_exhaustive, Agent, Mode, PlanAction, PlanError,
    Problem, UncertainDuration, DEFAULT_EPSILON,
};

fn u(mean_s: f64, sigma_s: f64) -> Option<UncertainDuration> {
    Some(UncertainDuration { mean_s, sigma_s })
}

fn action(name: &str, human: Option<UncertainDuration>, robot_s: &[Option<f64>]) -> PlanAction {
    PlanAction {
        name: name.into(),
        human,
        robot_s: robot_s.to_vec(),
    }
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-6 * b.abs().max(1.0)
}

#[test]
fn the_interface_example() {
    let actions = vec![
        action("fan", u(2.0, 0.4), &[Some(3.1)]),
        action("hood", u(1.5, 0.2), &[None]),
    ];
    // Baseline: the fan to the human would give 1.2 + 2.0 + 1.5 = 4.7; to the robot max(2.7, 3.1).
    let p = Problem::new(
        Mode::Baseline,
        DEFAULT_EPSILON,
        u(1.2, 0.3),
        actions.clone(),
    )
    .unwrap();
    let a = solve(&p);
    assert_eq!(a.assignment, [Agent::Robot(0), Agent::Human]);
    assert!(close(a.makespan_s, 3.1) && a.optimal, "{a:?}");
    // Robust: L = 3 ≤ 10, a box: the human's load gains σ_0 + σ_hood = 0.5, giving 3.2.
    let p = Problem::new(Mode::Robust, DEFAULT_EPSILON, u(1.2, 0.3), actions).unwrap();
    let a = solve(&p);
    assert_eq!(a.assignment, [Agent::Robot(0), Agent::Human]);
    assert!(close(a.makespan_s, 3.2) && a.optimal, "{a:?}");
}

#[test]
fn robust_and_baseline_differ_when_the_human_is_uncertain() {
    let actions = vec![action("memory", u(1.0, 1.0), &[Some(2.5)])];
    let current = u(1.0, 1.5);
    let base =
        solve(&Problem::new(Mode::Baseline, DEFAULT_EPSILON, current, actions.clone()).unwrap());
    // Baseline trusts 1.0 + 1.0 = 2.0 < 2.5 and gives the memory to the human.
    assert_eq!(base.assignment, [Agent::Human]);
    assert!(close(base.makespan_s, 2.0));
    // Robust: to the human 1 + 1 + 1.5 + 1 = 4.5; to the robot max(1 + 1.5, 2.5) = 2.5.
    let robust = solve(&Problem::new(Mode::Robust, DEFAULT_EPSILON, current, actions).unwrap());
    assert_eq!(robust.assignment, [Agent::Robot(0)]);
    assert!(close(robust.makespan_s, 2.5));
}

#[test]
fn the_budget_counts_only_the_largest_deviations() {
    // ε = 0.5 and L = 3: γ = √(6 ln 2) ≈ 2.04 < 3, so the margin is σ_A + σ_0 + (γ − 2) σ_B.
    let actions = vec![
        action("a", u(1.0, 2.0), &[Some(10.0)]),
        action("b", u(1.0, 0.5), &[Some(10.0)]),
    ];
    let p = Problem::new(Mode::Robust, 0.5, u(1.0, 1.0), actions).unwrap();
    let gamma = (6.0 * 2f64.ln()).sqrt();
    let expected = 1.0 + 2.0 + (2.0 + 1.0 + (gamma - 2.0) * 0.5);
    let a = solve(&p);
    assert_eq!(a.assignment, [Agent::Human, Agent::Human]);
    assert!(
        close(a.makespan_s, expected),
        "{} vs {expected}",
        a.makespan_s
    );
    assert!(close(makespan(&p, &a.assignment).unwrap(), expected));
}

/// A budget given instead of ε's: γ = 1 counts the largest deviation alone, γ = 0 none; a
/// budget that is not a number ≥ 0 is refused, naming it.
#[test]
fn a_given_budget_replaces_epsilons() {
    let actions = vec![
        action("a", u(1.0, 2.0), &[Some(10.0)]),
        action("b", u(1.0, 0.5), &[Some(10.0)]),
    ];
    let p = Problem::new(Mode::Robust, DEFAULT_EPSILON, u(1.0, 1.0), actions).unwrap();
    assert!(
        p.gamma() >= 3.0,
        "ε's budget on three terms is the box: {}",
        p.gamma()
    );
    assert_eq!(p.clone().with_budget(None).unwrap().gamma(), p.gamma());
    for (gamma, margin) in [(1.0, 2.0), (0.0, 0.0), (1.5, 2.5)] {
        let q = p.clone().with_budget(Some(gamma)).unwrap();
        assert_eq!(q.gamma(), gamma);
        let a = solve(&q);
        assert_eq!(a.assignment, [Agent::Human, Agent::Human]);
        assert!(
            close(a.makespan_s, 3.0 + margin),
            "γ {gamma}: {}",
            a.makespan_s
        );
    }
    for bad in [-1.0, f64::NAN, f64::INFINITY] {
        let e = p.clone().with_budget(Some(bad)).unwrap_err();
        assert!(e.to_string().contains("budget"), "{e}");
    }
}

#[test]
fn several_robots_each_have_their_own_makespan() {
    let actions = vec![
        action("a", u(5.0, 0.0), &[Some(2.0), None]),
        action("b", u(5.0, 0.0), &[Some(2.0), Some(2.5)]),
        action("c", u(1.0, 0.0), &[None, None]),
    ];
    let p = Problem::new(Mode::Baseline, DEFAULT_EPSILON, None, actions).unwrap();
    let a = solve(&p);
    assert_eq!(
        a.assignment,
        [Agent::Robot(0), Agent::Robot(1), Agent::Human]
    );
    assert!(close(a.makespan_s, 2.5));
    assert_eq!(solve_exhaustive(&p).makespan_s, a.makespan_s);
    assert_eq!(robot_next_action(&p, &a, 1), Some(1));
}

#[test]
fn dispatch_takes_the_robots_shortest_action() {
    let actions = vec![
        action("long", None, &[Some(3.0)]),
        action("short", None, &[Some(1.0)]),
        action("mine", u(0.5, 0.0), &[None]),
    ];
    let p = Problem::new(Mode::Robust, DEFAULT_EPSILON, None, actions).unwrap();
    let a = solve(&p);
    assert_eq!(robot_next_action(&p, &a, 0), Some(1));
    let none = Problem::new(
        Mode::Robust,
        DEFAULT_EPSILON,
        None,
        vec![action("mine", u(0.5, 0.0), &[None])],
    )
    .unwrap();
    assert_eq!(robot_next_action(&none, &solve(&none), 0), None);
}

#[test]
fn an_idle_human_and_an_empty_horizon() {
    let p = Problem::new(Mode::Robust, DEFAULT_EPSILON, u(2.0, 0.5), vec![]).unwrap();
    let a = solve(&p);
    assert!(a.assignment.is_empty());
    assert!(close(a.makespan_s, 2.5));
}

#[test]
fn bad_problems_are_typed_errors() {
    let ok = || vec![action("a", u(1.0, 0.1), &[Some(1.0)])];
    let e = Problem::new(Mode::Robust, 0.0, None, ok()).unwrap_err();
    assert_eq!(e, PlanError::BadEpsilon(0.0));
    assert!(Problem::new(Mode::Robust, 1.0, None, ok()).is_err());
    assert!(Problem::new(Mode::Robust, f64::NAN, None, ok()).is_err());
    let e = Problem::new(Mode::Robust, 0.1, None, vec![action("x", None, &[None])]).unwrap_err();
    assert_eq!(e, PlanError::NoAgent("x".into()));
    assert_eq!(e.to_string(), "infeasible: no agent can do action `x`");
    let e = Problem::new(
        Mode::Robust,
        0.1,
        None,
        vec![action("a", u(1.0, 0.0), &[]), action("a", u(1.0, 0.0), &[])],
    )
    .unwrap_err();
    assert_eq!(e, PlanError::DuplicateName("a".into()));
    let e = Problem::new(
        Mode::Robust,
        0.1,
        None,
        vec![action("a", u(-1.0, 0.0), &[])],
    )
    .unwrap_err();
    assert_eq!(
        e.to_string(),
        "action `a`: human_s must be a finite number >= 0, got -1"
    );
    let e = Problem::new(
        Mode::Robust,
        0.1,
        None,
        vec![action("a", u(1.0, f64::INFINITY), &[])],
    )
    .unwrap_err();
    assert!(e.to_string().contains("human_sigma_s"), "{e}");
    let e = Problem::new(Mode::Robust, 0.1, u(1.0, -0.1), ok()).unwrap_err();
    assert!(e.to_string().contains("human_current.sigma_s"), "{e}");
    let e = Problem::new(
        Mode::Robust,
        0.1,
        None,
        vec![action("a", None, &[Some(1.0)]), action("b", None, &[])],
    )
    .unwrap_err();
    assert_eq!(
        e,
        PlanError::RobotCount {
            action: "b".into(),
            expected: 1,
            got: 0
        }
    );
}

/// Three identical robots: pruning their symmetric copies (six orders of three empty robots)
/// searches fewer nodes and finds the same optimum.
#[test]
fn symmetry_breaking_prunes_the_copies_of_identical_robots() {
    let actions = (0..12)
        .map(|i| {
            let x = i as f64;
            let r = 1.5 + (x * 0.29) % 1.3;
            PlanAction {
                name: format!("a{i}"),
                human: Some(UncertainDuration {
                    mean_s: 1.0 + (x * 0.37) % 1.1,
                    sigma_s: 0.1,
                }),
                robot_s: vec![Some(r); 3],
            }
        })
        .collect();
    let p = Problem::new(Mode::Robust, 0.3, None, actions).unwrap();
    assert_symmetry_breaking_prunes(&p);
}

/// Ten copies of one part and four of another (a line with repeated parts): pruning the
/// copies' permutations searches fewer nodes (53 against 109) and finds the same optimum.
#[test]
fn symmetry_breaking_prunes_the_permutations_of_identical_actions() {
    let part = |name: String, human: f64, robot: f64| PlanAction {
        name,
        human: Some(UncertainDuration {
            mean_s: human,
            sigma_s: 0.2,
        }),
        robot_s: vec![Some(robot)],
    };
    let actions = (0..10)
        .map(|i| part(format!("screw{i}"), 1.0, 1.7))
        .chain((0..4).map(|i| part(format!("clip{i}"), 2.3, 1.9)))
        .collect();
    let p = Problem::new(Mode::Robust, 0.3, None, actions).unwrap();
    assert_symmetry_breaking_prunes(&p);
}

/// Solved with and without symmetry breaking: both optimal, the same makespan, fewer nodes with.
fn assert_symmetry_breaking_prunes(p: &Problem) {
    use tandem_plan::{solve_with, SolveOptions};
    let with = solve_with(p, SolveOptions::default());
    let without = solve_with(
        p,
        SolveOptions {
            symmetry_breaking: false,
            ..SolveOptions::default()
        },
    );
    assert!(with.optimal && without.optimal);
    assert!((with.makespan_s - without.makespan_s).abs() < 1e-9);
    assert!(
        with.nodes < without.nodes,
        "{} nodes with, {} without",
        with.nodes,
        without.nodes
    );
}

/// The hardest shape of the sweep bench (30 actions, three identical robots, seed 1): the
/// human's share decides the makespan, and the candidates built from the human's knapsack find
/// the optimum early enough to close the search in about 31k nodes at a 1e-4 gap (258k without
/// them, when the optimum turns up only at the end).
#[test]
fn the_knapsack_candidates_find_the_optimum_early() {
    use instances::{Regime, Shape};
    use tandem_plan::{solve_with, SolveOptions};
    let shape = Shape {
        actions: 30,
        robots: 3,
        identical_robots: true,
        regime: Regime::Box,
    };
    let p = instances::instance(shape, 1, Mode::Robust);
    let a = solve_with(
        &p,
        SolveOptions {
            relative_gap: 1e-4,
            ..SolveOptions::default()
        },
    );
    assert!(a.optimal && a.nodes < 100_000, "{} nodes", a.nodes);
}
