//! Action recognition on seeded random table layouts: accuracy, and how long after the hand
//! starts moving the right action is named.

use crate::common::*;
use rand::rngs::ChaCha8Rng;
use rand::{RngExt, SeedableRng};
use tandem_human::observe::Observer;
use tandem_human::path::Vec2;
use tandem_human::recognize::{Recognizer, RecognizerConfig};
use tandem_human::worker::{ActionGeometry, WorkerProfile};

/// Five objects on a 0.8 × 0.5 m table at least 10 cm apart, and a hand start 15 cm or more
/// from each.
fn layout(rng: &mut ChaCha8Rng) -> (Vec<Vec2>, Vec2) {
    let mut objects: Vec<Vec2> = Vec::new();
    while objects.len() < 5 {
        let p = [rng.random_range(-0.4..0.4), rng.random_range(0.0..0.5)];
        if objects.iter().all(|o| dist(*o, p) > 0.1) {
            objects.push(p);
        }
    }
    loop {
        let hand = [rng.random_range(-0.4..0.4), rng.random_range(-0.2..0.0)];
        if objects.iter().all(|o| dist(*o, hand) > 0.15) {
            return (objects, hand);
        }
    }
}

struct Trial {
    correct: bool,
    /// From the hand's movement onset to the first recognition, and the reach's length.
    latency_s: f64,
    reach_s: f64,
}

fn run(seed: u64, profile: WorkerProfile) -> Trial {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (objects, hand) = layout(&mut rng);
    let target = rng.random_range(0..objects.len());
    let g = ActionGeometry {
        start: hand,
        object: objects[target],
        area: [0.0, 0.6],
    };
    let p = crate::common::worker(profile, seed)
        .unwrap()
        .perform(&g, 0.0);
    let mut observer = Observer::new(0.001, 9, seed + 7);
    let mut recognizer = Recognizer::new(
        objects.iter().copied().enumerate().collect(),
        RecognizerConfig::default(),
    );
    let mut onset = None;
    for k in 0.. {
        let t = k as f64 / RATE_HZ;
        let (pos, vel) = p.path.state(t);
        if onset.is_none() && (vel[0].hypot(vel[1])) > 0.02 {
            onset = Some(t);
        }
        if let Some(e) = observer.sample(t, pos) {
            if let Some(id) = recognizer.observe(&e) {
                let onset = onset.unwrap_or(0.0);
                return Trial {
                    correct: id == target,
                    latency_s: t - onset,
                    reach_s: p.arrive_s - onset,
                };
            }
        }
        assert!(t < p.arrive_s + 1.0, "seed {seed}: never recognised");
    }
    unreachable!()
}

fn report(name: &str, trials: &[Trial]) -> (f64, f64, f64) {
    let accuracy = trials.iter().filter(|t| t.correct).count() as f64 / trials.len() as f64;
    let mut latency: Vec<f64> = trials.iter().map(|t| t.latency_s * 1000.0).collect();
    latency.sort_by(f64::total_cmp);
    let median = latency[latency.len() / 2];
    let p90 = latency[latency.len() * 9 / 10];
    let fraction =
        trials.iter().map(|t| t.latency_s / t.reach_s).sum::<f64>() / trials.len() as f64;
    eprintln!(
        "{name}: {} layouts, accuracy {:.1} %, latency after onset median {median:.0} ms, 90th percentile {p90:.0} ms, mean {:.0} % of the reach",
        trials.len(),
        100.0 * accuracy,
        100.0 * fraction
    );
    (accuracy, median, fraction)
}

#[test]
fn recognises_the_action_early_in_the_reach() {
    let trials: Vec<Trial> = (0..200)
        .map(|s| run(s, WorkerProfile::efficient()))
        .collect();
    let (accuracy, median_ms, fraction) = report("efficient", &trials);
    // Measured: 99 % correct, median 375 ms after onset (about 40 % of the reach).
    assert!(accuracy >= 0.95, "accuracy {accuracy}");
    assert!(median_ms < 450.0, "median latency {median_ms} ms");
    assert!(
        fraction < 0.5,
        "recognised {fraction} of the way through the reach on average"
    );
    let lazy: Vec<Trial> = (0..100)
        .map(|s| run(1000 + s, WorkerProfile::lazy()))
        .collect();
    let (accuracy, _, _) = report("lazy", &lazy);
    // Measured: 95 %; slow hands dither more in heading before the speed builds up.
    assert!(accuracy >= 0.9, "lazy accuracy {accuracy}");
}
