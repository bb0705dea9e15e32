//! The robust margin against an oracle that shares no code with it: the paper's z/w
//! formulation (eq. 7), `min Σ|z_l| + γ max_l |w_l|  s.t.  z + w = a`, solved as an LP by
//! clarabel. The closed form (the ⌊γ⌋ largest entries plus a fraction of the next) and the
//! makespan built on it must agree with it, in the box regime (γ ≥ L) and the budget regime.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};
use proptest::prelude::*;
use tandem_plan::{
    budget, makespan, robust_margin, Agent, Mode, PlanAction, Problem, UncertainDuration,
};

/// The z/w LP: variables z (n), w (n), u (n) with |z| ≤ u, s with |w| ≤ s; minimise Σu + γ s.
fn zw_margin(a: &[f64], gamma: f64) -> f64 {
    let n = a.len();
    let (z, w, u, s) = (0, n, 2 * n, 3 * n);
    let vars = 3 * n + 1;
    let (mut rows, mut cols, mut vals, mut b) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let mut row = 0;
    let mut push = |r: usize, c: usize, v: f64, rows: &mut Vec<usize>, cols: &mut Vec<usize>| {
        rows.push(r);
        cols.push(c);
        vals.push(v);
    };
    // z_l + w_l = a_l.
    for (l, a_l) in a.iter().enumerate() {
        push(row, z + l, 1.0, &mut rows, &mut cols);
        push(row, w + l, 1.0, &mut rows, &mut cols);
        b.push(*a_l);
        row += 1;
    }
    // ±z_l − u_l ≤ 0 and ±w_l − s ≤ 0 (clarabel: A x + slack = b, slack ≥ 0).
    for l in 0..n {
        for sign in [1.0, -1.0] {
            push(row, z + l, sign, &mut rows, &mut cols);
            push(row, u + l, -1.0, &mut rows, &mut cols);
            b.push(0.0);
            row += 1;
            push(row, w + l, sign, &mut rows, &mut cols);
            push(row, s, -1.0, &mut rows, &mut cols);
            b.push(0.0);
            row += 1;
        }
    }
    let m = CscMatrix::new_from_triplets(row, vars, rows, cols, vals);
    let p = CscMatrix::zeros((vars, vars));
    let mut q = vec![0.0; vars];
    for l in 0..n {
        q[u + l] = 1.0;
    }
    q[s] = gamma;
    let cones = [
        SupportedConeT::ZeroConeT(n),
        SupportedConeT::NonnegativeConeT(row - n),
    ];
    let settings = DefaultSettingsBuilder::default()
        .verbose(false)
        .build()
        .expect("settings");
    let mut solver = DefaultSolver::new(&p, &q, &m, &b, &cones, settings).expect("a valid LP");
    solver.solve();
    assert_eq!(solver.solution.status, SolverStatus::Solved);
    solver.solution.obj_val
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(300))]

    #[test]
    fn the_closed_form_margin_is_the_z_w_optimum(
        a in prop::collection::vec(prop_oneof![Just(0.0), 0.0f64..3.0], 1..24),
        epsilon in prop_oneof![Just(0.005), Just(0.05), Just(0.3), Just(0.9)],
    ) {
        let gamma = budget(epsilon, a.len());
        let closed = robust_margin(&mut a.clone(), gamma);
        let oracle = zw_margin(&a, gamma);
        prop_assert!(
            (closed - oracle).abs() <= 1e-6 * oracle.abs().max(1.0),
            "L = {}, γ = {gamma:.3}: closed form {closed} vs z/w {oracle}", a.len()
        );
    }

    #[test]
    fn the_robust_makespan_is_the_nominal_load_plus_the_z_w_margin(
        human in prop::collection::vec((0.1f64..5.0, 0.0f64..2.0), 1..16),
        current in prop::option::of((0.1f64..3.0, 0.0f64..1.0)),
        epsilon in prop_oneof![Just(0.005), Just(0.3)],
    ) {
        // Every action to the human, so the human's load is the makespan.
        let actions: Vec<PlanAction> = human
            .iter()
            .enumerate()
            .map(|(i, (mean_s, sigma_s))| PlanAction {
                name: format!("a{i}"),
                human: Some(UncertainDuration { mean_s: *mean_s, sigma_s: *sigma_s }),
                robot_s: vec![Some(0.0)],
            })
            .collect();
        let cur = current.map(|(mean_s, sigma_s)| UncertainDuration { mean_s, sigma_s });
        let p = Problem::new(Mode::Robust, epsilon, cur, actions).unwrap();
        let t = makespan(&p, &vec![Agent::Human; human.len()]).unwrap();
        let mut sigmas: Vec<f64> = human.iter().map(|h| h.1).collect();
        sigmas.extend(current.map(|c| c.1));
        let nominal: f64 = human.iter().map(|h| h.0).sum::<f64>() + current.map_or(0.0, |c| c.0);
        let oracle = nominal + zw_margin(&sigmas, budget(epsilon, sigmas.len()));
        prop_assert!((t - oracle).abs() <= 1e-6 * oracle, "makespan {t} vs {oracle}");
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    /// Stopped early (a node limit, as a time limit stops it), the search still returns a
    /// real assignment and a bound that is proven: never above the true optimum.
    #[test]
    fn a_stopped_search_reports_a_proven_bound(
        raw in prop::collection::vec(
            ((0.1f64..6.0, 0.0f64..2.0), prop::collection::vec(0.1f64..6.0, 2)),
            3..9,
        ),
        max_nodes in 1usize..40,
    ) {
        let actions: Vec<PlanAction> = raw
            .iter()
            .enumerate()
            .map(|(i, ((m, s), r))| PlanAction {
                name: format!("a{i}"),
                human: Some(UncertainDuration { mean_s: *m, sigma_s: *s }),
                robot_s: r.iter().map(|d| Some(*d)).collect(),
            })
            .collect();
        let p = Problem::new(Mode::Robust, 0.005, None, actions).unwrap();
        let optimum = tandem_plan::solve_exhaustive(&p).makespan_s;
        let a = tandem_plan::solve_with(
            &p,
            tandem_plan::SolveOptions { max_nodes, ..Default::default() },
        );
        let tol = 1e-6 * optimum;
        prop_assert!(a.bound_s <= optimum + tol, "bound {} above the optimum {optimum}", a.bound_s);
        prop_assert!(a.makespan_s >= optimum - tol);
        prop_assert!((0.0..=1.0).contains(&a.gap()));
        if a.optimal {
            prop_assert!(a.gap() == 0.0 && (a.makespan_s - optimum).abs() <= tol);
        }
    }
}
