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
//!    branching fixes the action the LP splits between the agents;
//! 3. with several robots, the Lagrangian bound climbed from the parent's weights
//!    (`ascent`), over the options that can still beat the incumbent, with each agent's
//!    unusable room charged and reduced-cost fixing; branching fixes the open action with the
//!    fewest options left, then the longest, its cheapest weighted option first. Empty
//!    twin robots are not tried after the first of them.
//!
//! Every relaxation also suggests an assignment (its rounding), evaluated exactly as a
//! candidate incumbent. Every bound is the value of its own weights, so it proves what it
//! prunes whatever the accuracy of the climb.

use std::time::{Duration, Instant};

use crate::ascent::{self, Ascent};
use crate::evaluate::{agent_of, Instance, HUMAN};
use crate::knapsack;
use crate::lagrange;
use crate::problem::{Allocation, Problem};

/// Limits of a search.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SolveOptions {
    /// Nodes after which the search stops and returns its incumbent with `optimal: false`.
    pub max_nodes: usize,
    /// Wall time after which the search stops the same way (none: no limit).
    pub time_limit: Option<Duration>,
    /// Whether to use LP and Lagrangian bounds (off: combinatorial bounds only, still exact).
    pub lp_bounds: bool,
    /// The relative gap within which an assignment counts as optimal: the search prunes what
    /// cannot beat the incumbent by more than this fraction.
    pub relative_gap: f64,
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
            relative_gap: DEFAULT_GAP,
            symmetry_breaking: true,
        }
    }
}

/// Candidates within this fraction of the incumbent (or better) are polished by local search.
const POLISH_WITHIN: f64 = 2e-3;
/// Passes of the local search at most.
const POLISH_PASSES: usize = 20;

/// Nodes with at most this many actions fixed offer the human's knapsack as a candidate.
const KNAPSACK_CANDIDATES: usize = 2;

/// Rounds of reduced-cost fixing and re-climbing per node.
const FIXING_ROUNDS: usize = 4;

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
        gap: options.relative_gap.max(0.0),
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

    let (mut nodes, mut lagrangian_bounds) = (0, 0);
    // A bound on what the search left unexplored, if it stopped early.
    let mut unfinished: Option<f64> = None;
    for (p, (root_bound, linear)) in subproblems.iter().enumerate() {
        if incumbent.prunes(*root_bound) {
            continue;
        }
        let mut search = Search::new(linear, options);
        search.max_nodes = options.max_nodes.saturating_sub(nodes);
        search.deadline = deadline;
        search.node(&mut incumbent, None);
        nodes += search.nodes;
        lagrangian_bounds += search.lagrangian_bounds;
        if search.aborted {
            // Below this problem: its nodes left open, none below its root bound. The problems
            // not searched: sorted by root bound, the next one's is the least.
            let here = root_bound.max(search.frontier.min(incumbent.best_t));
            let next = subproblems.get(p + 1).map_or(f64::INFINITY, |n| n.0);
            unfinished = Some(here.min(next));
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
        lagrangian_bounds,
    }
}

/// The default relative optimality gap: far below anything a duration estimate can resolve
/// (20 µs on a 20 s horizon), and well above floating-point noise in the loads.
pub const DEFAULT_GAP: f64 = 1e-6;

#[derive(Default)]
struct Scratch {
    choice: Vec<Option<usize>>,
    loads: Vec<f64>,
    margin: Vec<f64>,
}

/// The best assignment so far, judged on the exact (robust) makespan.
struct Incumbent<'a> {
    exact: &'a Instance,
    /// The relative optimality gap.
    gap: f64,
    best: Vec<usize>,
    best_t: f64,
    scratch: Scratch,
}

impl Incumbent<'_> {
    /// Evaluates a full assignment exactly and keeps it if strictly better. With several
    /// robots, one that comes close is polished by local search first (with one, the sweep's
    /// two roundings find good candidates and polishing measured slower).
    fn offer(&mut self, full: Vec<usize>) {
        let s = &mut self.scratch;
        s.choice.clear();
        s.choice.extend(full.iter().map(|c| Some(*c)));
        let t = self.exact.makespan(&s.choice, &mut s.loads, &mut s.margin);
        if self.exact.agents > 2 && t < self.best_t * (1.0 + POLISH_WITHIN) {
            let (t, polished) = self.polish(&full);
            self.keep(t, polished);
        }
        self.keep(t, full);
    }

    /// Only a real improvement replaces the incumbent, so ties keep the first found.
    fn keep(&mut self, t: f64, full: Vec<usize>) {
        if t < self.best_t * (1.0 - 1e-12) {
            self.best_t = t;
            self.best = full;
        }
    }

    /// Local search from a full assignment: an action moved to another agent, or two actions
    /// of different agents swapped, whenever that lowers the makespan, or keeps it and evens
    /// out the loads (the sum of their squares falls), which gets off the plateaus of a
    /// makespan. Returns the makespan and the assignment reached.
    fn polish(&mut self, full: &[usize]) -> (f64, Vec<usize>) {
        let exact = self.exact;
        let s = &mut self.scratch;
        s.choice.clear();
        s.choice.extend(full.iter().map(|c| Some(*c)));
        let mut score = |choice: &[Option<usize>]| {
            exact.loads(choice, &mut s.loads, &mut s.margin);
            let max = s.loads.iter().copied().fold(0.0, f64::max);
            (max, s.loads.iter().map(|l| l * l).sum::<f64>())
        };
        let better = |a: (f64, f64), b: (f64, f64)| {
            a.0 < b.0 * (1.0 - 1e-12) || (a.0 <= b.0 && a.1 < b.1 * (1.0 - 1e-12))
        };
        let mut choice = s.choice.clone();
        let mut best = score(&choice);
        let agent = |choice: &[Option<usize>], i: usize| exact.options[i][choice[i].unwrap_or(0)].0;
        for _ in 0..POLISH_PASSES {
            let before = best;
            for i in 0..exact.len() {
                for o in 0..exact.options[i].len() {
                    let keep = choice[i];
                    choice[i] = Some(o);
                    let trial = score(&choice);
                    if better(trial, best) {
                        best = trial;
                    } else {
                        choice[i] = keep;
                    }
                }
            }
            for i in 0..exact.len() {
                for j in i + 1..exact.len() {
                    let (ai, aj) = (agent(&choice, i), agent(&choice, j));
                    if ai == aj {
                        continue;
                    }
                    let (Some(oi), Some(oj)) = (
                        exact.options[i].iter().position(|o| o.0 == aj),
                        exact.options[j].iter().position(|o| o.0 == ai),
                    ) else {
                        continue;
                    };
                    let keep = (choice[i], choice[j]);
                    (choice[i], choice[j]) = (Some(oi), Some(oj));
                    let trial = score(&choice);
                    if better(trial, best) {
                        best = trial;
                    } else {
                        (choice[i], choice[j]) = keep;
                    }
                }
            }
            if !better(best, before) {
                break;
            }
        }
        (best.0, choice.iter().map(|c| c.unwrap_or(0)).collect())
    }

    /// The makespan a completion must stay below to improve on the incumbent.
    fn cutoff(&self) -> f64 {
        self.best_t - self.gap * self.best_t.abs().max(1e-9)
    }

    fn prunes(&self, bound: f64) -> bool {
        bound >= self.cutoff()
    }
}

/// The depth-first search of one linear problem.
struct Search<'a> {
    linear: &'a Instance,
    relax: bool,
    /// The partial assignment of the current node (an index into `options[i]`).
    choice: Vec<Option<usize>>,
    nodes: usize,
    lagrangian_bounds: usize,
    /// The bound of the node being expanded, and the least bound of the nodes left
    /// unexplored when the search stopped early.
    node_bound: f64,
    frontier: f64,
    max_nodes: usize,
    deadline: Option<Instant>,
    aborted: bool,
    /// Interchangeable robots (agent indices a < b), and interchangeable actions (i < j),
    /// whose symmetric copies are pruned.
    twins: Vec<(usize, usize)>,
    identical: Vec<(usize, usize)>,
    /// The order of the agents in which interchangeable actions are sorted: agents in index
    /// order, except that each group of twins is kept together.
    rank: Vec<usize>,
    loads: Vec<f64>,
    scratch: Vec<f64>,
    rounded: Vec<usize>,
    view: ascent::Node,
    ascent: Ascent,
    pick: Vec<usize>,
    items: Vec<(f64, f64, usize)>,
    taken: Vec<usize>,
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
            choice: vec![None; linear.len()],
            nodes: 0,
            lagrangian_bounds: 0,
            node_bound: f64::NEG_INFINITY,
            frontier: f64::INFINITY,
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
            rank: twin_ranks(linear.agents, &linear.twin_robots()),
            loads: Vec::new(),
            scratch: Vec::new(),
            rounded: Vec::new(),
            view: ascent::Node::default(),
            ascent: Ascent::new(linear.agents, &linear.twin_robots()),
            pick: Vec::new(),
            items: Vec::new(),
            taken: Vec::new(),
        }
    }

    /// Whether the partial assignment can no longer be the canonical one of its class: for
    /// interchangeable actions i < j, i's agent may not rank after j's (see [`Search::rank`]).
    fn breaks_symmetry(&self) -> bool {
        let rank_of = |i: usize| self.choice[i].map(|c| self.rank[self.linear.options[i][c].0]);
        self.identical
            .iter()
            .any(|&(i, j)| matches!((rank_of(i), rank_of(j)), (Some(a), Some(b)) if a > b))
    }

    /// Whether giving the branched action to `agent` is the mirror image of giving it to a
    /// twin: both have nothing yet and the twin comes first. Swapping two empty twins maps
    /// the one subtree onto the other with the same makespans. Combined with the order of
    /// interchangeable actions this stays exact because the search branches on the
    /// lowest-index open action of such a group first and twins rank next to each other: the
    /// swapped assignment, its groups sorted again, still gives the branched action the
    /// first twin and agrees with everything fixed above.
    fn mirrors_a_twin(&self, agent: usize) -> bool {
        let empty = |a: usize| {
            (0..self.linear.len())
                .all(|i| self.choice[i].is_none_or(|c| self.linear.options[i][c].0 != a))
        };
        self.twins
            .iter()
            .any(|&(a, b)| b == agent && empty(a) && empty(b))
    }

    /// A lower bound on the whole linear problem, cheap enough to rank the shifts by.
    fn root_bound(&mut self) -> f64 {
        let combinatorial = self.combinatorial_bound();
        if self.relax && self.linear.agents == 2 {
            let sweep = lagrange::sweep_one_robot(self.linear, &self.choice, &mut self.rounded);
            return combinatorial.max(sweep.bound);
        }
        if self.relax && self.fill_view(f64::INFINITY) {
            let mut lambda = vec![1.0 / self.linear.agents as f64; self.linear.agents];
            let ascent = self.ascent.climb(&self.view, &mut lambda, f64::INFINITY);
            return combinatorial.max(ascent);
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
        self.node_bound = self.combinatorial_bound();
        if incumbent.prunes(self.node_bound) {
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
                let i = first_max(open.iter().copied(), longest).unwrap_or(open[0]);
                let mut order: Vec<usize> = (0..opts[i].len()).collect();
                order.sort_by(|a, b| opts[i][*a].1.total_cmp(&opts[i][*b].1));
                (i, order, None)
            }
        };
        let duals = child_duals.as_deref().or(duals);
        let bound_here = self.node_bound;
        for o in order {
            if self.mirrors_a_twin(self.linear.options[i][o].0) {
                continue;
            }
            self.choice[i] = Some(o);
            self.node(incumbent, duals);
            self.choice[i] = None;
            if self.aborted {
                // What is left below this node is bounded by this node's bound.
                self.frontier = self.frontier.min(bound_here);
                return;
            }
        }
    }

    fn relaxation(&mut self, incumbent: &mut Incumbent, duals: Option<&[f64]>) -> Branch {
        if self.linear.agents == 2 {
            let sweep = lagrange::sweep_one_robot(self.linear, &self.choice, &mut self.rounded);
            incumbent.offer(self.rounded.clone());
            self.node_bound = self.node_bound.max(sweep.bound);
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
        self.lagrangian(incumbent, duals)
    }

    /// The node's Lagrangian bound climbed from the parent's weights, over the options that
    /// can still improve on the incumbent; the assignment its weights suggest as a candidate;
    /// branching on the longest open action, cheapest weighted option first.
    fn lagrangian(&mut self, incumbent: &mut Incumbent, duals: Option<&[f64]>) -> Branch {
        let linear = self.linear;
        let cutoff = incumbent.cutoff();
        if !self.fill_view(cutoff) {
            // Some action cannot go anywhere without the makespan reaching the incumbent's.
            return Branch::Closed;
        }
        self.view.charge_waste(cutoff, &mut self.scratch);
        let mut lambda = match duals {
            Some(l) => l.to_vec(),
            None => vec![1.0 / linear.agents as f64; linear.agents],
        };
        self.lagrangian_bounds += 1;
        let mut bound = self.ascent.climb(&self.view, &mut lambda, cutoff);
        // Drop the options the bound rules out, and climb again while that helps.
        for _ in 0..FIXING_ROUNDS {
            if incumbent.prunes(bound) {
                return Branch::Closed;
            }
            match self.view.drop_costly(&lambda, bound, cutoff) {
                None => return Branch::Closed,
                Some(false) => break,
                Some(true) => bound = self.ascent.climb(&self.view, &mut lambda, cutoff),
            }
        }
        if incumbent.prunes(bound) {
            return Branch::Closed;
        }
        // The human cannot take a fraction of an action. (The robots' knapsacks, tried too,
        // pruned next to nothing more on the hardest instances and cost a third more time.)
        if knapsack::prunes(
            &self.view,
            &lambda,
            HUMAN,
            cutoff,
            &mut self.items,
            &mut self.taken,
        ) {
            return Branch::Closed;
        }
        if !self.taken.is_empty() && self.choice.iter().flatten().count() <= KNAPSACK_CANDIDATES {
            incumbent.offer(self.knapsack_candidate());
        }
        // With the loads as they are (not charged), the weights bound every completion below
        // the cutoff; the others are above it.
        let charged: f64 = (0..linear.agents)
            .map(|a| lambda[a] * (self.view.loads[a] - self.loads[a]))
            .sum();
        self.node_bound = self.node_bound.max((bound - charged).min(cutoff));
        // The weights' assignment as a candidate.
        self.view.argmin(&lambda, &mut self.pick);
        let mut rounded: Vec<usize> = self.choice.iter().map(|c| c.unwrap_or(0)).collect();
        for (g, (&i, &p)) in self.view.actions.iter().zip(&self.pick).enumerate() {
            let agent = self.view.options[self.view.starts[g] + p].0;
            rounded[i] = option_of(&linear.options[i], agent);
        }
        // (The bound was tested against this cutoff; if the candidate improves on the
        // incumbent, the children test against the new one.)
        incumbent.offer(rounded);
        // Branch on the open action with the longest fastest option (forced ones first).
        let g = first_max(0..self.view.actions.len(), |g| self.branch_key(g)).unwrap_or(0);
        let i = self.view.actions[g];
        let group = &self.view.options[self.view.starts[g]..self.view.starts[g + 1]];
        let mut order: Vec<(f64, usize)> = group
            .iter()
            .map(|&(a, d)| (lambda[a] * d, option_of(&linear.options[i], a)))
            .collect();
        order.sort_by(|x, y| x.0.total_cmp(&y.0));
        Branch::On(i, order.into_iter().map(|o| o.1).collect(), Some(lambda))
    }

    /// A full assignment from the human's knapsack: the open actions of its set to the human,
    /// the others longest first each to the robot that can do it and is least loaded.
    fn knapsack_candidate(&mut self) -> Vec<usize> {
        let linear = self.linear;
        let mut full: Vec<usize> = self.choice.iter().map(|c| c.unwrap_or(0)).collect();
        let mut to_robots = Vec::new();
        for (g, &i) in self.view.actions.iter().enumerate() {
            if self.taken.contains(&g) {
                full[i] = option_of(&linear.options[i], HUMAN);
            } else {
                to_robots.push(i);
            }
        }
        let longest = |i: &usize| {
            linear.options[*i]
                .iter()
                .filter(|o| o.0 != HUMAN)
                .map(|o| o.1)
                .fold(0.0, f64::max)
        };
        to_robots.sort_by(|x, y| longest(y).total_cmp(&longest(x)));
        let mut loads: Vec<f64> = self.loads.clone();
        for &i in &to_robots {
            let best = linear.options[i]
                .iter()
                .filter(|o| o.0 != HUMAN)
                .min_by(|x, y| (loads[x.0] + x.1).total_cmp(&(loads[y.0] + y.1)));
            if let Some(&(a, d)) = best {
                full[i] = option_of(&linear.options[i], a);
                loads[a] += d;
            }
        }
        full
    }

    /// The open part of the node for the ascent, keeping only the options that leave their
    /// agent below `cutoff`; false if some open action has none left.
    fn fill_view(&mut self, cutoff: f64) -> bool {
        let linear = self.linear;
        linear.loads(&self.choice, &mut self.loads, &mut self.scratch);
        self.view.clear(&self.loads);
        for (i, c) in self.choice.iter().enumerate() {
            if c.is_some() {
                continue;
            }
            let before = self.view.options.len();
            for &(a, d) in &linear.options[i] {
                if self.loads[a] + d < cutoff {
                    self.view.options.push((a, d));
                }
            }
            if self.view.options.len() == before {
                return false;
            }
            self.view.close_group(i);
        }
        true
    }

    /// Which open group to branch on: the fewest options left first, then the one whose
    /// fastest option is longest.
    fn branch_key(&self, g: usize) -> f64 {
        let group = &self.view.options[self.view.starts[g]..self.view.starts[g + 1]];
        let fastest = group.iter().map(|o| o.1).fold(f64::INFINITY, f64::min);
        -1e6 * group.len() as f64 + fastest
    }
}

/// The first item with the largest key (so the lowest-index of interchangeable actions).
fn first_max(items: impl Iterator<Item = usize>, key: impl Fn(usize) -> f64) -> Option<usize> {
    let mut best: Option<(usize, f64)> = None;
    for item in items {
        let k = key(item);
        if best.is_none_or(|(_, b)| k > b) {
            best = Some((item, k));
        }
    }
    best.map(|b| b.0)
}

/// Ranks of the agents: the human first, then the robots in index order, each followed at once
/// by its twins (given as chains of pairs a < b).
fn twin_ranks(agents: usize, twins: &[(usize, usize)]) -> Vec<usize> {
    let mut rank = vec![usize::MAX; agents];
    let mut next = 0;
    for a in 0..agents {
        let mut member = Some(a);
        while let Some(m) = member.filter(|m| rank[*m] == usize::MAX) {
            rank[m] = next;
            next += 1;
            member = twins.iter().find(|t| t.0 == m).map(|t| t.1);
        }
    }
    rank
}

/// The index in `options` of `agent`'s option (every agent appears once per action).
fn option_of(options: &[(usize, f64)], agent: usize) -> usize {
    options.iter().position(|o| o.0 == agent).unwrap_or(0)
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
