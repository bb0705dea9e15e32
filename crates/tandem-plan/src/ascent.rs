//! The Lagrangian bound of a node with several robots, maximised over the agents' weights.
//!
//! For weights λ on the simplex (one per agent) every completion of a node has makespan
//! `t ≥ g(λ) = Σ_a λ_a c_a + Σ_open min_a λ_a d_ia`, where c_a is agent a's load so far and the
//! minimum runs over the agents that can still take action i (see [`Node`]). The best λ gives
//! the LP relaxation's optimum (LP duality), but any λ gives a bound that is proven by its own
//! evaluation: no solver tolerance enters. g is concave and piecewise linear; it is climbed
//! from the parent's λ by exact line searches (h(t) = g(λ + tδ) is maximised at one of its
//! breakpoints, found by bisection on the sorted breakpoints) along the supergradient and along
//! every edge of the simplex, until a round gains nothing or the bound prunes.

/// The open part of a node: each agent's load so far, and for every open action the agents
/// that can still take it with their durations.
#[derive(Default, Clone)]
pub(crate) struct Node {
    pub loads: Vec<f64>,
    /// `(agent, duration)` of every open option, grouped by action.
    pub options: Vec<(usize, f64)>,
    /// Where each open action's group starts in `options` (one more entry: the end).
    pub starts: Vec<usize>,
    /// The action of each group.
    pub actions: Vec<usize>,
}

impl Node {
    pub fn clear(&mut self, loads: &[f64]) {
        self.loads.clear();
        self.loads.extend_from_slice(loads);
        self.options.clear();
        self.starts.clear();
        self.starts.push(0);
        self.actions.clear();
    }

    /// Closes the group of action `i` whose options were pushed since the last call.
    pub fn close_group(&mut self, i: usize) {
        self.starts.push(self.options.len());
        self.actions.push(i);
    }

    pub fn groups(&self) -> impl Iterator<Item = &[(usize, f64)]> + '_ {
        self.starts.windows(2).map(|w| &self.options[w[0]..w[1]])
    }

    /// g(λ).
    pub fn value(&self, lambda: &[f64]) -> f64 {
        let fixed: f64 = self.loads.iter().zip(lambda).map(|(c, l)| c * l).sum();
        fixed
            + self
                .groups()
                .map(|g| {
                    g.iter()
                        .map(|&(a, d)| lambda[a] * d)
                        .fold(f64::INFINITY, f64::min)
                })
                .sum::<f64>()
    }

    /// Raises each agent's load to what its unusable capacity implies, for the test against
    /// `cutoff` (not a makespan bound any more). Below `cutoff`, agent a can add at most
    /// `usable_a`: its room `cutoff − c_a`, but no more than its n largest open options, n
    /// being how many of its smallest fit in that room. Any completion under `cutoff` then
    /// has `Σ_open min_a λ_a d_ia ≤ Σ_a λ_a usable_a`, so the climb may use
    /// `c'_a = cutoff − usable_a ≥ c_a` in place of c_a and prune when g reaches `cutoff`.
    /// The room is a strict limit (loads stay below `cutoff`) but the n largest can be reached
    /// exactly, so where they set usable_a it is raised by a hair (1e-9 relative) to keep the
    /// test strict.
    pub fn charge_waste(&mut self, cutoff: f64, durations: &mut Vec<f64>) {
        for a in 0..self.loads.len() {
            let room = cutoff - self.loads[a];
            durations.clear();
            durations.extend(self.options.iter().filter(|o| o.0 == a).map(|o| o.1));
            durations.sort_unstable_by(f64::total_cmp);
            let (mut used, mut n) = (0.0, 0);
            while n < durations.len() && used + durations[n] < room {
                used += durations[n];
                n += 1;
            }
            let largest: f64 = durations[durations.len() - n..].iter().sum();
            let usable = largest + 1e-9 * cutoff.abs().max(1.0);
            if usable < room {
                self.loads[a] = cutoff - usable;
            }
        }
    }

    /// Removes the options that would lift the bound at λ to `cutoff` (reduced-cost fixing:
    /// taking option (a, d) of a group changes g by λ_a d − min). Returns `None` when a group
    /// has nothing left, else whether anything was removed.
    pub fn drop_costly(&mut self, lambda: &[f64], g: f64, cutoff: f64) -> Option<bool> {
        let mut kept = 0;
        let mut changed = false;
        for group in 0..self.actions.len() {
            let (from, to) = (self.starts[group], self.starts[group + 1]);
            let cheapest = self.options[from..to]
                .iter()
                .map(|&(a, d)| lambda[a] * d)
                .fold(f64::INFINITY, f64::min);
            self.starts[group] = kept;
            for o in from..to {
                let (a, d) = self.options[o];
                if g - cheapest + lambda[a] * d < cutoff {
                    self.options[kept] = (a, d);
                    kept += 1;
                } else {
                    changed = true;
                }
            }
            if kept == self.starts[group] {
                return None;
            }
        }
        let groups = self.actions.len();
        self.starts[groups] = kept;
        self.options.truncate(kept);
        Some(changed)
    }

    /// Each group's cheapest option at λ (its index within the group).
    pub fn argmin(&self, lambda: &[f64], out: &mut Vec<usize>) {
        out.clear();
        for g in self.groups() {
            let mut best = (f64::INFINITY, 0);
            for (o, &(a, d)) in g.iter().enumerate() {
                if lambda[a] * d < best.0 {
                    best = (lambda[a] * d, o);
                }
            }
            out.push(best.1);
        }
    }
}

/// Rounds of line searches at most per node; warm-started nodes rarely need more than two.
const MAX_ROUNDS: usize = 8;

/// Weight moved from one set of agents to another (bit sets).
type Move = (u32, u32);

/// The moves of weight the climb tries: from one agent to another (`singles`), and, between
/// twins, from or to several at once (`groups`). Twins have the same duration for every
/// action, so at equal weights each of their actions sits on a tie that no single move gets
/// past (the bound stalls far below the LP optimum); moving weight to or from the whole group
/// does. Sets are bit sets of agents.
fn moves(agents: usize, twins: &[(usize, usize)]) -> (Vec<Move>, Vec<Move>) {
    let mut singles = Vec::new();
    for a in 0..agents {
        for b in 0..agents {
            if a != b {
                singles.push((1 << a, 1 << b));
            }
        }
    }
    // Each twin group as a bit set.
    let mut group_of: Vec<u32> = (0..agents).map(|a| 1 << a).collect();
    for &(a, b) in twins {
        let merged = group_of[a] | group_of[b];
        for (x, group) in group_of.iter_mut().enumerate() {
            if merged & (1 << x) != 0 {
                *group = merged;
            }
        }
    }
    let within = |set: u32| {
        set.count_ones() == 1 || {
            let g = group_of[set.trailing_zeros() as usize];
            set & !g == 0
        }
    };
    let mut groups = Vec::new();
    for from in 1..(1u32 << agents) {
        for to in 1..(1u32 << agents) {
            let several = from.count_ones() > 1 || to.count_ones() > 1;
            if from & to == 0 && several && within(from) && within(to) {
                groups.push((from, to));
            }
        }
    }
    (singles, groups)
}

/// Reusable buffers of the climb.
pub(crate) struct Ascent {
    /// The moves of weight between agents, single and between twins (see [`moves`]).
    singles: Vec<Move>,
    groups: Vec<Move>,
    direction: Vec<f64>,
    trial: Vec<f64>,
    /// (value at λ, slope along δ) of every option, during a line search.
    lines: Vec<(f64, f64)>,
    candidates: Vec<f64>,
    pick: Vec<usize>,
}

impl Ascent {
    /// Climbs g from `lambda` (updated in place) and returns g at the final λ. Stops as soon
    /// as g reaches `enough` (the node is pruned, no need for the optimum).
    pub fn new(agents: usize, twins: &[(usize, usize)]) -> Ascent {
        let (singles, groups) = moves(agents, twins);
        Ascent {
            singles,
            groups,
            direction: Vec::new(),
            trial: Vec::new(),
            lines: Vec::new(),
            candidates: Vec::new(),
            pick: Vec::new(),
        }
    }

    /// Climbs g from `lambda` (updated in place) and returns g at the final λ. Stops as soon
    /// as g reaches `enough` (the node is pruned, no need for the optimum).
    pub fn climb(&mut self, node: &Node, lambda: &mut [f64], enough: f64) -> f64 {
        let mut g = node.value(lambda);
        for _ in 0..MAX_ROUNDS {
            if g >= enough {
                break;
            }
            let start = g;
            self.supergradient(node, lambda);
            g = self.line_search(node, lambda, g);
            g = self.moves_along(node, lambda, g, enough, false);
            if g <= start + 1e-12 * start.abs().max(1.0) {
                // Stalled on single moves: try the twins' group moves once.
                g = self.moves_along(node, lambda, g, enough, true);
                if g <= start + 1e-12 * start.abs().max(1.0) {
                    break;
                }
            }
        }
        g
    }

    /// One line search along each move (single or group), from the current λ.
    fn moves_along(
        &mut self,
        node: &Node,
        lambda: &mut [f64],
        mut g: f64,
        enough: f64,
        groups: bool,
    ) -> f64 {
        let m = lambda.len();
        let count = if groups {
            self.groups.len()
        } else {
            self.singles.len()
        };
        for v in 0..count {
            let (from, to) = if groups {
                self.groups[v]
            } else {
                self.singles[v]
            };
            if g >= enough || (0..m).any(|a| from & (1 << a) != 0 && lambda[a] <= 0.0) {
                continue;
            }
            let share = |set: u32| 1.0 / set.count_ones() as f64;
            self.direction.clear();
            self.direction.extend((0..m).map(|a| {
                let bit = 1u32 << a;
                if from & bit != 0 {
                    -share(from)
                } else if to & bit != 0 {
                    share(to)
                } else {
                    0.0
                }
            }));
            g = self.line_search(node, lambda, g);
        }
        g
    }

    /// The direction of steepest ascent within the simplex for the current minimisers: their
    /// loads minus the mean, over the agents whose weight may move that way.
    fn supergradient(&mut self, node: &Node, lambda: &[f64]) {
        let m = lambda.len();
        node.argmin(lambda, &mut self.pick);
        self.trial.clear();
        self.trial.extend_from_slice(&node.loads);
        for (g, &o) in node.groups().zip(&self.pick) {
            let (a, d) = g[o];
            self.trial[a] += d;
        }
        let mut free = vec![true; m];
        self.direction.clear();
        self.direction.resize(m, 0.0);
        // Each pass frees at most one fewer agent, so m passes settle it.
        for _ in 0..m {
            let n = free.iter().filter(|f| **f).count().max(1) as f64;
            let mean: f64 = (0..m)
                .filter(|&a| free[a])
                .map(|a| self.trial[a])
                .sum::<f64>()
                / n;
            let mut changed = false;
            for a in 0..m {
                self.direction[a] = if free[a] { self.trial[a] - mean } else { 0.0 };
                if free[a] && lambda[a] <= 0.0 && self.direction[a] < 0.0 {
                    free[a] = false;
                    changed = true;
                }
            }
            if !changed {
                break;
            }
        }
    }

    /// Moves λ to the maximum of h(t) = g(λ + tδ) over the t keeping λ on the simplex, and
    /// returns it (never below `g`, h(0)). h is concave and linear between the points where
    /// two options of an action cross, so its maximum is the first of those points after
    /// which it stops rising (found by bisection on its right derivative), or the end.
    fn line_search(&mut self, node: &Node, lambda: &mut [f64], g: f64) -> f64 {
        let delta = &self.direction;
        let t_max = lambda
            .iter()
            .zip(delta)
            .filter(|(_, d)| **d < 0.0)
            .map(|(l, d)| l / -d)
            .fold(f64::INFINITY, f64::min);
        if !(t_max.is_finite() && t_max > 0.0) {
            return g;
        }
        // Each option's weighted duration along the line: value + t · slope.
        self.lines.clear();
        self.lines.extend(
            node.options
                .iter()
                .map(|&(a, d)| (lambda[a] * d, delta[a] * d)),
        );
        let fixed: f64 = node.loads.iter().zip(delta).map(|(c, d)| c * d).sum();
        let lines = &self.lines;
        let rising_after = |t: f64| right_slope(node, lines, fixed, t) > 0.0;
        if !rising_after(0.0) {
            return g;
        }
        self.candidates.clear();
        for w in node.starts.windows(2) {
            let group = &lines[w[0]..w[1]];
            for (p, &(vp, kp)) in group.iter().enumerate() {
                for &(vq, kq) in &group[p + 1..] {
                    if kp != kq {
                        let t = (vq - vp) / (kp - kq);
                        if t > 0.0 && t < t_max {
                            self.candidates.push(t);
                        }
                    }
                }
            }
        }
        self.candidates.sort_unstable_by(f64::total_cmp);
        let (mut lo, mut hi) = (0, self.candidates.len());
        while lo < hi {
            let mid = (lo + hi) / 2;
            if rising_after(self.candidates[mid]) {
                lo = mid + 1;
            } else {
                hi = mid;
            }
        }
        let t = self.candidates.get(lo).copied().unwrap_or(t_max);
        self.trial.clear();
        self.trial
            .extend(lambda.iter().zip(delta).map(|(l, d)| (l + t * d).max(0.0)));
        // Keep the weights on the simplex exactly despite rounding.
        let total: f64 = self.trial.iter().sum();
        self.trial.iter_mut().for_each(|l| *l /= total);
        let best = node.value(&self.trial);
        if best > g {
            lambda.copy_from_slice(&self.trial);
            best
        } else {
            g
        }
    }
}

/// The right derivative of h at t: the fixed loads' slope plus, for each action, the slope
/// of its cheapest option just after t (of those tied at t, the one falling fastest).
fn right_slope(node: &Node, lines: &[(f64, f64)], fixed: f64, t: f64) -> f64 {
    let mut slope = fixed;
    for w in node.starts.windows(2) {
        let (mut low, mut low_slope) = (f64::INFINITY, 0.0);
        for &(v, k) in &lines[w[0]..w[1]] {
            let x = v + t * k;
            let tie = 1e-12 * (x.abs() + 1.0);
            if x < low - tie {
                (low, low_slope) = (x, k);
            } else if x <= low + tie {
                low = low.min(x);
                low_slope = f64::min(low_slope, k);
            }
        }
        slope += low_slope;
    }
    slope
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::evaluate::Instance;
    use crate::lp::LpRelaxation;
    use crate::{Mode, PlanAction, Problem, UncertainDuration};

    /// The climb never passes the LP optimum (its value is a bound by construction, and the LP
    /// optimum is the best such bound), and comes close to it: clarabel solves the LP.
    #[test]
    fn climb_stays_below_and_near_the_lp_optimum() {
        let mut next = crate::uniform_stream(99);
        let mut shortfalls = Vec::new();
        for case in 0..60 {
            let k = 6 + case % 25;
            let robots = 2 + case % 2;
            let twin = case % 3 == 0;
            let actions = (0..k)
                .map(|i| {
                    let human = (next() < 0.9).then(|| UncertainDuration {
                        mean_s: 1.0 + 2.0 * next(),
                        sigma_s: next(),
                    });
                    let mut robot_s: Vec<Option<f64>> = (0..robots)
                        .map(|_| (next() < 0.85).then(|| 1.5 + 2.5 * next()))
                        .collect();
                    if twin {
                        let first = robot_s[0];
                        robot_s.iter_mut().for_each(|d| *d = first);
                    }
                    if human.is_none() && robot_s.iter().all(Option::is_none) {
                        robot_s[0] = Some(2.0);
                    }
                    PlanAction {
                        name: format!("a{i}"),
                        human,
                        robot_s,
                    }
                })
                .collect();
            let p = Problem::new(Mode::Robust, 1e-9, None, actions).unwrap();
            let linear = Instance::new(&p).linearised(0.0);
            let lp = LpRelaxation::new(&linear)
                .unwrap()
                .solve(&vec![None; k])
                .unwrap();
            let mut node = Node::default();
            node.clear(&vec![0.0; linear.agents]);
            for (i, opts) in linear.options.iter().enumerate() {
                node.options.extend_from_slice(opts);
                node.close_group(i);
            }
            let mut lambda = vec![1.0 / linear.agents as f64; linear.agents];
            let g = Ascent::new(linear.agents, &linear.twin_robots()).climb(
                &node,
                &mut lambda,
                f64::INFINITY,
            );
            assert!(
                g <= lp * (1.0 + 1e-7),
                "case {case}: {g} above the LP optimum {lp}"
            );
            shortfalls.push((lp - g) / lp);
        }
        shortfalls.sort_by(f64::total_cmp);
        let (median, worst) = (
            shortfalls[shortfalls.len() / 2],
            shortfalls[shortfalls.len() - 1],
        );
        assert!(
            median < 1e-4 && worst < 1e-2,
            "median {median:.1e}, worst {worst:.1e}"
        );
    }
}
