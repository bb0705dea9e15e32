//! The LP relaxation of a linear allocation problem (one shift of the robust problem, see
//! `Instance::linearised`), solved by clarabel: the reference the tests hold the closed-form
//! sweep and the Lagrangian climb to.
//!
//! Variables: `y[i][o] ∈ [0, 1]`, the share of action i given to its o-th capable agent, and
//! the makespan t. Constraints: `Σ_o y[i][o] = 1`, and for every agent
//! `constant_a + Σ d_io y_io ≤ t` (the constant is t̄_0 plus the shift's margin for the human).
//! One clarabel solver is built per problem; branching only changes the upper bounds of the
//! `y` (the right-hand side `b`), which clarabel updates in place, keeping its factorisation
//! structure.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};

use crate::evaluate::{Instance, HUMAN};

pub(crate) struct LpRelaxation {
    solver: DefaultSolver<f64>,
    /// Row of the constraint `y[i][o] ≤ ub`.
    ub_row: Vec<Vec<usize>>,
    b: Vec<f64>,
}

impl LpRelaxation {
    /// Builds the relaxation of a linear instance, or `None` if clarabel refuses the data.
    pub fn new(inst: &Instance) -> Option<LpRelaxation> {
        debug_assert!(!inst.robust, "the LP is built for a linearised instance");
        let mut n = 0;
        let mut y_col = Vec::with_capacity(inst.len());
        for opts in &inst.options {
            y_col.push((n..n + opts.len()).collect::<Vec<_>>());
            n += opts.len();
        }
        let t = n;
        n += 1;

        let (mut rows, mut cols, mut vals, mut b) =
            (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        let mut row = 0;
        let mut push = |r: usize, c: usize, v: f64| {
            rows.push(r);
            cols.push(c);
            vals.push(v);
        };
        // Each action is assigned in full.
        for ys in &y_col {
            for &c in ys {
                push(row, c, 1.0);
            }
            b.push(1.0);
            row += 1;
        }
        let equalities = row;
        // Every agent's load is at most t.
        for agent in 0..inst.agents {
            for (i, opts) in inst.options.iter().enumerate() {
                for (o, &(a, d)) in opts.iter().enumerate() {
                    if a == agent {
                        push(row, y_col[i][o], d);
                    }
                }
            }
            push(row, t, -1.0);
            b.push(if agent == HUMAN { -inst.t0 } else { 0.0 });
            row += 1;
        }
        // 0 ≤ y ≤ ub.
        let mut ub_row = Vec::with_capacity(y_col.len());
        for ys in &y_col {
            let mut rows_of = Vec::with_capacity(ys.len());
            for &c in ys {
                push(row, c, -1.0);
                b.push(0.0);
                push(row + 1, c, 1.0);
                b.push(1.0);
                rows_of.push(row + 1);
                row += 2;
            }
            ub_row.push(rows_of);
        }

        let a = CscMatrix::new_from_triplets(row, n, rows, cols, vals);
        let p = CscMatrix::zeros((n, n));
        let mut q = vec![0.0; n];
        q[t] = 1.0;
        let cones = [
            SupportedConeT::ZeroConeT(equalities),
            SupportedConeT::NonnegativeConeT(row - equalities),
        ];
        let settings = DefaultSettingsBuilder::default()
            .verbose(false)
            .presolve_enable(false)
            .input_sparse_dropzeros(false)
            .max_iter(100)
            .build()
            .ok()?;
        let solver = DefaultSolver::new(&p, &q, &a, &b, &cones, settings).ok()?;
        Some(LpRelaxation { solver, ub_row, b })
    }

    /// The relaxation's optimum with the actions of `choice` fixed to their agents. `None` when
    /// clarabel does not report a solution it is sure of.
    pub fn solve(&mut self, choice: &[Option<usize>]) -> Option<f64> {
        for (i, c) in choice.iter().enumerate() {
            for (o, &r) in self.ub_row[i].iter().enumerate() {
                self.b[r] = if c.is_none_or(|c| c == o) { 1.0 } else { 0.0 };
            }
        }
        self.solver.update_b(&self.b).ok()?;
        self.solver.solve();
        let solution = &self.solver.solution;
        if solution.status != SolverStatus::Solved {
            return None;
        }
        Some(solution.obj_val)
    }
}
