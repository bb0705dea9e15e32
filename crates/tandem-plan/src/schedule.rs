//! Past the horizon: the whole remaining task as a scheduling problem.
//!
//! The allocation of [`crate::solve`] sees only the enabled actions and balances loads. Here
//! every action still to do is a job: it may need others to end first (`after`, the task's
//! sequences), may not overlap the jobs it conflicts with (a shared object), and takes one
//! agent, who does one job at a time. Jobs already started (`under_way`) come first on their
//! agent, from time 0, for what remains of them.
//!
//! A schedule is an assignment and a dispatch order (a list): each job starts when its agent is
//! free, the jobs it follows have ended and every earlier-listed job it conflicts with has
//! ended. Every feasible order of the jobs on their agents and of the conflicting pairs is the
//! list of some topological order, so searching lists is exact.
//!
//! **Robust value.** With the order fixed, the makespan is the longest path through the jobs.
//! Its worst case over the budget set `Z = {‖ξ‖∞ ≤ 1, ‖ξ‖₁ ≤ γ}` (the human's durations
//! `t̄ + σ ξ`, `γ = √(2 ln(1/ε) L)` unless given, L the jobs the human can do) is the largest, over paths, of
//! the path's nominal length plus its ⌊γ⌋ largest σ and the fraction γ − ⌊γ⌋ of the next. It is
//! computed exactly by one pass in list order that carries, per job, its end for every
//! number of full deviations used so far (0..=⌊γ⌋) and whether the fractional one is used.
//! When γ ≥ L every σ counts in full: the durations are `t̄ + σ` and one number per job
//! suffices. With no precedence and no conflicts the value is the allocation's makespan
//! (the human's worst-case load or a robot's load).
//!
//! **Search.** Depth-first over lists, the candidates of a node tried earliest end first; the
//! first leaf is the greedy schedule. A node is pruned by a bound on every completion: the
//! partial schedule's value, each open job's earliest end plus the chain of jobs that must
//! follow it, each agent's jobs only it can do, and the open work spread over the agents.
//! Two adjacent list entries on different agents that neither follow nor conflict with each
//! other commute (the schedule is the same either way), so only the order with the smaller
//! job first is searched: the lexicographically least list of every schedule survives.

use crate::evaluate::{agent_of, index_of, HUMAN};
use crate::problem::{check_actions, Agent, BudgetSet, Mode, PlanAction, PlanError};

/// One action still to do.
#[derive(Debug, Clone, PartialEq)]
pub struct Job {
    pub action: PlanAction,
    /// The jobs (by index) that must end before this one starts.
    pub after: Vec<usize>,
    /// Started already by this agent: first on it, from time 0, its durations what remains.
    pub under_way: Option<Agent>,
}

/// A validated scheduling problem.
#[derive(Debug, Clone, PartialEq)]
pub struct ScheduleProblem {
    mode: Mode,
    set: BudgetSet,
    jobs: Vec<Job>,
    /// `conflicts[i][j]`: jobs i and j may not overlap.
    conflicts: Vec<Vec<bool>>,
    robots: usize,
}

impl ScheduleProblem {
    /// Checks and builds a problem: the actions as for [`crate::Problem::new`], every index in
    /// range, no cycle of precedence, and every job under way able to be: its agent can do
    /// it, has nothing else under way, and nothing it must follow is left to do.
    pub fn new(
        mode: Mode,
        epsilon: f64,
        jobs: Vec<Job>,
        conflicts: &[(usize, usize)],
    ) -> Result<ScheduleProblem, PlanError> {
        let set = BudgetSet::new(epsilon)?;
        let actions: Vec<PlanAction> = jobs.iter().map(|j| j.action.clone()).collect();
        let robots = check_actions(&actions)?;
        let n = jobs.len();
        for j in &jobs {
            if let Some(&index) = j.after.iter().find(|&&p| p >= n) {
                return Err(PlanError::UnknownPredecessor {
                    action: j.action.name.clone(),
                    index,
                    jobs: n,
                });
            }
        }
        let mut matrix = vec![vec![false; n]; n];
        for &(a, b) in conflicts {
            if let Some(index) = [a, b].into_iter().find(|&i| i >= n) {
                return Err(PlanError::UnknownConflict { index, jobs: n });
            }
            if a != b {
                matrix[a][b] = true;
                matrix[b][a] = true;
            }
        }
        if topological_order(&jobs).is_none() {
            return Err(PlanError::Cycle(on_a_cycle(&jobs)));
        }
        for (i, j) in jobs.iter().enumerate() {
            let Some(agent) = j.under_way else { continue };
            let reason = if !able(&j.action, agent) {
                Some("that agent cannot do it")
            } else if jobs[..i].iter().any(|k| k.under_way == Some(agent)) {
                Some("that agent has another action under way")
            } else if !j.after.is_empty() {
                Some("an action it must follow is still to do")
            } else {
                None
            };
            if let Some(reason) = reason {
                return Err(PlanError::UnderWay {
                    action: j.action.name.clone(),
                    agent,
                    reason,
                });
            }
        }
        Ok(ScheduleProblem {
            mode,
            set,
            jobs,
            conflicts: matrix,
            robots,
        })
    }

    pub fn mode(&self) -> Mode {
        self.mode
    }

    pub fn epsilon(&self) -> f64 {
        self.set.epsilon()
    }

    /// The same problem with the budget γ given (calibrated, say) instead of ε's; `None`
    /// keeps ε's. Only robust mode reads it.
    pub fn with_budget(self, gamma: Option<f64>) -> Result<ScheduleProblem, PlanError> {
        let set = self.set.with_budget(gamma)?;
        Ok(ScheduleProblem { set, ..self })
    }

    /// The budget γ of the uncertainty set: the one given, or ε's (see [`crate::budget`]).
    pub fn gamma(&self) -> f64 {
        self.set.gamma(self.uncertain_terms())
    }

    pub fn jobs(&self) -> &[Job] {
        &self.jobs
    }

    pub fn robots(&self) -> usize {
        self.robots
    }

    /// Whether jobs `i` and `j` may not overlap.
    pub fn conflict(&self, i: usize, j: usize) -> bool {
        self.conflicts[i][j]
    }

    /// The number of uncertain terms L: every job the human can do.
    pub fn uncertain_terms(&self) -> usize {
        self.jobs
            .iter()
            .filter(|j| j.action.human.is_some())
            .count()
    }
}

fn able(action: &PlanAction, agent: Agent) -> bool {
    match agent {
        Agent::Human => action.human.is_some(),
        Agent::Robot(r) => action.robot_s.get(r).copied().flatten().is_some(),
    }
}

/// The jobs in an order where each comes after those it must follow; `None` on a cycle.
fn topological_order(jobs: &[Job]) -> Option<Vec<usize>> {
    let n = jobs.len();
    let mut placed = vec![false; n];
    let mut order = Vec::with_capacity(n);
    while order.len() < n {
        let next = (0..n).find(|&j| !placed[j] && jobs[j].after.iter().all(|&p| placed[p]))?;
        placed[next] = true;
        order.push(next);
    }
    Some(order)
}

/// The name of a job on a cycle of `after` (there is one): from a job no topological order
/// reaches, predecessors that are not reached either are followed until one repeats.
fn on_a_cycle(jobs: &[Job]) -> String {
    let n = jobs.len();
    let mut reached = vec![false; n];
    while let Some(next) =
        (0..n).find(|&j| !reached[j] && jobs[j].after.iter().all(|&p| reached[p]))
    {
        reached[next] = true;
    }
    let mut seen = vec![false; n];
    let mut j = (0..n).find(|&j| !reached[j]).unwrap_or(0);
    while !seen[j] {
        seen[j] = true;
        j = jobs[j]
            .after
            .iter()
            .copied()
            .find(|&p| !reached[p])
            .unwrap_or(j);
    }
    jobs.get(j)
        .map_or(String::new(), |job| job.action.name.clone())
}

/// How the search runs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScheduleOptions {
    /// Nodes after which the search stops and returns its incumbent with `optimal: false`.
    pub max_nodes: usize,
    /// The relative gap within which a schedule counts as optimal.
    pub relative_gap: f64,
    /// Whether to prune by bounds and commuting entries (off: every list is searched).
    pub pruning: bool,
}

impl Default for ScheduleOptions {
    fn default() -> Self {
        ScheduleOptions {
            max_nodes: 20_000,
            relative_gap: crate::DEFAULT_GAP,
            pruning: true,
        }
    }
}

/// The result of a search.
#[derive(Debug, Clone, PartialEq)]
pub struct Schedule {
    /// Who does each job, in the problem's order.
    pub assignment: Vec<Agent>,
    /// Each job's start and end with every duration at its mean, seconds.
    pub start_s: Vec<f64>,
    pub end_s: Vec<f64>,
    /// The dispatch order: every agent does its jobs in this order.
    pub order: Vec<usize>,
    /// The makespan: its worst case over the budget set in robust mode.
    pub makespan_s: f64,
    /// Whether the search finished (no schedule better by more than the relative gap).
    pub optimal: bool,
    /// A proven lower bound on the optimal makespan (the makespan itself when `optimal`).
    pub bound_s: f64,
    pub nodes: usize,
}

/// The best schedule, with the default options.
pub fn schedule(problem: &ScheduleProblem) -> Schedule {
    schedule_with(problem, ScheduleOptions::default())
}

/// The best schedule; see [`ScheduleOptions`].
pub fn schedule_with(problem: &ScheduleProblem, options: ScheduleOptions) -> Schedule {
    let tables = Tables::new(problem);
    let mut search = Search::new(&tables, options);
    let root_bound = search.bound();
    let greedy = search.greedy();
    search.best = Some(greedy);
    search.dfs();
    let (value, list) = search.best.take().unwrap_or_default();
    let list = search.in_index_order(list, value);
    let value = search.value_of(&list).min(value);
    let optimal = !search.stopped;
    tables.result(list, value, optimal, root_bound.min(value), search.nodes)
}

/// The worst-case ends of one job (or an agent's last job): one per state (full deviations
/// used so far, whether the fractional one is used), each at most the next.
type Ends = Vec<f64>;

/// The budget as the pass over a list uses it.
#[derive(Debug, Clone, Copy)]
struct Budget {
    /// ⌊γ⌋: the deviations that count in full (0 when σ is folded into the durations).
    full: usize,
    /// γ − ⌊γ⌋, 0 when there is no fractional deviation.
    fraction: f64,
}

impl Budget {
    fn flags(self) -> usize {
        if self.fraction > 0.0 {
            2
        } else {
            1
        }
    }

    fn states(self) -> usize {
        (self.full + 1) * self.flags()
    }

    /// The ends after a job of `mean` and `sigma` started at `start`.
    fn advance(self, start: &[f64], mean: f64, sigma: f64) -> Ends {
        let flags = self.flags();
        let mut end: Ends = start.iter().map(|s| s + mean).collect();
        if sigma > 0.0 {
            for c in 0..=self.full {
                for f in 0..flags {
                    let k = c * flags + f;
                    if c >= 1 {
                        end[k] = end[k].max(start[k - flags] + mean + sigma);
                    }
                    if f == 1 {
                        end[k] = end[k].max(start[k - 1] + mean + self.fraction * sigma);
                    }
                }
            }
        }
        end
    }
}

/// The problem in the form the search works on; agents are 0 = human, 1 + r = robot r.
struct Tables {
    n: usize,
    agents: usize,
    /// `duration[j][a]`: the mean and σ of job j on agent a (σ only the human's, robust
    /// outside the box).
    duration: Vec<Vec<Option<(f64, f64)>>>,
    /// `mean[j][a]`: the mean alone, for the schedule's nominal times.
    mean: Vec<Vec<Option<f64>>>,
    after: Vec<Vec<usize>>,
    conflicts: Vec<Vec<bool>>,
    under_way: Vec<Option<usize>>,
    budget: Budget,
    /// Each job's shortest mean over its agents.
    shortest: Vec<f64>,
    /// The longest chain of shortest means of the jobs that must follow each job.
    tail: Vec<f64>,
    /// A topological order of the jobs.
    order: Vec<usize>,
}

impl Tables {
    fn new(problem: &ScheduleProblem) -> Tables {
        let robust = problem.mode == Mode::Robust;
        let terms = problem.uncertain_terms();
        let gamma = problem.gamma();
        // Inside the box every σ counts in full: fold it into the durations.
        let folded = !robust || gamma >= terms as f64;
        let budget = if folded {
            Budget {
                full: 0,
                fraction: 0.0,
            }
        } else {
            Budget {
                full: gamma.floor() as usize,
                fraction: gamma - gamma.floor(),
            }
        };
        let duration: Vec<Vec<Option<(f64, f64)>>> = problem
            .jobs
            .iter()
            .map(|j| {
                let human = j.action.human.map(|h| {
                    let sigma = if robust { h.sigma_s } else { 0.0 };
                    if folded {
                        (h.mean_s + sigma, 0.0)
                    } else {
                        (h.mean_s, sigma)
                    }
                });
                std::iter::once(human)
                    .chain(j.action.robot_s.iter().map(|d| d.map(|d| (d, 0.0))))
                    .collect()
            })
            .collect();
        let mean = problem
            .jobs
            .iter()
            .map(|j| {
                std::iter::once(j.action.human.map(|h| h.mean_s))
                    .chain(j.action.robot_s.iter().copied())
                    .collect()
            })
            .collect();
        let n = problem.jobs.len();
        let shortest: Vec<f64> = duration
            .iter()
            .map(|d| {
                d.iter()
                    .flatten()
                    .map(|o| o.0)
                    .fold(f64::INFINITY, f64::min)
            })
            .collect();
        let order = topological_order(&problem.jobs).unwrap_or_default();
        let mut tail = vec![0.0; n];
        for &j in order.iter().rev() {
            for &p in &problem.jobs[j].after {
                tail[p] = f64::max(tail[p], shortest[j] + tail[j]);
            }
        }
        Tables {
            n,
            agents: problem.robots + 1,
            duration,
            mean,
            after: problem.jobs.iter().map(|j| j.after.clone()).collect(),
            conflicts: problem.conflicts.clone(),
            under_way: problem
                .jobs
                .iter()
                .map(|j| j.under_way.map(index_of))
                .collect(),
            budget,
            shortest,
            tail,
            order,
        }
    }

    /// Each job's start in a list with every duration at its mean (the search's placement
    /// in the no-deviation state; what is under way starts at 0).
    fn nominal_starts(&self, list: &[(usize, usize)]) -> Vec<f64> {
        let mut position = vec![usize::MAX; self.n];
        for (k, &(j, _)) in list.iter().enumerate() {
            position[j] = k;
        }
        let mut start = vec![0.0; self.n];
        let mut end = vec![0.0; self.n];
        let mut free = vec![0.0; self.agents];
        for &(j, a) in list {
            if self.under_way[j].is_none() {
                let before = (0..self.n).filter(|&k| {
                    self.after[j].contains(&k)
                        || (self.conflicts[j][k] && position[k] < position[j])
                });
                start[j] = before.map(|k| end[k]).fold(free[a], f64::max);
            }
            end[j] = start[j] + self.mean[j][a].unwrap_or(0.0);
            free[a] = end[j];
        }
        start
    }

    /// The assignment, nominal times and order of a list.
    fn result(
        &self,
        list: Vec<(usize, usize)>,
        value: f64,
        optimal: bool,
        bound: f64,
        nodes: usize,
    ) -> Schedule {
        let mut assignment = vec![Agent::Human; self.n];
        for &(j, a) in &list {
            assignment[j] = agent_of(a);
        }
        let start = self.nominal_starts(&list);
        let end: Vec<f64> = list.iter().fold(start.clone(), |mut end, &(j, a)| {
            end[j] += self.mean[j][a].unwrap_or(0.0);
            end
        });
        Schedule {
            assignment,
            start_s: start,
            end_s: end,
            order: list.iter().map(|x| x.0).collect(),
            makespan_s: value,
            optimal,
            bound_s: if optimal { value } else { bound },
            nodes,
        }
    }
}

struct Search<'a> {
    t: &'a Tables,
    options: ScheduleOptions,
    /// Each listed job's ends (empty while unlisted).
    ends: Vec<Ends>,
    /// Each agent's free times (its last job's ends).
    free: Vec<Ends>,
    list: Vec<(usize, usize)>,
    /// Jobs fixed at the head of the list (those under way).
    prefix: usize,
    /// The partial schedule's value at each depth.
    value: Vec<f64>,
    /// Each listed job's agent's free times before it was listed (what `pop` restores).
    freed: Vec<Ends>,
    best: Option<(f64, Vec<(usize, usize)>)>,
    nodes: usize,
    stopped: bool,
}

impl<'a> Search<'a> {
    fn new(t: &'a Tables, options: ScheduleOptions) -> Search<'a> {
        let states = t.budget.states();
        let mut s = Search {
            t,
            options,
            ends: vec![Vec::new(); t.n],
            free: vec![vec![0.0; states]; t.agents],
            list: Vec::new(),
            prefix: 0,
            value: vec![0.0],
            freed: Vec::new(),
            best: None,
            nodes: 0,
            stopped: false,
        };
        // Jobs under way run from time 0 on their agent, whatever else is under way.
        for j in 0..t.n {
            if let Some(a) = t.under_way[j] {
                let (mean, sigma) = t.duration[j][a].unwrap_or((0.0, 0.0));
                let end = t.budget.advance(&vec![0.0; states], mean, sigma);
                s.push(j, a, end);
            }
        }
        s.prefix = s.list.len();
        s
    }

    fn top(ends: &[f64]) -> f64 {
        ends.last().copied().unwrap_or(0.0)
    }

    fn listed(&self, j: usize) -> bool {
        !self.ends[j].is_empty()
    }

    /// The ends of job `j` put next on agent `a`.
    fn place(&self, j: usize, a: usize) -> Option<Ends> {
        let (mean, sigma) = self.t.duration[j][a]?;
        let mut start = self.free[a].clone();
        let before = self.t.after[j]
            .iter()
            .copied()
            .chain((0..self.t.n).filter(|&k| self.t.conflicts[j][k] && self.listed(k)));
        for k in before {
            for (s, e) in start.iter_mut().zip(&self.ends[k]) {
                *s = s.max(*e);
            }
        }
        Some(self.t.budget.advance(&start, mean, sigma))
    }

    fn push(&mut self, j: usize, a: usize, end: Ends) {
        let v = self
            .value
            .last()
            .copied()
            .unwrap_or(0.0)
            .max(Self::top(&end));
        let freed = std::mem::replace(&mut self.free[a], end.clone());
        self.freed.push(freed);
        self.ends[j] = end;
        self.list.push((j, a));
        self.value.push(v);
    }

    /// Takes the last job off the list.
    fn pop(&mut self) {
        if let (Some((j, a)), Some(freed)) = (self.list.pop(), self.freed.pop()) {
            self.ends[j].clear();
            self.free[a] = freed;
            self.value.pop();
        }
    }

    /// Takes jobs off the list until `depth` are left.
    fn unwind(&mut self, depth: usize) {
        while self.list.len() > depth {
            self.pop();
        }
    }

    /// The open jobs that may be listed next, each on each agent able to do it, with their
    /// ends, earliest end first; with `commuting`, not a job that commutes with the last one
    /// listed and has the smaller index (a dead end is possible then: the list that has
    /// the two the other way round is searched instead).
    fn candidates(&self, commuting: bool) -> Vec<(usize, usize, Ends)> {
        let last = (self.list.len() > self.prefix).then(|| self.list[self.list.len() - 1]);
        let mut c = Vec::new();
        for j in 0..self.t.n {
            if self.listed(j) || !self.t.after[j].iter().all(|&p| self.listed(p)) {
                continue;
            }
            for a in 0..self.t.agents {
                let commutes = last.is_some_and(|(i, b)| {
                    b != a && j < i && !self.t.conflicts[i][j] && !self.t.after[j].contains(&i)
                });
                if commuting && commutes {
                    continue;
                }
                if let Some(end) = self.place(j, a) {
                    c.push((j, a, end));
                }
            }
        }
        c.sort_by(|x, y| Self::top(&x.2).total_cmp(&Self::top(&y.2)));
        c
    }

    /// A bound on every completion of the partial list (see the module's notes).
    fn bound(&self) -> f64 {
        let t = self.t;
        let free: Vec<f64> = self.free.iter().map(|f| Self::top(f)).collect();
        let mut lb = self.value.last().copied().unwrap_or(0.0);
        let mut head = vec![0.0; t.n];
        let mut only = vec![0.0; t.agents];
        let mut open_work = 0.0;
        for &j in &t.order {
            if self.listed(j) {
                head[j] = Self::top(&self.ends[j]);
                continue;
            }
            let ready = t.after[j].iter().map(|&p| head[p]).fold(0.0, f64::max);
            let end = (0..t.agents)
                .filter_map(|a| t.duration[j][a].map(|d| ready.max(free[a]) + d.0))
                .fold(f64::INFINITY, f64::min);
            head[j] = end;
            lb = lb.max(end + t.tail[j]);
            let able: Vec<usize> = (0..t.agents)
                .filter(|&a| t.duration[j][a].is_some())
                .collect();
            if let [a] = able[..] {
                only[a] += t.shortest[j];
            }
            open_work += t.shortest[j];
        }
        for a in 0..t.agents {
            lb = lb.max(free[a] + only[a]);
        }
        lb.max((free.iter().sum::<f64>() + open_work) / t.agents as f64)
    }

    /// The earliest-end list: the first leaf of the search.
    fn greedy(&mut self) -> (f64, Vec<(usize, usize)>) {
        let depth = self.list.len();
        while self.list.len() < self.t.n {
            let Some((j, a, end)) = self.candidates(false).into_iter().next() else {
                break;
            };
            self.push(j, a, end);
        }
        let result = (self.value.last().copied().unwrap_or(0.0), self.list.clone());
        self.unwind(depth);
        result
    }

    /// The value of a whole list (the prefix under way included).
    fn value_of(&mut self, list: &[(usize, usize)]) -> f64 {
        let depth = self.list.len();
        for &(j, a) in &list[depth..] {
            let end = self.place(j, a).unwrap_or_default();
            self.push(j, a, end);
        }
        let value = self.value.last().copied().unwrap_or(0.0);
        self.unwind(depth);
        value
    }

    /// The list with its entries as near to index order as the schedule allows: adjacent
    /// entries are swapped while the value does not grow and no robot's job starts later.
    /// Optimal schedules tie often (the person's actions in any order, say); this picks the one
    /// in the task's order, which is how a person reads a plan, without holding back an arm.
    fn in_index_order(&mut self, mut list: Vec<(usize, usize)>, value: f64) -> Vec<(usize, usize)> {
        let tolerance = 1e-9 * value.abs().max(1.0);
        for _pass in 0..list.len() {
            let mut swapped = false;
            for k in self.prefix + 1..list.len() {
                let ((i, _), (j, _)) = (list[k - 1], list[k]);
                if j > i || self.t.after[j].contains(&i) {
                    continue;
                }
                let before = self.t.nominal_starts(&list);
                list.swap(k - 1, k);
                let after = self.t.nominal_starts(&list);
                let no_later = list
                    .iter()
                    .filter(|&&(_, a)| a != HUMAN)
                    .all(|&(r, _)| after[r] <= before[r] + tolerance);
                if no_later && self.value_of(&list) <= value + tolerance {
                    swapped = true;
                } else {
                    list.swap(k - 1, k);
                }
            }
            if !swapped {
                break;
            }
        }
        list
    }

    fn dfs(&mut self) {
        if self.stopped {
            return;
        }
        self.nodes += 1;
        if self.nodes >= self.options.max_nodes {
            self.stopped = true;
            return;
        }
        let value = self.value.last().copied().unwrap_or(0.0);
        if self.list.len() == self.t.n {
            if self.best.as_ref().is_none_or(|b| value < b.0) {
                self.best = Some((value, self.list.clone()));
            }
            return;
        }
        for (j, a, end) in self.candidates(self.options.pruning) {
            self.push(j, a, end);
            let cutoff = self.best.as_ref().map_or(f64::INFINITY, |b| b.0);
            let cutoff = cutoff - self.options.relative_gap * cutoff.abs();
            if !self.options.pruning || self.bound() < cutoff {
                self.dfs();
            }
            self.pop();
            if self.stopped {
                return;
            }
        }
    }
}
