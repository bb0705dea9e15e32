//! Multi-stroke extraction: known strokes come back, real recordings are explained better than
//! an outside extractor explains them, and bad data get a named error.

use rand::rngs::ChaCha8Rng;
use rand::SeedableRng;
use rand_distr::{Distribution, Normal};
use tandem_human::extract::{extract, ExtractError, Extraction, StrokeCount};
use tandem_human::planar::{Movement, PlanarStroke};
use tandem_human::trajectory::read_csv;

/// A reach that curves, a second stroke that turns the other way while the first ends, and a
/// small late correction: the kind of movement one lognormal per axis cannot express.
fn three_strokes() -> Movement {
    Movement {
        start: [0.10, 0.20],
        strokes: vec![
            PlanarStroke {
                d: 0.30,
                t0: -0.05,
                mu: -1.0,
                sigma: 0.30,
                theta_s: 0.2,
                theta_e: 0.9,
            },
            PlanarStroke {
                d: 0.15,
                t0: 0.30,
                mu: -1.2,
                sigma: 0.25,
                theta_s: 2.2,
                theta_e: 1.6,
            },
            PlanarStroke {
                d: 0.04,
                t0: 0.75,
                mu: -1.6,
                sigma: 0.22,
                theta_s: -0.8,
                theta_e: -0.6,
            },
        ],
    }
}

/// `m` sampled at `rate_hz` for `duration_s` from t = 10 s, with Gaussian position noise.
fn record(m: &Movement, rate_hz: f64, duration_s: f64, noise_m: f64, seed: u64) -> [Vec<f64>; 3] {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let noise = Normal::new(0.0, noise_m).unwrap();
    let n = (duration_s * rate_hz) as usize;
    let (mut t, mut x, mut y) = (Vec::new(), Vec::new(), Vec::new());
    for k in 0..n {
        let time = k as f64 / rate_hz;
        let p = m.position(time);
        t.push(10.0 + time);
        x.push(p[0] + noise.sample(&mut rng));
        y.push(p[1] + noise.sample(&mut rng));
    }
    [t, x, y]
}

fn run(data: &[Vec<f64>; 3], count: StrokeCount) -> Extraction {
    extract(&data[0], &data[1], &data[2], count).unwrap()
}

fn peak_time(s: &PlanarStroke) -> f64 {
    s.t0 + (s.mu - s.sigma * s.sigma).exp()
}

#[test]
fn known_strokes_come_back() {
    let truth = three_strokes();
    let data = record(&truth, 100.0, 1.6, 1e-4, 1);
    let e = run(&data, StrokeCount::Exactly(3));
    assert_eq!(e.movement.strokes.len(), 3);
    assert!(e.snr_trajectory_db > 40.0, "{e:?}");
    // Each stroke where it was, on the recording's clock (it starts at 10 s).
    for (want, got) in truth.strokes.iter().zip(&e.movement.strokes) {
        let mid = |s: &PlanarStroke| s.angle(peak_time(s));
        assert!(
            (peak_time(want) + 10.0 - peak_time(got)).abs() < 0.01,
            "{want:?} vs {got:?}"
        );
        assert!(
            (want.d - got.d).abs() < 0.05 * want.d,
            "{want:?} vs {got:?}"
        );
        assert!((mid(want) - mid(got)).abs() < 0.05, "{want:?} vs {got:?}");
        assert!((want.sigma - got.sigma).abs() < 0.05, "{want:?} vs {got:?}");
    }
    // Left to choose, the extraction stops once a stroke no longer buys its decibel: the
    // three, perhaps one more for the noise, never a stroke for every wiggle.
    let auto = run(&data, StrokeCount::Auto);
    let n = auto.movement.strokes.len();
    assert!((3..=4).contains(&n), "{n} strokes: {auto:?}");
    assert!(auto.snr_trajectory_db >= e.snr_trajectory_db - 0.5);
    assert!(auto.r2.iter().all(|r| r.unwrap() > 0.9999), "{auto:?}");
}

#[test]
fn one_stroke_is_one_stroke() {
    let single = Movement {
        start: [0.0, 0.0],
        strokes: vec![three_strokes().strokes[0]],
    };
    let e = run(&record(&single, 120.0, 1.2, 1e-4, 2), StrokeCount::Auto);
    assert_eq!(e.movement.strokes.len(), 1, "{e:?}");
    let s = &e.movement.strokes[0];
    assert!(
        (s.d - 0.30).abs() < 0.005 && (s.theta_e - s.theta_s - 0.7).abs() < 0.05,
        "{s:?}"
    );
}

/// Real recorded reaches (GunPoint, see `tests/data/README.md`) against the R² and trajectory
/// SNR an independent Robust XZero extractor reaches on the same trials
/// (`tests/data/gunpoint_rxzero.csv`): the joint refinement explains every trial at least as
/// well, and all of them to R² 0.999.
#[test]
fn real_reaches_are_explained_better_than_an_outside_extractor_explains_them() {
    let data = |name: &str| {
        std::fs::read_to_string(format!("{}/tests/data/{name}", env!("CARGO_MANIFEST_DIR")))
            .unwrap()
    };
    let trials = read_csv(&data("gunpoint_point_reach.csv")).unwrap().trials;
    let reference: Vec<(String, f64, f64)> = data("gunpoint_rxzero.csv")
        .lines()
        .skip(1)
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            (f[0].into(), f[2].parse().unwrap(), f[3].parse().unwrap())
        })
        .collect();
    assert_eq!(reference.len(), trials.len());
    let mut snrs = Vec::new();
    for (trial, (name, r2, snr)) in trials.iter().zip(&reference) {
        assert_eq!(&trial.name, name);
        let e = extract(&trial.t, &trial.x, &trial.y, StrokeCount::Auto).unwrap();
        let ours = e.r2[0].unwrap();
        assert!(
            ours >= *r2 && ours > 0.999,
            "trial {name}: R² {ours} vs {r2}"
        );
        assert!(e.snr_trajectory_db >= *snr, "trial {name}: {e:?}");
        // The recording has no y: nothing moves there, no stroke pretends it does.
        assert_eq!(e.r2[1], None);
        assert!(trial
            .t
            .iter()
            .all(|t| e.movement.position(*t)[1].abs() < 1e-9));
        snrs.push(e.snr_trajectory_db);
    }
    snrs.sort_by(f64::total_cmp);
    assert!(snrs[snrs.len() / 2] >= 30.0, "{snrs:?}");
}

/// Fast recordings are searched on thinned samples; a short fast one, too short to thin, is
/// searched on all of them (it once left a single sample to search and panicked), and a fast
/// long one is explained as well as a slow one.
#[test]
fn short_and_fast_recordings_are_extracted() {
    // The last: 19 samples at 100 Hz thin to exactly 10, room for one stroke only.
    for (duration_s, rate_hz) in [
        (0.02, 500.0),
        (0.012, 1000.0),
        (0.015, 2000.0),
        (0.19, 100.0),
    ] {
        let data = record(&three_strokes(), rate_hz, duration_s, 0.0, 3);
        let counts = [
            StrokeCount::Auto,
            StrokeCount::Exactly(1),
            StrokeCount::Exactly(2),
        ];
        let n = data[0].len();
        for count in counts {
            let e = extract(&data[0], &data[1], &data[2], count);
            // Two strokes need twelve samples; fewer get the named error, never a panic.
            if count == StrokeCount::Exactly(2) && n < 12 {
                assert!(matches!(e, Err(ExtractError::StrokeCount { .. })), "{e:?}");
            } else {
                // A fragment of a stroke, its velocities estimated over 7 samples: still
                // explained (measured: R² 0.973 and up, the least for 10 samples).
                let e = e.unwrap_or_else(|e| panic!("{n} samples at {rate_hz} Hz: {e}"));
                assert!(
                    e.r2.iter().all(|r| r.is_some_and(|r| r > 0.95)),
                    "{n} samples at {rate_hz} Hz, {count:?}: {e:?}"
                );
            }
        }
    }
    let thinned = run(
        &record(&three_strokes(), 480.0, 1.6, 1e-4, 4),
        StrokeCount::Auto,
    );
    assert!(thinned.snr_trajectory_db > 40.0, "{thinned:?}");
}

#[test]
fn ill_conditioned_data_get_a_named_error() {
    let [t, x, y] = record(&three_strokes(), 100.0, 0.5, 0.0, 0);
    let err = |t: &[f64], x: &[f64], y: &[f64]| extract(t, x, y, StrokeCount::Auto).unwrap_err();
    assert_eq!(
        err(&t[..5], &x[..5], &y[..5]),
        ExtractError::TooShort { got: 5, min: 10 }
    );
    let mut bad = x.clone();
    bad[7] = f64::NAN;
    assert_eq!(err(&t, &bad, &y), ExtractError::NotFinite { index: 7 });
    let mut back = t.clone();
    back[4] = back[2];
    assert!(matches!(
        err(&back, &x, &y),
        ExtractError::TimeNotIncreasing { index: 4, .. }
    ));
    let still = vec![0.3; t.len()];
    assert_eq!(err(&t, &still, &still), ExtractError::Flat);
    assert!(matches!(err(&t, &x[1..], &y), ExtractError::Shape { .. }));
    let too_many = extract(&t, &x, &y, StrokeCount::Exactly(50)).unwrap_err();
    assert_eq!(
        too_many.to_string(),
        "50 strokes asked for: between 1 and 8 for 50 samples"
    );
}
