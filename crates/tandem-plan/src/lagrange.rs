//! Lagrangian bounds on a linear allocation problem (one shift of the robust problem).
//!
//! For weights `λ ≥ 0` with `Σ_a λ_a = 1` over the agents, `t ≥ Σ_a λ_a load_a`; the right
//! side is linear in the assignment and its minimum splits per action:
//!
//! ```text
//! t ≥ λ_h t̄_0 + Σ_assigned λ_a d_ia + Σ_open min_a λ_a d_ia.
//! ```
//!
//! The best λ gives the LP relaxation's optimum (LP duality). With one robot it is found
//! exactly by a sweep over the breakpoints (a parametric fractional knapsack), so the LP is
//! solved in closed form; with several, `ascent` climbs to it.

use crate::evaluate::{Instance, HUMAN};

/// The LP optimum of a one-robot node.
pub(crate) struct Sweep {
    pub bound: f64,
    /// The action the LP optimum splits between the agents, if any: the one to branch on.
    pub critical: Option<usize>,
}

/// Maximises the bound over λ_h ∈ [0, 1] (λ_r = 1 − λ_h) for one robot, and writes into
/// `rounded` the assignment the optimal λ suggests (the critical action to the human).
pub(crate) fn sweep_one_robot(
    inst: &Instance,
    choice: &[Option<usize>],
    rounded: &mut Vec<usize>,
) -> Sweep {
    debug_assert_eq!(inst.agents, 2);
    rounded.clear();
    // g(λ) = λ A + (1 − λ) B + Σ min(λ c_i, (1 − λ) d_i) over the open actions either agent
    // can do; its maximum is the LP bound.
    let (mut a, mut b) = (inst.t0, 0.0);
    let mut split: Vec<(f64, f64, f64, usize)> = Vec::new();
    for (i, c) in choice.iter().enumerate() {
        let opts = &inst.options[i];
        match (c, opts.len()) {
            (None, 2) => {
                // Option 0 is the human whenever the human can do it (see Problem::options).
                let (c, d) = (opts[0].1, opts[1].1);
                let at = if c + d > 0.0 { d / (c + d) } else { 0.5 };
                split.push((at, c, d, i));
                rounded.push(0);
            }
            _ => {
                let o = c.unwrap_or(0);
                let (agent, d) = opts[o];
                if agent == HUMAN {
                    a += d;
                } else {
                    b += d;
                }
                rounded.push(o);
            }
        }
    }
    split.sort_by(|x, y| x.0.total_cmp(&y.0));
    // The slope of g just above λ = 0, where every split action sits with the human; past
    // each breakpoint an action moves to the robot and the slope falls by c + d.
    let mut slope = a - b + split.iter().map(|s| s.1).sum::<f64>();
    let mut lambda = 0.0;
    let mut critical = None;
    if slope > 0.0 {
        lambda = 1.0;
        for s in &split {
            slope -= s.1 + s.2;
            if slope <= 0.0 {
                lambda = s.0;
                critical = Some(s.3);
                break;
            }
        }
    }
    let mut g = lambda * a + (1.0 - lambda) * b;
    for &(at, c, d, i) in &split {
        g += (lambda * c).min((1.0 - lambda) * d);
        if at < lambda || (at == lambda && Some(i) != critical) {
            rounded[i] = 1;
        }
    }
    Sweep { bound: g, critical }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lp::LpRelaxation;
    use crate::{Mode, PlanAction, Problem, UncertainDuration};

    /// The closed-form sweep and clarabel agree on the one-robot LP relaxation, at the root
    /// and with some actions fixed.
    #[test]
    fn sweep_is_the_lp_optimum() {
        let mut next = crate::uniform_stream(12345);
        for case in 0..200 {
            let k = 1 + case % 12;
            let actions = (0..k)
                .map(|i| {
                    let human = (next() < 0.8).then(|| UncertainDuration {
                        mean_s: 0.1 + 5.0 * next(),
                        sigma_s: next(),
                    });
                    let robot = (human.is_none() || next() < 0.8).then(|| 0.1 + 5.0 * next());
                    PlanAction {
                        name: format!("a{i}"),
                        human,
                        robot_s: vec![robot],
                    }
                })
                .collect();
            let current = Some(UncertainDuration {
                mean_s: 2.0 * next(),
                sigma_s: next(),
            });
            let p = Problem::new(Mode::Robust, 0.005 + 0.5 * next(), current, actions).unwrap();
            let exact = Instance::new(&p);
            for s in exact.shifts() {
                let linear = exact.linearised(s);
                let mut lp = LpRelaxation::new(&linear).unwrap();
                let mut choice: Vec<Option<usize>> = vec![None; k];
                for fix in 0..=k.min(3) {
                    if fix > 0 {
                        choice[fix - 1] =
                            Some(usize::from(next() < 0.5) % linear.options[fix - 1].len());
                    }
                    let clarabel = lp.solve(&choice).unwrap();
                    let sweep = sweep_one_robot(&linear, &choice, &mut Vec::new()).bound;
                    assert!(
                        (clarabel - sweep).abs() < 1e-6 * clarabel.max(1.0),
                        "case {case}: {clarabel} vs {sweep}"
                    );
                }
            }
        }
    }
}
