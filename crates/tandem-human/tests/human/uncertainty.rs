//! The sampling estimate of the human's durations: wide when the worker deviates, narrow
//! when the model fits, and reproducible.

use crate::common::*;
use tandem_human::adapt::Adapter;
use tandem_human::model::{ActionModel, Phase, Stroke};
use tandem_human::uncertainty::{CurrentAction, DurationEstimate, Estimator, EstimatorConfig};
use tandem_human::worker::{IdleSpec, WorkerProfile};

fn future() -> Vec<ActionModel> {
    (0..4)
        .map(|i| {
            let d = [0.2 + 0.05 * i as f64, -0.15];
            ActionModel {
                reach: Stroke::toward(&timing(), &d),
                dwell_s: 0.3,
                carry: Stroke::toward(&timing(), &[-0.1, 0.3]),
            }
        })
        .collect()
}

/// The adapter after observing a worker's reach up to `fraction` of it, and that clock.
fn observed(profile: WorkerProfile, seed: u64, fraction: f64) -> (Adapter, f64) {
    let g = geometry();
    let p = crate::common::worker(profile, seed)
        .unwrap()
        .perform(&g, 0.0);
    let until = fraction * (p.arrive_s - p.path.start_s());
    let mut adapter = adapter();
    adapt_reach(&mut adapter, &p, &g, until, seed + 1000);
    (adapter, until)
}

/// The estimate from `observed`, with an estimator seeded by `draws`.
fn estimate(adapter: &Adapter, clock: f64, draws: u64) -> DurationEstimate {
    let model = ActionModel {
        reach: reach_stroke(&geometry()),
        ..action()
    };
    let current = CurrentAction {
        model: &model,
        phase: Phase::Reach,
        clock,
    };
    Estimator::new(EstimatorConfig::default(), draws).estimate(adapter, current, &future())
}

fn estimate_after(profile: WorkerProfile, seed: u64, fraction: f64) -> DurationEstimate {
    let (adapter, clock) = observed(profile, seed, fraction);
    estimate(&adapter, clock, 42)
}

fn mean_future_sigma(e: &DurationEstimate) -> f64 {
    e.future.iter().map(|f| f.1).sum::<f64>() / e.future.len() as f64
}

fn idler() -> WorkerProfile {
    // Stops for 5 s part-way through the first stroke.
    WorkerProfile {
        idle: Some(IdleSpec {
            action: [0, 0],
            duration_s: [5.0, 5.0],
        }),
        ..WorkerProfile::efficient()
    }
}

#[test]
fn sigma_is_small_when_the_worker_fits_the_model() {
    for seed in 0..3 {
        for fraction in [0.3, 0.6, 0.9] {
            let e = estimate_after(WorkerProfile::efficient(), seed, fraction);
            assert!(
                e.remaining_sigma_s < 0.15,
                "seed {seed} at {fraction}: {e:?}"
            );
            assert!(
                mean_future_sigma(&e) < 0.15,
                "seed {seed} at {fraction}: {e:?}"
            );
        }
    }
}

#[test]
fn sigma_grows_when_the_worker_deviates() {
    let efficient: f64 = (0..3)
        .map(|s| estimate_after(WorkerProfile::efficient(), s, 0.3).remaining_sigma_s)
        .fold(0.0, f64::max);
    for seed in 0..3 {
        // A lazy worker, while the model is being adapted to it.
        let lazy = estimate_after(WorkerProfile::lazy(), seed, 0.3);
        assert!(
            lazy.remaining_sigma_s > 2.0 * efficient,
            "seed {seed}: lazy {lazy:?} vs efficient {efficient}"
        );
        assert!(
            mean_future_sigma(&lazy) > 2.0 * efficient,
            "seed {seed}: lazy {lazy:?}"
        );
        // A worker idling mid-stroke (the pause covers 20–70% of this stroke's time).
        let idle = estimate_after(idler(), seed, 0.5);
        assert!(
            idle.remaining_sigma_s > 2.0 * efficient,
            "seed {seed}: idle {idle:?} vs efficient {efficient}"
        );
    }
}

#[test]
fn the_same_seed_gives_the_same_numbers() {
    let a = estimate_after(WorkerProfile::lazy(), 4, 0.3);
    assert_eq!(a, estimate_after(WorkerProfile::lazy(), 4, 0.3));
    let (adapter, clock) = observed(WorkerProfile::lazy(), 4, 0.3);
    let (same, other) = (estimate(&adapter, clock, 42), estimate(&adapter, clock, 43));
    assert_eq!(same, a);
    assert_ne!(
        other.remaining_sigma_s, same.remaining_sigma_s,
        "another seed, other draws"
    );
    assert_eq!(
        other.remaining_s, same.remaining_s,
        "the nominal values do not depend on the draws"
    );
}
