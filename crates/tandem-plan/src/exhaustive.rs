//! The reference solver: every assignment, evaluated exactly.

use crate::evaluate::{agent_of, Instance};
use crate::problem::{Allocation, Problem};

/// Enumerates every feasible assignment and keeps the first with the smallest makespan.
/// Exponential (`Π` of the number of capable agents per action): a reference for tests.
pub fn solve_exhaustive(problem: &Problem) -> Allocation {
    let inst = Instance::new(problem);
    let k = inst.len();
    let mut digits = vec![0usize; k];
    let mut choice: Vec<Option<usize>> = vec![Some(0); k];
    let (mut loads, mut scratch) = (Vec::new(), Vec::new());
    let mut best = (f64::INFINITY, digits.clone());
    let mut count = 0;
    loop {
        count += 1;
        for (c, d) in choice.iter_mut().zip(&digits) {
            *c = Some(*d);
        }
        let t = inst.makespan(&choice, &mut loads, &mut scratch);
        if t < best.0 {
            best = (t, digits.clone());
        }
        // Next assignment in mixed radix; done when every digit wrapped.
        let Some(i) = (0..k).find(|&i| digits[i] + 1 < inst.options[i].len()) else {
            break;
        };
        digits[i] += 1;
        digits[..i].iter_mut().for_each(|d| *d = 0);
    }
    Allocation {
        assignment: best
            .1
            .iter()
            .enumerate()
            .map(|(i, &c)| agent_of(inst.options[i][c].0))
            .collect(),
        makespan_s: best.0,
        optimal: true,
        bound_s: best.0,
        nodes: count,
        lagrangian_bounds: 0,
    }
}
