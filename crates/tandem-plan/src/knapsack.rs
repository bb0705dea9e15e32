//! One agent's share as a 0-1 knapsack: a bound at a node that knows an agent cannot take a
//! fraction of an action.
//!
//! Pick an agent h and weigh the others by μ (summing to 1). Every completion below the cutoff
//! T has `Σ_{i not h's} min_a μ_a d_ia ≤ Σ_a μ_a added_a < Σ_a μ_a room_a` (a ≠ h), while h's
//! actions fit in h's room. Writing `w_i = min_a μ_a d_ia` (what the others are spared when h
//! takes i) and W their sum over the open actions, a completion needs a set S that h can take
//! with `W − Σ_S w_i < Σ_a μ_a room_a`: a knapsack of capacity room_h, weights d_ih and profits
//! w_i. Its LP relaxation gives back the LP bound; solving it in integers is what is gained when
//! h's room is the bottleneck (the human's, typically, who is fast at some actions and can do
//! few more).

use crate::ascent::Node;

/// Knapsack nodes at most; past them the LP (Dantzig) bound of the whole knapsack is used.
const MAX_NODES: usize = 4096;

/// Whether no completion of `node` can stay below `cutoff`, judged by the knapsack of agent
/// `h` with the others weighted as in `lambda`. `items` is a reusable buffer; `taken` receives
/// the groups of the best set h can take (none if the knapsack was not solved exactly): with
/// the groups h alone can do, a good share for h to build a candidate on.
pub(crate) fn prunes(
    node: &Node,
    lambda: &[f64],
    h: usize,
    cutoff: f64,
    items: &mut Vec<(f64, f64, usize)>,
    taken: &mut Vec<usize>,
) -> bool {
    let agents = lambda.len();
    let others: f64 = (0..agents).filter(|&a| a != h).map(|a| lambda[a]).sum();
    let mu = |a: usize| {
        if others > 0.0 {
            lambda[a] / others
        } else {
            1.0 / (agents - 1) as f64
        }
    };
    let mut room_h = cutoff - node.loads[h];
    let rooms: f64 = (0..agents)
        .filter(|&a| a != h)
        .map(|a| mu(a) * (cutoff - node.loads[a]))
        .sum();
    let mut spared_total = 0.0;
    items.clear();
    taken.clear();
    for (g, group) in node.groups().enumerate() {
        let own = group.iter().find(|o| o.0 == h).map(|o| o.1);
        let spared = group
            .iter()
            .filter(|o| o.0 != h)
            .map(|&(a, d)| mu(a) * d)
            .fold(f64::INFINITY, f64::min);
        match own {
            _ if spared.is_infinite() => {
                room_h -= own.unwrap_or(0.0);
                taken.push(g);
            }
            Some(d) => {
                spared_total += spared;
                items.push((d, spared, g));
            }
            None => spared_total += spared,
        }
    }
    if room_h < 0.0 {
        return true;
    }
    let (best, set) = max_profit(items, room_h);
    match set {
        Some(set) => taken.extend(
            set.iter()
                .zip(items.iter())
                .filter(|t| *t.0)
                .map(|t| t.1 .2),
        ),
        None => taken.clear(),
    }
    spared_total - best >= rooms
}

/// An upper bound on the best total profit of items (weight, profit, tag) with total weight at
/// most `capacity`: the optimum with the items it takes (flags in `items`' new order), unless
/// the search needs more than [`MAX_NODES`], then the LP bound alone. Reorders `items` (best
/// profit per weight first).
fn max_profit(items: &mut [(f64, f64, usize)], capacity: f64) -> (f64, Option<Vec<bool>>) {
    let ratio = |&(w, p, _): &(f64, f64, usize)| if w > 0.0 { p / w } else { f64::INFINITY };
    items.sort_unstable_by(|x, y| ratio(y).total_cmp(&ratio(x)));
    let mut search = Search {
        items,
        best: 0.0,
        nodes: 0,
        taking: vec![false; items.len()],
        best_set: vec![false; items.len()],
    };
    let root = search.dantzig(0, capacity);
    search.dive(0, capacity, 0.0);
    if search.nodes > MAX_NODES {
        (root, None)
    } else {
        (search.best, Some(search.best_set))
    }
}

struct Search<'a> {
    items: &'a [(f64, f64, usize)],
    best: f64,
    nodes: usize,
    taking: Vec<bool>,
    best_set: Vec<bool>,
}

impl Search<'_> {
    /// The LP bound of items `from..` in `capacity`: whole items by ratio, then a fraction.
    fn dantzig(&self, from: usize, mut capacity: f64) -> f64 {
        let mut profit = 0.0;
        for &(w, p, _) in &self.items[from..] {
            if w <= capacity {
                capacity -= w;
                profit += p;
            } else {
                return profit + if w > 0.0 { p * capacity / w } else { p };
            }
        }
        profit
    }

    fn dive(&mut self, from: usize, capacity: f64, profit: f64) {
        self.nodes += 1;
        if self.nodes > MAX_NODES {
            return;
        }
        if profit > self.best {
            self.best = profit;
            self.best_set.copy_from_slice(&self.taking);
        }
        if from == self.items.len() || profit + self.dantzig(from, capacity) <= self.best {
            return;
        }
        let (w, p, _) = self.items[from];
        if w <= capacity {
            self.taking[from] = true;
            self.dive(from + 1, capacity - w, profit + p);
            self.taking[from] = false;
        }
        self.dive(from + 1, capacity, profit);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn max_profit_is_the_knapsack_optimum() {
        let mut next = crate::uniform_stream(7);
        for case in 0..300 {
            let n = case % 12;
            let items: Vec<(f64, f64, usize)> =
                (0..n).map(|i| (0.1 + 3.0 * next(), next(), i)).collect();
            let capacity = 6.0 * next();
            let mut brute: f64 = 0.0;
            for mask in 0..(1u32 << n) {
                let (w, p) = (0..n)
                    .filter(|i| mask & (1 << i) != 0)
                    .fold((0.0, 0.0), |(w, p), i| (w + items[i].0, p + items[i].1));
                if w <= capacity {
                    brute = brute.max(p);
                }
            }
            let mut sorted = items.clone();
            let (got, set) = max_profit(&mut sorted, capacity);
            assert!((got - brute).abs() < 1e-12, "case {case}: {got} vs {brute}");
            // The set taken is feasible and worth what is reported.
            let set = set.expect("small knapsacks are solved exactly");
            let (w, p) = sorted
                .iter()
                .zip(&set)
                .filter(|t| *t.1)
                .fold((0.0, 0.0), |(w, p), (it, _)| (w + it.0, p + it.1));
            assert!(w <= capacity && (p - got).abs() < 1e-12, "case {case}");
        }
    }

    /// On random small nodes, against every completion: the tests the search stacks are sound
    /// (none closes a node that has a completion below the cutoff), and each adds something —
    /// charging the unusable room closes nodes the plain climb leaves open, and the human's
    /// knapsack closes nodes both leave open.
    #[test]
    fn waste_and_knapsack_are_sound_and_each_closes_more() {
        use crate::ascent::Ascent;
        let mut next = crate::uniform_stream(5);
        let (mut by_waste, mut by_knapsack) = (0, 0);
        for case in 0..3000 {
            let agents = 2 + case % 2;
            let cutoff = 6.0 + 6.0 * next();
            let mut node = Node::default();
            let loads: Vec<f64> = (0..agents).map(|_| 4.0 * next()).collect();
            node.clear(&loads);
            for g in 0..3 + case % 5 {
                let before = node.options.len();
                for (a, load) in loads.iter().enumerate() {
                    let d = 1.0 + 4.0 * next();
                    if next() < 0.8 && load + d < cutoff {
                        node.options.push((a, d));
                    }
                }
                if node.options.len() == before {
                    node.options.push((agents - 1, 0.5));
                }
                node.close_group(g);
            }
            // Some completion with every agent below the cutoff?
            let groups: Vec<Vec<(usize, f64)>> = node.groups().map(<[_]>::to_vec).collect();
            let combinations: usize = groups.iter().map(Vec::len).product();
            let feasible = (0..combinations).any(|mut code| {
                let mut l = loads.clone();
                for g in &groups {
                    let (a, d) = g[code % g.len()];
                    code /= g.len();
                    l[a] += d;
                }
                l.iter().all(|x| *x < cutoff)
            });
            let uniform = vec![1.0 / agents as f64; agents];
            let mut ascent = Ascent::new(agents, &[]);
            let mut lambda = uniform.clone();
            let plain = ascent.climb(&node, &mut lambda, cutoff) >= cutoff;
            let mut charged = node.clone();
            charged.charge_waste(cutoff, &mut Vec::new());
            let mut lambda = uniform;
            let waste = ascent.climb(&charged, &mut lambda, cutoff) >= cutoff;
            let knapsack = prunes(
                &charged,
                &lambda,
                0,
                cutoff,
                &mut Vec::new(),
                &mut Vec::new(),
            );
            assert!(
                !(feasible && (plain || waste || knapsack)),
                "case {case}: a node with a completion below the cutoff was closed \
                 (plain {plain}, waste {waste}, knapsack {knapsack})"
            );
            by_waste += usize::from(waste && !plain);
            by_knapsack += usize::from(knapsack && !waste && !plain);
        }
        assert!(
            by_waste > 0 && by_knapsack > 0,
            "waste {by_waste}, knapsack {by_knapsack}"
        );
    }
}
