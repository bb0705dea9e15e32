//! The nominal model fitted to demonstrations: a hand's speed bound, when the demonstrations
//! show one.

use std::path::Path;

use rand::rngs::ChaCha8Rng;
use rand::{RngExt, SeedableRng};
use tandem_human::model::{stretch_in_time, ActionModel, Beta, Stroke, DEFAULT_TOLERANCE_M};
use tandem_human::nominal::NominalModel;
use tandem_human::trajectory::write_csv;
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
