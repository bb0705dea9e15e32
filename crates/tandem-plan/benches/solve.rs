//! Solve time of the allocation for horizons of k = 5, 10, 20, 30 actions.
//!
//! Instances are seeded and fixed: human durations 1–3 s with σ 0.1–1 s, one robot 1.5–4 s,
//! the human able to do 90 % of the actions and each robot 85 % — the shape of an assembly
//! line horizon. Each instance is checked to be solved to proven optimality before it is timed.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use std::hint::black_box;
use tandem_plan::{solve, Mode, PlanAction, Problem, UncertainDuration, DEFAULT_EPSILON};

/// SplitMix64: a seeded generator, so every run times the same instances.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next()
    }
}

fn instance(k: usize, seed: u64, mode: Mode, robots: usize) -> Problem {
    let mut rng = Rng(seed);
    let actions = (0..k)
        .map(|i| {
            let mut human = (rng.next() < 0.9).then(|| UncertainDuration {
                mean_s: rng.range(1.0, 3.0),
                sigma_s: rng.range(0.1, 1.0),
            });
            let robot_s: Vec<Option<f64>> = (0..robots)
                .map(|_| (rng.next() < 0.85).then(|| rng.range(1.5, 4.0)))
                .collect();
            if human.is_none() && robot_s.iter().all(Option::is_none) {
                human = Some(UncertainDuration {
                    mean_s: 2.0,
                    sigma_s: 0.5,
                });
            }
            PlanAction {
                name: format!("a{i}"),
                human,
                robot_s,
            }
        })
        .collect();
    let current = Some(UncertainDuration {
        mean_s: rng.range(0.5, 2.0),
        sigma_s: rng.range(0.1, 0.8),
    });
    Problem::new(mode, DEFAULT_EPSILON, current, actions).expect("valid instance")
}

fn bench_solve(c: &mut Criterion) {
    // One robot (the paper's case) at every horizon; two robots, where clarabel's LPs bound
    // the search, on the smaller ones.
    let cases = [
        (Mode::Robust, 1, &[5, 10, 20, 30][..]),
        (Mode::Baseline, 1, &[5, 10, 20, 30]),
        (Mode::Robust, 2, &[5, 10, 20]),
    ];
    for (mode, robots, ks) in cases {
        let mut group = c.benchmark_group(format!("solve_{mode:?}_{robots}robot").to_lowercase());
        for &k in ks {
            let p = instance(k, 7 + k as u64, mode, robots);
            let a = solve(&p);
            assert!(a.optimal, "k = {k}: not proven optimal");
            eprintln!(
                "{mode:?}, {robots} robot(s), k = {k}: nodes {}, LP solves {}, makespan {:.3}",
                a.nodes, a.lp_solves, a.makespan_s
            );
            group.bench_with_input(BenchmarkId::from_parameter(k), &p, |b, p| {
                b.iter(|| solve(black_box(p)))
            });
        }
        group.finish();
    }
}

criterion_group!(benches, bench_solve);
criterion_main!(benches);
