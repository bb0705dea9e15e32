//! Online adaptation against simulated workers (eq. 4, eq. 5).

use crate::common::*;
use tandem_human::adapt::{scene_objective, AdaptConfig, Observation};
use tandem_human::model::{Beta, Stroke, DEFAULT_TOLERANCE_M};
use tandem_human::worker::{Motion, WorkerProfile};

fn fixed_tempo(s: f64) -> WorkerProfile {
    WorkerProfile {
        tempo: [s, s],
        jitter: 0.0,
        delay_s: [0.0, 0.0],
        idle: None,
        pace_change: None,
        noise_m: 0.001,
        motion: Motion::Lognormal,
    }
}

#[test]
fn a_slow_worker_is_caught_within_part_of_the_first_stroke() {
    let g = geometry();
    let stroke = reach_stroke(&g);
    let r = DEFAULT_TOLERANCE_M;
    // Before the velocity peak a slow stroke and a late one look alike; by half-way the
    // prediction is within 10% (measured: 3–9% for tempos 2–3, 8–13% at 40% of the way).
    for (tempo, seed) in [(2.5, 3), (2.5, 4), (2.0, 5), (3.0, 6), (2.5, 7), (3.0, 8)] {
        let p = crate::common::worker(fixed_tempo(tempo), seed)
            .unwrap()
            .perform(&g, 0.0);
        let truth = p.arrive_s - p.path.start_s();
        let nominal = stroke.completion_time(&[Beta::NOMINAL; 2], r);
        // The nominal model is off by 1 − 1/tempo: 50% for 2×, 60% for 2.5×.
        assert!(
            (nominal - truth).abs() >= (1.0 - 1.0 / tempo - 0.01) * truth,
            "nominal {nominal} vs true {truth}"
        );
        let mut adapter = adapter();
        adapt_reach(&mut adapter, &p, &g, 0.5 * truth, seed + 100);
        let adapted = stroke.completion_time(adapter.beta(), r);
        assert!(
            (adapted - truth).abs() < 0.1 * truth,
            "tempo {tempo}, seed {seed}, half-way through the stroke: adapted {adapted} vs true {truth}, β {:?}",
            adapter.beta()
        );
    }
}

#[test]
fn an_efficient_worker_leaves_beta_near_nominal() {
    let g = geometry();
    for seed in 20..25 {
        let p = crate::common::worker(WorkerProfile::efficient(), seed)
            .unwrap()
            .perform(&g, 0.0);
        let mut adapter = adapter();
        adapt_reach(&mut adapter, &p, &g, 10.0, seed + 100);
        for (b, truth) in adapter.beta().iter().zip(&p.beta) {
            assert!(
                (b.time_scale - truth.time_scale).abs() < 0.1,
                "seed {seed}: {b:?} vs {truth:?}"
            );
            assert!(
                (b.time_shift - truth.time_shift).abs() < 0.1,
                "seed {seed}: {b:?}"
            );
            assert!((b.amplitude_scale - 1.0).abs() < 0.1, "seed {seed}: {b:?}");
        }
    }
}

#[test]
fn the_scene_step_lowers_k() {
    let g = geometry();
    let p = crate::common::worker(fixed_tempo(2.5), 3)
        .unwrap()
        .perform(&g, 0.0);
    let mut adapter = adapter();
    let (ks, seen) = adapt_reach(&mut adapter, &p, &g, 1.0, 13);
    // The scene step lowers K at the observation it uses, nearly always (the velocity step
    // before it follows J2 alone and may raise it).
    let lowered = ks.iter().filter(|r| r.k_after <= r.k_velocity_step).count();
    assert!(
        lowered as f64 >= 0.95 * ks.len() as f64,
        "{lowered} of {}",
        ks.len()
    );
    // Over the last quarter of the observations, the adapted β explains them far better than
    // the nominal one would.
    let stroke = reach_stroke(&g);
    let c = AdaptConfig::default();
    let last = &seen[3 * seen.len() / 4..];
    let k_of = |b: &Beta| -> f64 {
        last.iter()
            .map(|o| {
                (0..2)
                    .map(|i| {
                        scene_objective(&stroke.axis(i), b, o.t, o.to_go[i], o.velocity[i], &c).0
                    })
                    .sum::<f64>()
            })
            .sum()
    };
    let adapted: f64 = ks[ks.len() - last.len()..].iter().map(|r| r.k_before).sum();
    let nominal = k_of(&Beta::NOMINAL);
    assert!(
        adapted < 0.25 * nominal,
        "K adapted {adapted}, nominal {nominal}"
    );

    // Repeated scene steps at one observation: K falls every time (the descent sign).
    let (t, to_go, v) = (0.3, 0.25, 0.1);
    let mut b = Beta::NOMINAL.to_array();
    let mut last = f64::INFINITY;
    for _ in 0..10 {
        let (k, dk) = scene_objective(&stroke.axis(0), &Beta::from_array(b), t, to_go, v, &c);
        assert!(k < last, "K rose: {k} after {last}");
        last = k;
        for j in 0..3 {
            b[j] -= k * dk[j] / (dk[j] * dk[j] + c.scene_damping[j]);
        }
    }
}

#[test]
fn beta_learned_on_one_action_rescales_the_others() {
    // A lazy worker's first reach teaches β; its next action is predicted from it.
    let g = geometry();
    let mut worker = crate::common::worker(fixed_tempo(2.5), 8).unwrap();
    let first = worker.perform(&g, 0.0);
    let mut adapter = adapter();
    adapt_reach(&mut adapter, &first, &g, 10.0, 108);

    let next_geometry = tandem_human::worker::ActionGeometry {
        start: g.area,
        object: [0.25, -0.1],
        area: [0.4, 0.3],
    };
    let next = worker.perform(&next_geometry, first.end_s);
    let truth = next.end_s - next.path.start_s();
    let d = |a: [f64; 2], b: [f64; 2]| [b[0] - a[0], b[1] - a[1]];
    let model = tandem_human::model::ActionModel {
        reach: tandem_human::model::Stroke::toward(
            &timing(),
            &d(next_geometry.start, next_geometry.object),
        ),
        dwell_s: action().dwell_s,
        carry: tandem_human::model::Stroke::toward(
            &timing(),
            &d(next_geometry.object, next_geometry.area),
        ),
    };
    let r = DEFAULT_TOLERANCE_M;
    let nominal = model.duration(&[Beta::NOMINAL; 2], r);
    let adapted = model.duration(adapter.beta(), r);
    assert!(
        (adapted - truth).abs() < 0.1 * truth,
        "adapted {adapted}, true {truth}"
    );
    assert!(
        (nominal - truth).abs() > 0.5 * truth,
        "nominal {nominal}, true {truth}"
    );
}

/// β scales every stroke of a movement: a worker twice as slow (and a little late) performing
/// a movement of two strokes (a primary one over 80 % of the way, a correction over the rest)
/// is caught half-way through it by the adapter on the two-stroke model, within 10 % of when
/// the movement ends (measured 2.4 %). On the primary stroke alone (the model without its
/// correction) the same observations leave the prediction further off (measured 8.4 %).
#[test]
fn beta_scales_every_stroke_of_a_movement() {
    let timing = Stroke::corrected_example();
    let displacement = [0.3, -0.2];
    let two = Stroke::toward(&timing, &displacement);
    let one = Stroke::toward(&Stroke::unbounded(timing.axes.clone()), &displacement);
    let worker = [Beta {
        time_scale: 2.0,
        time_shift: 0.05,
        amplitude_scale: 1.0,
    }; 2];
    let r = DEFAULT_TOLERANCE_M;
    // β scales both strokes: without a shift, twice as slow ends exactly twice as late, and
    // the velocity is the two performed strokes' sum.
    let slower = [Beta {
        time_scale: 2.0,
        ..Beta::NOMINAL
    }; 2];
    let nominal_end = two.completion_time(&[Beta::NOMINAL; 2], r);
    assert!((two.completion_time(&slower, r) - 2.0 * nominal_end).abs() < 1e-9);
    let mut v = Vec::new();
    two.velocity(&worker, 0.9, &mut v);
    let by_hand = worker[0].apply(&two.axes[0]).velocity(0.9)
        + worker[0].apply(&two.further[0][0]).velocity(0.9);
    assert!((v[0] - by_hand).abs() < 1e-12);
    let truth = two.completion_time(&worker, r);
    let predicted = |model: &Stroke| {
        let mut adapter = adapter();
        let (mut v, mut x) = (Vec::new(), Vec::new());
        for k in 1..=(0.5 * truth * 240.0) as usize {
            let t = k as f64 / 240.0;
            two.velocity(&worker, t, &mut v);
            two.travel(&worker, t, &mut x);
            let obs = Observation {
                t,
                to_go: vec![displacement[0] - x[0], displacement[1] - x[1]],
                velocity: v.clone(),
            };
            adapter.observe(model, &obs);
        }
        model.completion_time(adapter.beta(), r)
    };
    let error = |model: &Stroke| (predicted(model) / truth - 1.0).abs();
    let (with_correction, without) = (error(&two), error(&one));
    assert!(with_correction < 0.1, "two strokes: {with_correction}");
    assert!(
        without > 2.0 * with_correction,
        "one stroke {without}, two {with_correction}"
    );
}
