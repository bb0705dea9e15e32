//! Exact evaluation of an assignment, in closed form.

use crate::problem::{Agent, Mode, Problem};

/// The budget γ = √(2 ln(1/ε) L) of the uncertainty set for L uncertain terms.
pub fn budget(epsilon: f64, terms: usize) -> f64 {
    (2.0 * (1.0 / epsilon).ln() * terms as f64).sqrt()
}

/// The worst case of `Σ a_l ξ_l` over `{‖ξ‖∞ ≤ 1, ‖ξ‖₁ ≤ γ}` for `a ≥ 0`: the ⌊γ⌋ largest
/// entries plus the fraction γ − ⌊γ⌋ of the next one (a fractional knapsack). Reorders `a`.
pub fn robust_margin(a: &mut [f64], gamma: f64) -> f64 {
    if gamma >= a.len() as f64 {
        return a.iter().sum();
    }
    a.sort_unstable_by(|x, y| y.total_cmp(x));
    let whole = gamma.floor() as usize;
    a[..whole].iter().sum::<f64>() + (gamma - whole as f64) * a[whole]
}

/// The problem in the form the solvers work on: for each action the agents able to do it with
/// their durations; agents are indexed 0 = human, 1 + r = robot r.
#[derive(Debug, Clone)]
pub(crate) struct Instance {
    pub options: Vec<Vec<(usize, f64)>>,
    /// The human's σ for each action (0 when the human cannot do it, or in baseline mode).
    pub sigma: Vec<f64>,
    pub t0: f64,
    /// σ_0 of the current action (0 when there is none, or in baseline mode).
    pub sigma0: f64,
    pub robust: bool,
    pub gamma: f64,
    /// Number of uncertain terms L.
    pub terms: usize,
    pub agents: usize,
}

pub(crate) const HUMAN: usize = 0;

pub(crate) fn agent_of(index: usize) -> Agent {
    if index == HUMAN {
        Agent::Human
    } else {
        Agent::Robot(index - 1)
    }
}

pub(crate) fn index_of(agent: Agent) -> usize {
    match agent {
        Agent::Human => HUMAN,
        Agent::Robot(r) => r + 1,
    }
}

impl Instance {
    pub fn new(problem: &Problem) -> Instance {
        let robust = problem.mode() == Mode::Robust;
        let options = (0..problem.actions().len())
            .map(|i| problem.options(i).map(|(a, d)| (index_of(a), d)).collect())
            .collect();
        let sigma = problem
            .actions()
            .iter()
            .map(|a| a.human.filter(|_| robust).map_or(0.0, |h| h.sigma_s))
            .collect();
        let current = problem.human_current();
        let terms = problem.uncertain_terms();
        Instance {
            options,
            sigma,
            t0: current.map_or(0.0, |c| c.mean_s),
            sigma0: current.filter(|_| robust).map_or(0.0, |c| c.sigma_s),
            robust,
            gamma: problem.gamma(),
            terms,
            agents: problem.robots() + 1,
        }
    }

    pub fn len(&self) -> usize {
        self.options.len()
    }

    /// Pairs of robots (agent indices a < b, consecutive within a group) that are
    /// interchangeable: for every action, both can do it or neither, in the same time. Any
    /// assignment stays as good with two such robots' actions swapped.
    pub fn twin_robots(&self) -> Vec<(usize, usize)> {
        let duration = |i: usize, agent: usize| {
            self.options[i]
                .iter()
                .find(|o| o.0 == agent)
                .map(|o| o.1.to_bits())
        };
        let same = |a: usize, b: usize| (0..self.len()).all(|i| duration(i, a) == duration(i, b));
        let mut pairs = Vec::new();
        for b in 2..self.agents {
            // The nearest earlier robot b is interchangeable with, if any.
            if let Some(a) = (1..b).rev().find(|&a| same(a, b)) {
                pairs.push((a, b));
            }
        }
        pairs
    }

    /// Pairs of actions (i < j, consecutive within a group) that are interchangeable: the same
    /// agents can do them in the same times and with the same σ. Any assignment stays as good
    /// with two such actions' agents swapped.
    pub fn identical_actions(&self) -> Vec<(usize, usize)> {
        let key = |i: usize| {
            let opts: Vec<(usize, u64)> = self.options[i]
                .iter()
                .map(|&(a, d)| (a, d.to_bits()))
                .collect();
            (opts, self.sigma[i].to_bits())
        };
        let mut pairs = Vec::new();
        for j in 1..self.len() {
            if let Some(i) = (0..j).rev().find(|&i| key(i) == key(j)) {
                pairs.push((i, j));
            }
        }
        pairs
    }

    /// Whether the budget is at least the number of terms, so every σ counts in full.
    pub fn is_box(&self) -> bool {
        self.gamma >= self.terms as f64
    }

    /// The shifts s at which the robust problem splits into linear ones (see [`linearised`]):
    /// `{0}` in baseline mode and in the box regime, else `{0, σ_0, σ_1, …}` without repeats.
    ///
    /// [`linearised`]: Instance::linearised
    pub fn shifts(&self) -> Vec<f64> {
        let mut s = vec![0.0];
        if self.robust && !self.is_box() {
            s.push(self.sigma0);
            s.extend(self.sigma.iter().copied());
            s.sort_by(f64::total_cmp);
            s.dedup();
        }
        s
    }

    /// The linear problem for shift `s ≥ 0`. For a fixed assignment the robust margin is
    /// `min_s γ s + Σ_l max(a_l − s, 0)`, a convex piecewise-linear function of s whose minimum
    /// lies at s = 0 or at one of the a_l (which are among the σ). So the robust makespan is the
    /// minimum over the shifts of a problem with no uncertainty left: the human's durations
    /// grow by `max(σ_i − s, 0)`, the current action's by `max(σ_0 − s, 0) + γ s`. At s = 0
    /// this is the box regime's `t̄ + σ` exactly; in baseline mode σ = 0 and nothing changes.
    pub fn linearised(&self, s: f64) -> Instance {
        let bump = |sigma: f64| {
            if self.robust {
                (sigma - s).max(0.0)
            } else {
                0.0
            }
        };
        let options = self
            .options
            .iter()
            .enumerate()
            .map(|(i, opts)| {
                opts.iter()
                    .map(|&(a, d)| {
                        if a == HUMAN {
                            (a, d + bump(self.sigma[i]))
                        } else {
                            (a, d)
                        }
                    })
                    .collect()
            })
            .collect();
        Instance {
            options,
            sigma: vec![0.0; self.len()],
            t0: self.t0 + bump(self.sigma0) + if self.robust { self.gamma * s } else { 0.0 },
            sigma0: 0.0,
            robust: false,
            gamma: self.gamma,
            terms: self.terms,
            agents: self.agents,
        }
    }

    /// Each agent's load for a partial assignment (`choice[i]` indexes `options[i]`), the
    /// human's including its robust margin over the actions assigned so far. `scratch` is a
    /// reusable buffer.
    pub fn loads(&self, choice: &[Option<usize>], loads: &mut Vec<f64>, scratch: &mut Vec<f64>) {
        loads.clear();
        loads.resize(self.agents, 0.0);
        loads[HUMAN] = self.t0;
        scratch.clear();
        if self.sigma0 > 0.0 {
            scratch.push(self.sigma0);
        }
        for (i, c) in choice.iter().enumerate() {
            if let Some(c) = *c {
                let (agent, d) = self.options[i][c];
                loads[agent] += d;
                if agent == HUMAN && self.sigma[i] > 0.0 {
                    scratch.push(self.sigma[i]);
                }
            }
        }
        if self.robust {
            loads[HUMAN] += robust_margin(scratch, self.gamma);
        }
    }

    /// The makespan of a partial or full assignment.
    pub fn makespan(
        &self,
        choice: &[Option<usize>],
        loads: &mut Vec<f64>,
        scratch: &mut Vec<f64>,
    ) -> f64 {
        self.loads(choice, loads, scratch);
        loads.iter().copied().fold(0.0, f64::max)
    }
}

/// The makespan t of a full assignment: the largest agent load, the human's including t̄_0 and,
/// in robust mode, the worst-case deviation. Agents that cannot do an action they are given
/// make the assignment infeasible: `None`. Panics if `assignment` has the wrong length.
pub fn makespan(problem: &Problem, assignment: &[Agent]) -> Option<f64> {
    assert_eq!(
        assignment.len(),
        problem.actions().len(),
        "one agent per action"
    );
    let inst = Instance::new(problem);
    let mut choice = Vec::with_capacity(assignment.len());
    for (i, agent) in assignment.iter().enumerate() {
        let agent = index_of(*agent);
        choice.push(Some(inst.options[i].iter().position(|(a, _)| *a == agent)?));
    }
    Some(inst.makespan(&choice, &mut Vec::new(), &mut Vec::new()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn margin_is_the_fractional_knapsack_of_the_budget() {
        assert_eq!(robust_margin(&mut [1.0, 3.0, 2.0], 5.0), 6.0);
        assert_eq!(robust_margin(&mut [1.0, 3.0, 2.0], 3.0), 6.0);
        assert!((robust_margin(&mut [1.0, 3.0, 2.0], 1.5) - 4.0).abs() < 1e-12);
        assert_eq!(robust_margin(&mut [], 1.0), 0.0);
    }

    #[test]
    fn budget_matches_the_paper() {
        // ε = 0.005: γ = sqrt(2 ln 200 L); the set is a box up to L = 10.
        assert!((budget(0.005, 1) - 3.2552).abs() < 1e-4);
        assert!(budget(0.005, 10) < 10.0 + 1.0 && budget(0.005, 10) >= 10.0);
        assert!(budget(0.005, 11) < 11.0);
    }
}
