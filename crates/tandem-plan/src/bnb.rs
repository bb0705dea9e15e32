//! Exact branch-and-bound.
//!
//! The robust problem is first split into linear ones, one per shift s (see
//! `Instance::linearised`): the robust optimum is the smallest of their optima. In baseline mode
//! and in the box regime there is a single one (s = 0). The linear problems share one
//! incumbent, always evaluated exactly with the robust margin, and are searched in the order
//! of their root bounds, so most are closed at the root.
//!
//! Each is searched depth-first; a node is bounded by the cheapest test that can prune it:
//!
//! 1. the combinatorial bound (each agent's load so far, each open action on its cheapest
//!    agent, the total work spread evenly);
//! 2. with one robot, the LP relaxation's optimum in closed form (`lagrange::sweep_one_robot`);
//!    with several robots, the Lagrangian bound from the parent's LP duals, then the LP
//!    relaxation solved by clarabel.
//!
//! Every relaxation also suggests an assignment (its rounding), evaluated exactly as a
//! candidate incumbent. Branching fixes the action the relaxation splits between agents.

use std::time::{Duration, Instant};

use crate::evaluate::{agent_of, Instance};
use crate::lagrange;
use crate::lp::LpRelaxation;
use crate::problem::{Allocation, Problem};

/// Limits of a search.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SolveOptions {
    /// Nodes after which the search stops and returns its incumbent with `optimal: false`.
    pub max_nodes: usize,
    /// Wall time after which the search stops the same way (none: no limit).
    pub time_limit: Option<Duration>,
    /// Whether to use LP and Lagrangian bounds (off: combinatorial bounds only, still exact).
    pub lp_bounds: bool,
    /// Whether to prune the symmetric copies of interchangeable robots and of interchangeable
    /// actions (off: every copy is
    /// searched; still exact, for comparison).
    pub symmetry_breaking: bool,
}

impl Default for SolveOptions {
    fn default() -> Self {
        SolveOptions {
            max_nodes: 1_000_000,
            time_limit: None,
            lp_bounds: true,
            symmetry_breaking: true,
        }
    }
}

/// The search looks at the clock this often (nodes).
const CLOCK_EVERY: usize = 256;

/// Solves the allocation exactly with the default options.
pub fn solve(problem: &Problem) -> Allocation {
    solve_with(problem, SolveOptions::default())
}

/// Solves the allocation, exactly unless a limit is reached: then `optimal` is false, the best
/// assignment found is returned, and `bound_s` is a proven lower bound on the optimum — the
/// smaller of the incumbent and the root bounds of the linear problems not searched to the end
/// (the robust optimum is the least of their optima).
pub fn solve_with(problem: &Problem, options: SolveOptions) -> Allocation {
    let deadline = options.time_limit.map(|d| Instant::now() + d);
    let exact = Instance::new(problem);
    let mut incumbent = Incumbent {
        exact: &exact,
        best: Vec::new(),
        best_t: f64::INFINITY,
        scratch: Scratch::default(),
    };
    incumbent.offer(greedy(&exact));

    // Root bounds first, then the linear problems from the most promising.
    let mut subproblems: Vec<(f64, Instance)> = exact
        .shifts()
        .into_iter()
        .map(|s| {
            let linear = exact.linearised(s);
            let mut root = Search::new(&linear, options);
            (root.root_bound(), linear)
        })
        .collect();
    subproblems.sort_by(|a, b| a.0.total_cmp(&b.0));

    let (mut nodes, mut lp_solves) = (0, 0);
    // The root bound of the first linear problem left unfinished, if any.
    let mut unfinished: Option<f64> = None;
    for (root_bound, linear) in &subproblems {
        if incumbent.prunes(*root_bound) {
            continue;
        }
        let mut search = Search::new(linear, options);
        search.max_nodes = options.max_nodes.saturating_sub(nodes);
        search.deadline = deadline;
        search.node(&mut incumbent, None);
        nodes += search.nodes;
        lp_solves += search.lp_solves;
        if search.aborted {
            // Sorted by root bound: this one's is the least of those left.
            unfinished = Some(*root_bound);
            break;
        }
    }
    let bound_s = unfinished.map_or(incumbent.best_t, |b| b.min(incumbent.best_t));
    Allocation {
        assignment: incumbent
            .best
            .iter()
            .enumerate()
            .map(|(i, c)| agent_of(exact.options[i][*c].0))
            .collect(),
        makespan_s: incumbent.best_t,
        optimal: unfinished.is_none(),
        bound_s,
        nodes,
        lp_solves,
    }
}

/// Bounds within this relative distance of the incumbent prune: the solution is optimal to
/// 1e-6 relative, well above clarabel's 1e-8 gap.
const REL_TOL: f64 = 1e-6;

#[derive(Default)]
struct Scratch {
    choice: Vec<Option<usize>>,
    loads: Vec<f64>,
    margin: Vec<f64>,
}

/// The best assignment so far, judged on the exact (robust) makespan.
struct Incumbent<'a> {
    exact: &'a Instance,
    best: Vec<usize>,
    best_t: f64,
    scratch: Scratch,
}

impl Incumbent<'_> {
    /// Evaluates a full assignment exactly and keeps it if strictly better.
    fn offer(&mut self, full: Vec<usize>) {
        let s = &mut self.scratch;
        s.choice.clear();
        s.choice.extend(full.iter().map(|c| Some(*c)));
        let t = self.exact.makespan(&s.choice, &mut s.loads, &mut s.margin);
        // Only a real improvement replaces the incumbent, so ties keep the first found.
        if t < self.best_t * (1.0 - 1e-12) {
            self.best_t = t;
            self.best = full;
        }
    }

    fn prunes(&self, bound: f64) -> bool {
        bound >= self.best_t - REL_TOL * self.best_t.abs().max(1e-9)
    }
}

/// The depth-first search of one linear problem.
struct Search<'a> {
    linear: &'a Instance,
    relax: bool,
    /// Built on first use; only problems with several robots need it.
    lp: Option<Option<LpRelaxation>>,
    /// The partial assignment of the current node (an index into `options[i]`).
    choice: Vec<Option<usize>>,
    nodes: usize,
    lp_solves: usize,
    max_nodes: usize,
    deadline: Option<Instant>,
    aborted: bool,
    /// Interchangeable robots (agent indices a < b), and interchangeable actions (i < j),
    /// whose symmetric copies are pruned.
    twins: Vec<(usize, usize)>,
    identical: Vec<(usize, usize)>,
    loads: Vec<f64>,
    scratch: Vec<f64>,
    rounded: Vec<usize>,
}

/// How to go on below a node.
enum Branch {
    /// Nothing left to explore.
    Closed,
    /// Fix this action, trying its options in this order; children bound with these duals.
    On(usize, Vec<usize>, Option<Vec<f64>>),
    /// No guidance from a relaxation.
    Unguided,
}

impl<'a> Search<'a> {
    fn new(linear: &'a Instance, options: SolveOptions) -> Self {
        Search {
            linear,
            relax: options.lp_bounds,
            lp: None,
            choice: vec![None; linear.len()],
            nodes: 0,
            lp_solves: 0,
            max_nodes: options.max_nodes,
            deadline: None,
            aborted: false,
            twins: if options.symmetry_breaking {
                linear.twin_robots()
            } else {
                Vec::new()
            },
            identical: if options.symmetry_breaking {
                linear.identical_actions()
            } else {
                Vec::new()
            },
            loads: Vec::new(),
            scratch: Vec::new(),
            rounded: Vec::new(),
        }
    }

    /// Whether the partial assignment can no longer be the canonical one of its class:
    /// for twin robots a < b, the first action (by index) of a must come before the first of
    /// b; for interchangeable actions i < j, i's agent index may not exceed j's. Every
    /// assignment has a canonical copy just as good (relabel the twins, then sort each group
    /// of interchangeable actions by agent, which only moves a lower index earlier and so keeps
    /// the twins' order), so pruning the others keeps the search exact.
    fn breaks_symmetry(&self) -> bool {
        let agent_of = |i: usize| self.choice[i].map(|c| self.linear.options[i][c].0);
        let unsorted = self
            .identical
            .iter()
            .any(|&(i, j)| matches!((agent_of(i), agent_of(j)), (Some(a), Some(b)) if a > b));
        unsorted
            || self.twins.iter().any(|&(a, b)| {
                let Some(first_b) = (0..self.linear.len()).find(|&i| agent_of(i) == Some(b)) else {
                    return false;
                };
                // a had, or can still get, an action before b's first.
                !(0..first_b).any(|i| match agent_of(i) {
                    Some(x) => x == a,
                    None => self.linear.options[i].iter().any(|o| o.0 == a),
                })
            })
    }

    /// A lower bound on the whole linear problem, cheap enough to rank the shifts by.
    fn root_bound(&mut self) -> f64 {
        let combinatorial = self.combinatorial_bound();
        if self.relax && self.linear.agents == 2 {
            let sweep = lagrange::sweep_one_robot(self.linear, &self.choice, &mut self.rounded);
            return combinatorial.max(sweep.bound);
        }
        combinatorial
    }

    /// Each agent's load so far; each open action added to its cheapest agent; the total
    /// work spread evenly over the agents.
    fn combinatorial_bound(&mut self) -> f64 {
        self.linear
            .loads(&self.choice, &mut self.loads, &mut self.scratch);
        let mut bound = self.loads.iter().copied().fold(0.0, f64::max);
        let mut total: f64 = self.loads.iter().sum();
        for (i, c) in self.choice.iter().enumerate() {
            if c.is_none() {
                let (mut finish, mut work) = (f64::INFINITY, f64::INFINITY);
                for &(a, d) in &self.linear.options[i] {
                    finish = finish.min(self.loads[a] + d);
                    work = work.min(d);
                }
                bound = bound.max(finish);
                total += work;
            }
        }
        bound.max(total / self.linear.agents as f64)
    }

    fn node(&mut self, incumbent: &mut Incumbent, duals: Option<&[f64]>) {
        self.nodes += 1;
        let late = self.nodes.is_multiple_of(CLOCK_EVERY)
            && self.deadline.is_some_and(|d| Instant::now() >= d);
        if self.nodes > self.max_nodes || late || self.aborted {
            self.aborted = true;
            return;
        }
        if self.breaks_symmetry() {
            return;
        }
        let open: Vec<usize> = (0..self.linear.len())
            .filter(|&i| self.choice[i].is_none())
            .collect();
        if open.is_empty() {
            incumbent.offer(self.choice.iter().map(|c| c.unwrap_or(0)).collect());
            return;
        }
        if incumbent.prunes(self.combinatorial_bound()) {
            return;
        }
        let branch = if self.relax {
            self.relaxation(incumbent, duals)
        } else {
            Branch::Unguided
        };
        let (i, order, child_duals) = match branch {
            Branch::Closed => return,
            Branch::On(i, order, d) => (i, order, d),
            Branch::Unguided => {
                // The open action with the longest duration, its fastest agent first.
                let opts = &self.linear.options;
                let longest = |i: usize| opts[i].iter().map(|o| o.1).fold(0.0, f64::max);
                let i = open
                    .iter()
                    .copied()
                    .max_by(|a, b| longest(*a).total_cmp(&longest(*b)))
                    .unwrap_or(open[0]);
                let mut order: Vec<usize> = (0..opts[i].len()).collect();
                order.sort_by(|a, b| opts[i][*a].1.total_cmp(&opts[i][*b].1));
                (i, order, None)
            }
        };
        let duals = child_duals.as_deref().or(duals);
        for o in order {
            self.choice[i] = Some(o);
            self.node(incumbent, duals);
            self.choice[i] = None;
            if self.aborted {
                return;
            }
        }
    }

    fn relaxation(&mut self, incumbent: &mut Incumbent, duals: Option<&[f64]>) -> Branch {
        if self.linear.agents == 2 {
            let sweep = lagrange::sweep_one_robot(self.linear, &self.choice, &mut self.rounded);
            incumbent.offer(self.rounded.clone());
            if let Some(c) = sweep.critical {
                let mut other = self.rounded.clone();
                other[c] = 1;
                incumbent.offer(other);
            }
            return match sweep.critical {
                _ if incumbent.prunes(sweep.bound) => Branch::Closed,
                // No split action, yet the rounding (offered above) did not reach the bound:
                // closing here would not be justified, so branch without guidance.
                None => Branch::Unguided,
                Some(c) => Branch::On(c, vec![0, 1], None),
            };
        }
        if let Some(lambda) = duals {
            if incumbent.prunes(lagrange::bound(self.linear, &self.choice, lambda)) {
                return Branch::Closed;
            }
        }
        self.lp_relaxation(incumbent)
    }

    fn lp_relaxation(&mut self, incumbent: &mut Incumbent) -> Branch {
        let linear = self.linear;
        let Some(lp) = self
            .lp
            .get_or_insert_with(|| LpRelaxation::new(linear))
            .as_mut()
        else {
            return Branch::Unguided;
        };
        self.lp_solves += 1;
        let Some(sol) = lp.solve(&self.choice) else {
            return Branch::Unguided;
        };
        let mut rounded = Vec::with_capacity(linear.len());
        let mut split: (f64, Option<(usize, Vec<usize>)>) = (1e-6, None);
        for (i, c) in self.choice.iter().enumerate() {
            let o = match *c {
                Some(o) => o,
                None => {
                    let shares: Vec<f64> = (0..linear.options[i].len())
                        .map(|o| sol.share(i, o))
                        .collect();
                    let mut order: Vec<usize> = (0..shares.len()).collect();
                    order.sort_by(|a, b| shares[*b].total_cmp(&shares[*a]));
                    let fraction = 1.0 - shares[order[0]];
                    let top = order[0];
                    if fraction > split.0 {
                        split = (fraction, Some((i, order)));
                    }
                    top
                }
            };
            rounded.push(o);
        }
        let (bound, duals) = (sol.bound, sol.load_duals());
        incumbent.offer(rounded);
        match split.1 {
            _ if incumbent.prunes(bound) => Branch::Closed,
            // Every share within 1e-6 of integral, yet the rounding (offered above) did not
            // reach the bound (an interior-point optimum is not exact): closing here would not
            // be justified, so branch without guidance.
            None => Branch::Unguided,
            Some((i, order)) => Branch::On(i, order, Some(duals)),
        }
    }
}

/// A first incumbent: actions longest first, each to the agent that keeps the makespan
/// lowest, then single moves while they help.
fn greedy(inst: &Instance) -> Vec<usize> {
    let k = inst.len();
    let longest = |i: usize| inst.options[i].iter().map(|o| o.1).fold(0.0, f64::max);
    let mut order: Vec<usize> = (0..k).collect();
    order.sort_by(|a, b| longest(*b).total_cmp(&longest(*a)));
    let mut choice: Vec<Option<usize>> = vec![None; k];
    let (mut loads, mut scratch) = (Vec::new(), Vec::new());
    for &i in &order {
        let mut best = (f64::INFINITY, 0);
        for o in 0..inst.options[i].len() {
            choice[i] = Some(o);
            let t = inst.makespan(&choice, &mut loads, &mut scratch);
            if t < best.0 {
                best = (t, o);
            }
        }
        choice[i] = Some(best.1);
    }
    let mut current = inst.makespan(&choice, &mut loads, &mut scratch);
    // Each accepted move lowers the makespan; the pass count bounds the loop regardless.
    for _ in 0..4 * k {
        let mut improved = false;
        for i in 0..k {
            let keep = choice[i];
            for o in 0..inst.options[i].len() {
                choice[i] = Some(o);
                let t = inst.makespan(&choice, &mut loads, &mut scratch);
                if t < current * (1.0 - 1e-12) {
                    current = t;
                    improved = true;
                    break;
                }
                choice[i] = keep;
            }
        }
        if !improved {
            break;
        }
    }
    choice.into_iter().map(|c| c.unwrap_or(0)).collect()
}
