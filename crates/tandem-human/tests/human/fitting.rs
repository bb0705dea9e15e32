//! Levenberg–Marquardt fitting: synthetic round trips, and the awkward features of recorded
//! motion (a pause before the movement, a corrective sub-movement, quantised positions).

use rand::rngs::ChaCha8Rng;
use rand::SeedableRng;
use rand_distr::{Distribution, Normal};
use tandem_human::fit::{fit_stroke, FitError, VelocityTrial};
use tandem_human::lognormal::Lognormal;
use tandem_human::observe::velocities;

const TRUE_X: Lognormal = Lognormal {
    d: 0.25,
    t0: -0.05,
    mu: -0.6,
    sigma: 0.3,
};
const TRUE_Y: Lognormal = Lognormal {
    d: -0.12,
    t0: -0.03,
    mu: -0.7,
    sigma: 0.25,
};

/// A trial sampled at `hz` over `duration` s: positions from the profiles plus `extra`, with
/// Gaussian noise, optionally rounded to a grid of `quantum` metres; velocities from them.
fn trial(
    axes: &[Lognormal],
    hz: f64,
    duration: f64,
    noise: f64,
    quantum: f64,
    extra: &dyn Fn(f64) -> [f64; 2],
    seed: u64,
) -> VelocityTrial {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let n = Normal::new(0.0, noise.max(1e-12)).unwrap();
    let t: Vec<f64> = (0..(duration * hz) as usize)
        .map(|k| k as f64 / hz)
        .collect();
    let v = axes
        .iter()
        .enumerate()
        .map(|(i, a)| {
            let x: Vec<f64> = t
                .iter()
                .map(|&t| {
                    let x = a.travel(t) + extra(t)[i] + n.sample(&mut rng);
                    if quantum > 0.0 {
                        (x / quantum).round() * quantum
                    } else {
                        x
                    }
                })
                .collect();
            velocities(&t, &x, 3)
        })
        .collect();
    VelocityTrial { t, v }
}

fn none(_: f64) -> [f64; 2] {
    [0.0, 0.0]
}

fn assert_near(fitted: &Lognormal, truth: &Lognormal, tol: [f64; 4]) {
    let ok = (fitted.d - truth.d).abs() <= tol[0] * truth.d.abs()
        && (fitted.t0 - truth.t0).abs() <= tol[1]
        && (fitted.mu - truth.mu).abs() <= tol[2]
        && (fitted.sigma - truth.sigma).abs() <= tol[3];
    assert!(ok, "fitted {fitted:?}, true {truth:?}");
}

#[test]
fn recovers_known_parameters_from_one_noisy_trajectory() {
    let tr = trial(&[TRUE_X, TRUE_Y], 120.0, 1.6, 0.0005, 0.0, &none, 1);
    let fit = fit_stroke(&[tr]).unwrap();
    // D within 2%, t0 within 20 ms, μ within 0.05, σ within 0.03.
    assert_near(&fit.stroke.axes[0], &TRUE_X, [0.02, 0.02, 0.05, 0.03]);
    assert_near(&fit.stroke.axes[1], &TRUE_Y, [0.02, 0.02, 0.05, 0.03]);
    assert!(fit.snr_db > 20.0, "SNR {} dB", fit.snr_db);
}

#[test]
fn fits_one_model_over_several_trials_of_an_action() {
    // Five trials of one action, each with its own small deviation in tempo and amplitude.
    let trials: Vec<VelocityTrial> = (0..5)
        .map(|i| {
            let s = 1.0 + 0.04 * (i as f64 - 2.0);
            let x = Lognormal {
                d: TRUE_X.d * (1.0 + 0.02 * (i as f64 - 2.0)),
                mu: TRUE_X.mu + s.ln(),
                ..TRUE_X
            };
            let y = Lognormal {
                mu: TRUE_Y.mu + s.ln(),
                ..TRUE_Y
            };
            trial(&[x, y], 100.0, 1.8, 0.0005, 0.0, &none, 10 + i)
        })
        .collect();
    let fit = fit_stroke(&trials).unwrap();
    assert_near(&fit.stroke.axes[0], &TRUE_X, [0.03, 0.03, 0.06, 0.04]);
    assert_near(&fit.stroke.axes[1], &TRUE_Y, [0.03, 0.03, 0.06, 0.04]);
}

#[test]
fn copes_with_how_recorded_motion_misbehaves() {
    // The hand rests 0.4 s before moving, finishes with a 1 cm corrective sub-movement, and
    // the tracker reports positions on a 0.5 mm grid (like a mouse's pixel grid).
    let late_x = Lognormal {
        t0: TRUE_X.t0 + 0.4,
        ..TRUE_X
    };
    let late_y = Lognormal {
        t0: TRUE_Y.t0 + 0.4,
        ..TRUE_Y
    };
    let correction = Lognormal {
        d: 0.01,
        t0: 1.1,
        mu: -1.6,
        sigma: 0.25,
    };
    let extra = |t: f64| [correction.travel(t), 0.0];
    let tr = trial(&[late_x, late_y], 125.0, 2.2, 0.0002, 0.0005, &extra, 3);
    let fit = fit_stroke(&[tr]).unwrap();
    // The pause lands in t0: the axis without a correction is recovered as if it were clean.
    assert_near(&fit.stroke.axes[1], &late_y, [0.03, 0.03, 0.06, 0.04]);
    // One lognormal cannot be two strokes: on x it stretches to cover the correction, but the
    // main movement's peak stays where it is and D is the whole travel.
    let x = fit.stroke.axes[0];
    assert!((x.peak_time() - late_x.peak_time()).abs() < 0.03, "{x:?}");
    assert!(
        (x.peak_speed() - late_x.peak_speed()).abs() < 0.1 * late_x.peak_speed(),
        "{x:?}"
    );
    assert!(
        (x.d - (late_x.d + correction.d)).abs() < 0.03 * x.d,
        "{x:?}"
    );
    // The quality says the single stroke does not explain everything.
    let clean = fit_stroke(&[trial(&[late_x, late_y], 125.0, 2.2, 0.0002, 0.0, &none, 3)]).unwrap();
    assert!(
        fit.snr_db < clean.snr_db,
        "{} vs {}",
        fit.snr_db,
        clean.snr_db
    );
}

#[test]
fn an_axis_that_does_not_move_gets_no_amplitude() {
    let tr = trial(
        &[TRUE_X, Lognormal { d: 0.0, ..TRUE_Y }],
        100.0,
        1.5,
        0.0002,
        0.0,
        &none,
        5,
    );
    let fit = fit_stroke(&[tr]).unwrap();
    assert_eq!(fit.stroke.axes[1].d, 0.0);
    assert_eq!(fit.stroke.axes[1].mu, fit.stroke.axes[0].mu);
}

#[test]
fn bad_data_are_errors() {
    let short = VelocityTrial {
        t: (0..5).map(f64::from).collect(),
        v: vec![vec![0.0; 5]],
    };
    assert_eq!(
        fit_stroke(&[short]),
        Err(FitError::TooFewSamples {
            trial: 0,
            got: 5,
            min: 10
        })
    );
    let mut back = trial(&[TRUE_X], 100.0, 1.0, 0.0, 0.0, &none, 1);
    back.t[4] = back.t[2];
    assert_eq!(
        fit_stroke(&[back]),
        Err(FitError::TimeNotIncreasing { trial: 0 })
    );
    assert_eq!(fit_stroke(&[]), Err(FitError::NoTrials));
}

/// Real hand motion (see `tests/data/README.md`): fitted per trial, every fit explains most of
/// the signal, stays inside the parameter bounds, and puts the peak and the amplitude where the
/// data has them. Pooled over trials whose onsets differ, one model fits far worse: each trial
/// counts from its own first sample, and the onsets here range over a second.
#[test]
fn fits_real_recorded_hand_motion() {
    use tandem_human::fit::SIGMA_RANGE;
    use tandem_human::trajectory::read_csv;
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/gunpoint_point_reach.csv"
    ))
    .unwrap();
    let trials = read_csv(&text).unwrap().trials;
    assert_eq!(trials.len(), 5);
    let mut snrs = Vec::new();
    for trial in &trials {
        let data = trial.velocity_trial();
        let fit = fit_stroke(std::slice::from_ref(&data)).unwrap();
        let x = fit.stroke.axes[0];
        snrs.push(fit.snr_db);
        // Measured: 11.5 to 25.2 dB.
        assert!(fit.snr_db > 10.0, "trial {}: {} dB", trial.name, fit.snr_db);
        assert!((SIGMA_RANGE.0..=SIGMA_RANGE.1).contains(&x.sigma));
        let rise = trial.x.last().unwrap() - trial.x[0];
        // The trials stop at the highest point, where a lognormal still has a little way to go:
        // D may exceed the recorded rise (measured: up to 11%).
        assert!(
            (x.d - rise).abs() < 0.15 * rise,
            "trial {}: D {} vs rise {rise}",
            trial.name,
            x.d
        );
        let peak = data.t[(0..data.t.len())
            .max_by(|a, b| data.v[0][*a].total_cmp(&data.v[0][*b]))
            .unwrap()];
        eprintln!(
            "trial {}: SNR {:.1} dB, peak {:.3} s vs {peak:.3} s, D {:.3} vs {rise:.3}",
            trial.name,
            fit.snr_db,
            x.peak_time(),
            x.d
        );
        // Within three frames: the velocity of a 30 fps track peaks on a frame, the fit between.
        assert!(
            (x.peak_time() - peak).abs() < 3.0 / 30.0,
            "trial {}: peak {} vs {peak}",
            trial.name,
            x.peak_time()
        );
        assert_eq!(fit.stroke.axes[1].d, 0.0, "the y column is constant");
    }
    let all: Vec<VelocityTrial> = trials.iter().map(|t| t.velocity_trial()).collect();
    let pooled = fit_stroke(&all).unwrap();
    assert!(
        pooled.snr_db < snrs.iter().copied().fold(f64::INFINITY, f64::min),
        "{} dB pooled",
        pooled.snr_db
    );
}

#[test]
fn real_recorded_motion_fits_as_well_as_multi_start_minpack() {
    use tandem_human::fit::position_r2;
    use tandem_human::trajectory::read_csv;
    let data = |name: &str| {
        std::fs::read_to_string(format!("{}/tests/data/{name}", env!("CARGO_MANIFEST_DIR")))
            .unwrap()
    };
    let trials = read_csv(&data("gunpoint_point_reach.csv")).unwrap().trials;
    let reference: Vec<(String, f64)> = data("gunpoint_minpack_r2.csv")
        .lines()
        .skip(1)
        .map(|l| {
            let (t, r) = l.split_once(',').unwrap();
            (t.to_string(), r.parse().unwrap())
        })
        .collect();
    assert_eq!(reference.len(), trials.len());
    for (trial, (name, minpack)) in trials.iter().zip(&reference) {
        assert_eq!(&trial.name, name);
        let v = trial.velocity_trial();
        let fit = fit_stroke(std::slice::from_ref(&v)).unwrap();
        let r2 = position_r2(&fit.stroke.axes[0], &v.t, &trial.x).unwrap();
        assert!(
            r2 >= minpack - 1e-3,
            "trial {name}: R² {r2:.5} against MINPACK's {minpack:.5}"
        );
    }
}
