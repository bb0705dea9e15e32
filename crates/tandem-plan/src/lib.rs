//! Human–robot action allocation for Tandem: the baseline planner (eq. 2 of Leu et al., ISFA
//! 2022) that trusts the nominal human durations, and the robust planner (eq. 7) that guards
//! against a budget set of deviations.
//!
//! A [`Problem`] is the planning horizon: k actions, each with the human's nominal duration and
//! its uncertainty half-width σ (absent when the human cannot do it) and one duration per robot
//! (absent where that robot cannot), plus what remains of the human's current action. The
//! allocation minimises the horizon's makespan t: every agent's load is at most t, where the
//! human's load is `t̄_0 + Σ t̄_h` and, in robust mode, the worst case of
//! `σ_0 ξ_1 + Σ σ_h,i ξ_{i+1}` over `Z = {‖ξ‖∞ ≤ 1, ‖ξ‖₁ ≤ γ}`, `γ = √(2 ln(1/ε) L)`.
//!
//! [`solve`] is exact: branch-and-bound over LP and Lagrangian bounds with incumbents evaluated
//! in closed form ([`makespan`]); [`solve_exhaustive`] enumerates every assignment and is kept
//! as the reference the tests compare against. [`robot_next_action`] is the paper's dispatch
//! rule.

mod ascent;
mod bnb;
mod evaluate;
mod exhaustive;
mod knapsack;
mod lagrange;
#[cfg(test)]
mod lp;
mod problem;
mod schedule;

pub use bnb::{solve, solve_with, SolveOptions, DEFAULT_GAP};
pub use evaluate::{budget, makespan, robust_margin};
pub use exhaustive::solve_exhaustive;
pub use problem::{
    Agent, Allocation, Mode, PlanAction, PlanError, Problem, UncertainDuration, DEFAULT_EPSILON,
};
pub use schedule::{schedule, schedule_with, Job, Schedule, ScheduleOptions, ScheduleProblem};

/// A seeded stream of uniform numbers in [0, 1) for the unit tests (an LCG: reproducible,
/// no dependency).
#[cfg(test)]
fn uniform_stream(mut seed: u64) -> impl FnMut() -> f64 {
    move || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// The paper's dispatch rule: of the actions assigned to `robot`, the one it does fastest
/// (the first such action on a tie). `None` when the robot has nothing assigned.
pub fn robot_next_action(
    problem: &Problem,
    allocation: &Allocation,
    robot: usize,
) -> Option<usize> {
    allocation
        .assignment
        .iter()
        .enumerate()
        .filter(|(_, a)| **a == Agent::Robot(robot))
        .filter_map(|(i, _)| {
            problem.actions()[i]
                .robot_s
                .get(robot)
                .copied()
                .flatten()
                .map(|d| (i, d))
        })
        .min_by(|x, y| x.1.total_cmp(&y.1).then(x.0.cmp(&y.0)))
        .map(|(i, _)| i)
}
