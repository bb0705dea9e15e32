//! Solve time of the allocation: one robot (the paper's case) for horizons of k = 5 to 30
//! actions, and two or three robots, distinct or identical, at k = 12 and 18 in both regimes.
//! Each instance is checked to be solved to proven optimality before it is timed. The whole
//! sweep of the planner issue (k up to 30, several seeds, median and worst) is the `sweep`
//! bench.

mod instances;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use instances::{Regime, Shape};
use std::hint::black_box;
use tandem_plan::{solve, Mode};

fn bench_one(c: &mut Criterion, group: &str, mode: Mode, shapes: &[Shape]) {
    let mut g = c.benchmark_group(group);
    g.sample_size(20);
    for shape in shapes {
        let p = instances::instance(*shape, 7 + shape.actions as u64, mode);
        let a = solve(&p);
        assert!(a.optimal, "{}: not proven optimal", shape.label());
        eprintln!(
            "{group} {}: nodes {}, makespan {:.3}",
            shape.label(),
            a.nodes,
            a.makespan_s
        );
        let id = shape.label().replace([' ', '='], "_");
        g.bench_with_input(BenchmarkId::from_parameter(id), &p, |b, p| {
            b.iter(|| solve(black_box(p)))
        });
    }
    g.finish();
}

fn shape(actions: usize, robots: usize, identical_robots: bool, regime: Regime) -> Shape {
    Shape {
        actions,
        robots,
        identical_robots,
        regime,
    }
}

fn bench_solve(c: &mut Criterion) {
    let one: Vec<Shape> = [5, 10, 20, 30]
        .iter()
        .map(|&k| shape(k, 1, false, Regime::Budget))
        .collect();
    bench_one(c, "robust_1robot", Mode::Robust, &one);
    bench_one(c, "baseline_1robot", Mode::Baseline, &one);
    let mut several = Vec::new();
    for regime in [Regime::Box, Regime::Budget] {
        for robots in [2, 3] {
            for identical in [false, true] {
                for k in [12, 18] {
                    several.push(shape(k, robots, identical, regime));
                }
            }
        }
    }
    bench_one(c, "robust_several_robots", Mode::Robust, &several);
}

criterion_group!(benches, bench_solve);
criterion_main!(benches);
