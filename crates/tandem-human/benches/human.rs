//! One adaptation update, and one uncertainty estimate with n = 500 samples over the current
//! action and five future ones. Target: under 100 µs together.
//!
//! Setup: the desktop scene's 24 demonstrations, fitted as the nominal model does (pooled, one
//! stroke per axis and the attempt at a second) and with their planar strokes extracted trial
//! by trial. Target: 50 ms for all 24 (the nominal fit: 38 ms; the extraction: 308 ms side by
//! side on a 2-core machine, not met, see the design document §4.8).

use criterion::{criterion_group, criterion_main, Criterion};
use rayon::prelude::*;
use std::hint::black_box;
use tandem_human::adapt::{AdaptConfig, Adapter, Observation};
use tandem_human::extract::{extract, StrokeCount};
use tandem_human::lognormal::Lognormal;
use tandem_human::model::{ActionModel, Phase, Stroke};
use tandem_human::nominal::fit_demonstrations;
use tandem_human::trajectory::read_csv;
use tandem_human::uncertainty::{CurrentAction, Estimator, EstimatorConfig};

fn stroke(dx: f64, dy: f64) -> Stroke {
    Stroke::toward(&Stroke::example(), &[dx, dy])
}

fn action(i: usize) -> ActionModel {
    let x = 0.1 + 0.05 * i as f64;
    ActionModel {
        reach: stroke(x, 0.25),
        dwell_s: 0.3,
        carry: stroke(-0.1, x),
    }
}

/// An adapter that has seen part of a slow reach, so its spread is not zero.
fn warmed_adapter(current: &Stroke) -> Adapter {
    let mut adapter = Adapter::new(2, AdaptConfig::default());
    let slow: Vec<Lognormal> = current
        .axes
        .iter()
        .map(|a| Lognormal {
            mu: a.mu + 2f64.ln(),
            ..*a
        })
        .collect();
    for k in 1..120 {
        let t = k as f64 / 240.0;
        let obs = Observation {
            t,
            to_go: slow.iter().map(|a| a.d - a.travel(t)).collect(),
            velocity: slow.iter().map(|a| a.velocity(t)).collect(),
        };
        adapter.observe(current, &obs);
    }
    adapter
}

fn bench(c: &mut Criterion) {
    let current = action(0);
    let future: Vec<ActionModel> = (1..=5).map(action).collect();
    let adapter = warmed_adapter(&current.reach);
    let obs = Observation {
        t: 0.5,
        to_go: vec![0.08, 0.2],
        velocity: vec![0.12, 0.3],
    };

    c.bench_function("adapt/one_update", |b| {
        b.iter_batched_ref(
            || adapter.clone(),
            |a| a.observe(black_box(&current.reach), black_box(&obs)),
            criterion::BatchSize::SmallInput,
        )
    });
    let mut estimator = Estimator::new(EstimatorConfig::default(), 1);
    let now = CurrentAction {
        model: &current,
        phase: Phase::Reach,
        clock: 0.5,
    };
    c.bench_function("uncertainty/n500_current_plus_5", |b| {
        b.iter(|| estimator.estimate(black_box(&adapter), now, black_box(&future)))
    });
}

fn setup(c: &mut Criterion) {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../scenes/desktop_demonstrations.csv"
    );
    let Ok(text) = std::fs::read_to_string(path) else {
        eprintln!("{path}: not found; the setup benches need the repository's scenes");
        return;
    };
    let trials = read_csv(&text)
        .expect("the scene's demonstrations read")
        .trials;
    let mut group = c.benchmark_group("setup");
    group.sample_size(10);
    group.bench_function("nominal_per_axis_24_demonstrations", |b| {
        b.iter(|| fit_demonstrations(black_box(&trials)).expect("fits"))
    });
    group.bench_function("extract_strokes_24_demonstrations", |b| {
        b.iter(|| {
            for t in &trials {
                black_box(extract(&t.t, &t.x, &t.y, StrokeCount::Auto).expect("extracts"));
            }
        })
    });
    // As `tandem fit` runs them: the trials side by side on every core.
    group.bench_function("extract_strokes_24_demonstrations_side_by_side", |b| {
        b.iter(|| {
            let all: Vec<_> = trials
                .par_iter()
                .map(|t| extract(&t.t, &t.x, &t.y, StrokeCount::Auto).expect("extracts"))
                .collect();
            black_box(all)
        })
    });
    group.finish();
}

criterion_group!(benches, bench, setup);
criterion_main!(benches);
