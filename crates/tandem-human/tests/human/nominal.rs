//! The nominal model fitted to demonstrations: a hand's speed bound, when the demonstrations
//! show one.

use std::path::Path;

use rand::rngs::ChaCha8Rng;
use rand::{RngExt, SeedableRng};
use rand_distr::{Distribution, Normal};
use tandem_human::model::{stretch_in_time, ActionModel, Beta, Stroke, DEFAULT_TOLERANCE_M};
use tandem_human::nominal::{
    fit_demonstrations, fit_demonstrations_with, FittedDemonstrations, NominalModel,
};
use tandem_human::trajectory::{read_csv, write_csv, Trial};
use tandem_human::worker::{demonstrate, ActionGeometry, Worker, WorkerProfile};

/// Reaches and carries across a bench: half of them 0.2–0.4 m long, half 0.9–1.5 m (which the
/// simulated hand's speed bound stretches).
fn bench_geometries(n: usize, seed: u64) -> Vec<ActionGeometry> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut step = |from: [f64; 2], long: bool| {
        let length = if long {
            rng.random_range(0.9..1.5)
        } else {
            rng.random_range(0.2..0.4)
        };
        let angle: f64 = rng.random_range(-1.2..1.2);
        [
            from[0] + length * angle.cos(),
            from[1] + length * angle.sin(),
        ]
    };
    (0..n)
        .map(|i| {
            let start = [-0.5, -0.4];
            let object = step(start, i % 2 == 0);
            let area = step(object, i % 4 < 2);
            ActionGeometry {
                start,
                object,
                area,
            }
        })
        .collect()
}

/// Demonstrations of the efficient worker on the bench's long and short strokes: many of them
/// peak at the hand's speed bound, the model finds it (between 1.8 and 2.0 m/s: the simulated
/// hand's 1.9), fits its timing to the strokes under it, and predicts every action's duration within
/// 20 % of what the worker took (measured: the long ones 10–16 % short, the short ones within
/// 4 %). The bound is what makes the long ones right: with the same timing and no bound they
/// would be predicted far too fast. (Before the bound, one timing fitted to every stroke
/// predicted the short actions at up to 2.2× the worker's time.)
#[test]
fn a_hand_speed_bound_in_the_demonstrations_is_found_and_predicts_long_actions() {
    let profile = WorkerProfile::efficient();
    let geometries = bench_geometries(24, 7);
    let trials = demonstrate(&profile, &geometries, 120.0, 0.001, 3).unwrap();
    let model =
        NominalModel::from_demonstrations_csv(Path::new("bench.csv"), &write_csv(&trials)).unwrap();
    let bound = model.speed_bound_mps.expect("a bound");
    assert!((1.8..2.0).contains(&bound), "{bound}");
    let unbounded = NominalModel {
        speed_bound_mps: None,
        ..model.clone()
    };
    // The worker's own times for the same actions (the same draws as the demonstrations).
    let mut worker = Worker::new(profile, 3).unwrap();
    let nominal = [Beta::NOMINAL; 2];
    let error = |m: &NominalModel, g: &ActionGeometry, took: f64| {
        let predicted = m
            .action(g.start, g.object, g.area)
            .duration(&nominal, DEFAULT_TOLERANCE_M);
        (predicted / took - 1.0).abs()
    };
    let (mut worst, mut worst_unbounded): (f64, f64) = (0.0, 0.0);
    for g in &geometries {
        let took = worker.perform(g, 0.0).release_s;
        worst = worst.max(error(&model, g, took));
        worst_unbounded = worst_unbounded.max(error(&unbounded, g, took));
    }
    assert!(worst < 0.2, "worst relative error {worst}");
    assert!(worst_unbounded > 0.3, "without the bound {worst_unbounded}");
}

/// The desk's demonstrations (short strokes, their peak speeds spread out) show no bound, and
/// the desk's model is what it was.
#[test]
fn the_desks_demonstrations_show_no_speed_bound() {
    let path =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes/desktop_demonstrations.csv");
    let text = std::fs::read_to_string(&path).unwrap();
    let model = NominalModel::from_demonstrations_csv(&path, &text).unwrap();
    assert_eq!(model.speed_bound_mps, None);
}

/// The planner's cheap peak (sampled between the axes' own peaks) is the simulated worker's
/// (sampled over the whole stroke) to within 0.2 %, on strokes of every direction and length.
#[test]
fn the_planners_peak_speed_is_the_whole_strokes() {
    let timing = tandem_human::model::Stroke::example();
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    for _ in 0..200 {
        let d = [rng.random_range(-1.5..1.5), rng.random_range(-1.5..1.5)];
        let s = tandem_human::model::Stroke::toward(&timing, &d);
        let (cheap, whole) = (
            s.planar_peak_speed(),
            tandem_human::model::planar_peak_speed(&s.axes),
        );
        assert!(
            (cheap / whole - 1.0).abs() < 2e-3,
            "{d:?}: {cheap} vs {whole}"
        );
    }
}

/// The same for movements of two strokes (a primary one and a correction overlapping its end;
/// a second stroke back against the first): the cheap peak is the whole movement's, sampled
/// densely from its start to its end, to within 0.2 %.
#[test]
fn the_planners_peak_speed_is_the_whole_movements() {
    // And one whose second stroke moves back against the first, peaking before it: the sum
    // then peaks after both (sampled between their peaks only, 3 % low).
    let mut back = Stroke::corrected_example();
    for a in &mut back.axes {
        a.d = 1.3;
    }
    for c in &mut back.further[0] {
        c.d = -0.3;
        c.t0 = 0.0;
    }
    let nominal = [Beta::NOMINAL; 2];
    let mut rng = ChaCha8Rng::seed_from_u64(6);
    for (i, timing) in std::iter::repeat_n([Stroke::corrected_example(), back], 50)
        .flatten()
        .enumerate()
    {
        let start = if i % 2 == 0 { -0.1 } else { -0.2 };
        let d = [rng.random_range(-1.5..1.5), rng.random_range(-1.5..1.5)];
        let s = tandem_human::model::Stroke::toward(&timing, &d);
        let end = s.completion_time(&nominal, 1e-4);
        let mut v = Vec::new();
        let whole = (0..=4000)
            .map(|k| {
                s.velocity(&nominal, start + (end - start) * k as f64 / 4000.0, &mut v);
                v[0].hypot(v[1])
            })
            .fold(0.0, f64::max);
        let cheap = s.planar_peak_speed();
        assert!(
            (cheap / whole - 1.0).abs() < 2e-3,
            "{d:?}: {cheap} vs {whole}"
        );
    }
}

/// A slow worker's long reach stays under the hand's speed bound: the bound applies after the
/// worker's β, as it does to the simulated hand. Given each action's own β, the model predicts
/// the bench actions of the lazy worker (S_t 2–3, long strokes far under the bound) and of one
/// between (S_t 1.2–1.6 and 0.1–0.3 s delays, some long strokes at the bound and some under it)
/// within 12 % (measured: 5.4 and 9.4 %), better than either alternative. Slowing every long
/// stroke to the bound first and applying β after, as the model once did, is off by up to 90 %
/// (lazy) and 25 % (between); leaving the bound out, by up to 8 % and 45 %.
#[test]
fn the_speed_bound_applies_after_the_workers_tempo() {
    let trials = demonstrate(
        &WorkerProfile::efficient(),
        &bench_geometries(24, 7),
        120.0,
        0.001,
        3,
    )
    .unwrap();
    let model =
        NominalModel::from_demonstrations_csv(Path::new("bench.csv"), &write_csv(&trials)).unwrap();
    let bound = model.speed_bound_mps.expect("a bound");
    // The old composition: each stroke slowed to the bound at the nominal tempo, then β.
    let bound_first = |s: &Stroke| {
        let mut axes = s.axes.clone();
        let c = s.planar_peak_speed() / bound;
        if c > 1.0 {
            stretch_in_time(&mut axes, c);
        }
        Stroke::unbounded(axes)
    };
    let between = WorkerProfile {
        tempo: [1.2, 1.6],
        delay_s: [0.1, 0.3],
        ..WorkerProfile::efficient()
    };
    for (name, profile) in [("lazy", WorkerProfile::lazy()), ("between", between)] {
        let mut worker = Worker::new(profile, 4).unwrap();
        let mut worst = [0.0_f64; 3];
        for g in &bench_geometries(24, 8) {
            let done = worker.perform(g, 0.0);
            let m = model.action(g.start, g.object, g.area);
            let old = ActionModel {
                reach: bound_first(&m.reach),
                carry: bound_first(&m.carry),
                ..m.clone()
            };
            let none = ActionModel {
                reach: Stroke::unbounded(m.reach.axes.clone()),
                carry: Stroke::unbounded(m.carry.axes.clone()),
                ..m.clone()
            };
            for (w, m) in worst.iter_mut().zip([&m, &old, &none]) {
                let e = m.duration(&done.beta, DEFAULT_TOLERANCE_M) / done.release_s - 1.0;
                *w = w.max(e.abs());
            }
        }
        let [after, first, unbounded] = worst;
        assert!(after < 0.12, "{name}: worst relative error {after}");
        assert!(after < first.min(unbounded), "{name}: {worst:?}");
        let (first_at_least, unbounded_at_least) = if name == "lazy" {
            (0.5, 0.0)
        } else {
            (0.2, 0.3)
        };
        assert!(first > first_at_least, "{name}: bound first {first}");
        assert!(
            unbounded > unbounded_at_least,
            "{name}: no bound {unbounded}"
        );
    }
}

/// A person whose every movement is two strokes: a primary one over 80 % of the way and a
/// correction over the rest that starts as the primary slows (the same timing whatever the
/// length, as the kinematic theory has it). Recorded at 120 Hz with 1 mm noise from random
/// starts, objects and areas of a desk.
const TRUE_DWELL_S: f64 = 0.25;

fn two_stroke_demonstrations(n: usize, seed: u64) -> (Vec<Trial>, Vec<(ActionGeometry, f64)>) {
    let timing = Stroke::corrected_example();
    let dwell_s = TRUE_DWELL_S;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let noise = Normal::new(0.0, 0.001).unwrap();
    let mut trials = Vec::new();
    let mut truth = Vec::new();
    for i in 0..n {
        // Reaches and carries of 15 cm or more (a shorter one has no still dwell to cut at).
        let mut point = || [rng.random_range(-0.3..0.3), rng.random_range(-0.45..-0.15)];
        let far = |a: [f64; 2], b: [f64; 2]| (a[0] - b[0]).hypot(a[1] - b[1]) >= 0.15;
        let g = loop {
            let g = ActionGeometry {
                start: point(),
                object: point(),
                area: point(),
            };
            if far(g.start, g.object) && far(g.object, g.area) {
                break g;
            }
        };
        let stroke = |from: [f64; 2], to: [f64; 2]| {
            Stroke::toward(&timing, &[to[0] - from[0], to[1] - from[1]])
        };
        let (reach, carry) = (stroke(g.start, g.object), stroke(g.object, g.area));
        let nominal = [Beta::NOMINAL; 2];
        let r = DEFAULT_TOLERANCE_M;
        let (reach_s, carry_s) = (
            reach.completion_time(&nominal, r),
            carry.completion_time(&nominal, r),
        );
        // The model's clock starts where a stroke's speed first reaches a tenth of its peak
        // (the demonstrations are aligned there): its durations count from there.
        let lead = |s: &Stroke| {
            let speed = |t: f64| {
                let mut v = Vec::new();
                s.velocity(&nominal, t, &mut v);
                v[0].hypot(v[1])
            };
            let peak = (0..2000)
                .map(|k| speed(k as f64 * 1e-3))
                .fold(0.0, f64::max);
            (0..2000)
                .map(|k| k as f64 * 1e-3)
                .find(|t| speed(*t) >= 0.1 * peak)
                .unwrap_or(0.0)
        };
        truth.push((g, reach_s - lead(&reach) + carry_s - lead(&carry)));
        let (still, dt) = (0.2, 1.0 / 120.0);
        let length = still + reach_s + dwell_s + carry_s + still;
        let mut trial = Trial {
            name: format!("{i:03}"),
            first_line: 0,
            t: Vec::new(),
            x: Vec::new(),
            y: Vec::new(),
        };
        let mut travel = Vec::new();
        for k in 0..=(length / dt) as usize {
            let t = k as f64 * dt;
            let (from, s, clock) = if t < still + reach_s {
                (g.start, &reach, t - still)
            } else if t < still + reach_s + dwell_s {
                (g.start, &reach, reach_s + 1.0)
            } else {
                (g.object, &carry, t - still - reach_s - dwell_s)
            };
            s.travel(&nominal, clock, &mut travel);
            trial.t.push(t);
            trial.x.push(from[0] + travel[0] + noise.sample(&mut rng));
            trial.y.push(from[1] + travel[1] + noise.sample(&mut rng));
        }
        trials.push(trial);
    }
    (trials, truth)
}

/// Demonstrations of movements of two strokes give a nominal model of two strokes, which
/// predicts every action's strokes within 5 % of the time they took (measured 3.7 %) and the
/// whole action, with its fitted dwell (0.33 s: the still stretch holds the strokes' slow
/// ends, as on the desk), within 10 % (8.5 %); one stroke per axis, fitted to the same
/// demonstrations, explains them worse (16.1 against 11.2 dB; a second stroke must buy 1 dB)
/// and predicts far worse (strokes up to 183 % off, whole actions 160 %: a σ of 0.7 spreads
/// the one stroke over the correction's tail). The time taken is the generator's strokes'
/// from where they reach a tenth of their peak speed, as the fit's clock starts. The desk's and the bench's demonstrations (one stroke per axis,
/// recorded from the efficient worker) keep one stroke.
#[test]
fn demonstrations_of_two_stroke_movements_give_a_two_stroke_model() {
    let (trials, truth) = two_stroke_demonstrations(24, 5);
    let two = fit_demonstrations(&trials).unwrap();
    let one = fit_demonstrations_with(&trials, 1).unwrap();
    assert_eq!(two.fit.stroke.further.len(), 1, "{:?}", two.fit.stroke);
    assert!(one.fit.stroke.further.is_empty());
    // The strokes are the generator's: the shares, the correction's lag after the primary
    // (the fit's clock starts elsewhere), the timings.
    for axis in 0..2 {
        let [p, c] = [&two.fit.stroke.axes[axis], &two.fit.stroke.further[0][axis]];
        let share = p.d / (p.d + c.d);
        let lag = c.t0 - p.t0;
        let close = (share - 0.8).abs() < 0.05
            && (lag - 0.5).abs() < 0.1
            && (p.mu + 0.9).abs() < 0.15
            && (c.mu + 1.5).abs() < 0.15
            && (p.sigma - 0.3).abs() < 0.05
            && (c.sigma - 0.25).abs() < 0.08;
        assert!(close, "axis {axis}: {p:?} {c:?}");
    }
    assert!(
        two.fit.snr_db > one.fit.snr_db + 1.0,
        "two strokes {:.1} dB, one {:.1} dB",
        two.fit.snr_db,
        one.fit.snr_db
    );
    let model = |f: &FittedDemonstrations| NominalModel {
        timing: f.fit.stroke.clone(),
        dwell_s: f.dwell_s,
        speed_bound_mps: f.bound.map(|b| b.0),
        source: tandem_human::nominal::Source::Strokes {
            path: "test".into(),
        },
    };
    // The worst relative error over the actions, of the strokes alone (`with_dwell`: false)
    // or of the whole action, with the model's fitted dwell against the person's true one.
    let worst = |m: &NominalModel, with_dwell: bool| {
        truth
            .iter()
            .map(|(g, strokes_s)| {
                let action = m.action(g.start, g.object, g.area);
                let whole = action.duration(&[Beta::NOMINAL; 2], DEFAULT_TOLERANCE_M);
                let (predicted, took) = match with_dwell {
                    true => (whole, strokes_s + TRUE_DWELL_S),
                    false => (whole - action.dwell_s, *strokes_s),
                };
                (predicted / took - 1.0).abs()
            })
            .fold(0.0, f64::max)
    };
    let (strokes_two, strokes_one) = (worst(&model(&two), false), worst(&model(&one), false));
    assert!(strokes_two < 0.05, "two strokes: {strokes_two}");
    assert!(
        strokes_one > 10.0 * strokes_two,
        "one stroke {strokes_one}, two {strokes_two}"
    );
    let (whole_two, whole_one) = (worst(&model(&two), true), worst(&model(&one), true));
    assert!(whole_two < 0.1, "two strokes, whole actions: {whole_two}");
    assert!(
        whole_one > 10.0 * whole_two,
        "one stroke {whole_one}, two {whole_two}"
    );
    for scene in ["desktop_demonstrations.csv", "bench_demonstrations.csv"] {
        let path = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../scenes")
            .join(scene);
        let text = std::fs::read_to_string(&path).unwrap();
        let recorded = read_csv(&text).unwrap();
        let fitted = fit_demonstrations(&recorded.trials).unwrap();
        assert!(fitted.fit.stroke.further.is_empty(), "{scene}");
    }
}
