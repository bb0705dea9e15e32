//! `tandem fit` on trajectory files.

use std::path::PathBuf;

use crate::common::{json_of, tandem};
use tandem_human::lognormal::Lognormal;
use tandem_human::trajectory::read_csv;

fn temp(name: &str, text: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("tandem-fit-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

const X: Lognormal = Lognormal {
    d: 0.21,
    t0: -0.05,
    mu: -0.6,
    sigma: 0.3,
};
const Y: Lognormal = Lognormal {
    d: -0.10,
    t0: -0.04,
    mu: -0.65,
    sigma: 0.28,
};

/// Three trials at 100 Hz, each starting at its own time and place, rows interleaved.
fn three_trials() -> String {
    let mut rows = Vec::new();
    for (trial, (start_t, start)) in [
        (7, (10.0, [0.1, 0.2])),
        (8, (20.0, [0.0, 0.0])),
        (9, (30.0, [-0.3, 0.5])),
    ] {
        for k in 0..150 {
            let t = k as f64 / 100.0;
            // Quantised to 0.1 mm, like a tracker's output.
            let q = |x: f64| (x * 1e4).round() / 1e4;
            rows.push((
                k,
                format!(
                    "{trial},{:.3},{},{}",
                    start_t + t,
                    q(start[0] + X.travel(t)),
                    q(start[1] + Y.travel(t))
                ),
            ));
        }
    }
    rows.sort_by_key(|r| r.0);
    let mut text = String::from("trial,t,x,y\n");
    for (_, r) in rows {
        text.push_str(&r);
        text.push('\n');
    }
    text
}

#[test]
fn fits_one_model_over_all_trials() {
    let file = temp("three.csv", &three_trials());
    let out = tandem(&[
        "fit",
        file.to_str().unwrap(),
        "--strokes",
        "per-axis",
        "--json",
    ]);
    let v = json_of(&out);
    let axes = v["axes"].as_array().unwrap();
    assert_eq!(axes.len(), 2);
    for (axis, truth) in axes.iter().zip([X, Y]) {
        assert!(
            (axis["D"].as_f64().unwrap() - truth.d).abs() < 0.02 * truth.d.abs(),
            "{axis}"
        );
        assert!(
            (axis["t0"].as_f64().unwrap() - truth.t0).abs() < 0.02,
            "{axis}"
        );
        assert!(
            (axis["mu"].as_f64().unwrap() - truth.mu).abs() < 0.05,
            "{axis}"
        );
        assert!(
            (axis["sigma"].as_f64().unwrap() - truth.sigma).abs() < 0.03,
            "{axis}"
        );
    }
    assert!(v["snr_db"].as_f64().unwrap() > 20.0, "{v}");
}

#[test]
fn fits_each_trial_in_the_files_time_base() {
    let file = temp("per.csv", &three_trials());
    let per_axis = |extra: &[&str]| {
        let mut args = vec!["fit", file.to_str().unwrap(), "--strokes", "per-axis"];
        args.extend(extra);
        tandem(&args)
    };
    let out = per_axis(&["--json", "--per-trial"]);
    let v = json_of(&out);
    let trials = v["trials"].as_array().unwrap();
    assert_eq!(
        trials
            .iter()
            .map(|t| t["trial"].as_str().unwrap())
            .collect::<Vec<_>>(),
        ["7", "8", "9"]
    );
    // Trial 8 starts at t = 20 s: its t0 is reported on the file's clock.
    let t0 = trials[1]["axes"][0]["t0"].as_f64().unwrap();
    assert!((t0 - (20.0 + X.t0)).abs() < 0.02, "{t0}");
    let text = per_axis(&["--per-trial"]);
    assert!(String::from_utf8_lossy(&text.stdout).contains("trial 9: SNR"));
}

/// The planar strokes of every trial, on the file's clock, in the JSON the issue asks for.
#[test]
fn extracts_the_strokes_of_each_trial() {
    let file = temp("planar.csv", &three_trials());
    let out = tandem(&["fit", file.to_str().unwrap(), "--per-trial", "--json"]);
    let v = json_of(&out);
    let trials = v["trials"].as_array().unwrap();
    assert_eq!(trials.len(), 3);
    for (trial, start) in trials.iter().zip([10.0, 20.0, 30.0]) {
        let strokes = trial["strokes"].as_array().unwrap();
        // The two axes' lognormals start 10 ms apart, with different timing: not one planar
        // stroke exactly, but close to one.
        assert!((1..=3).contains(&strokes.len()), "{trial}");
        let first = &strokes[0];
        for key in ["D", "t0", "mu", "sigma", "theta_s", "theta_e"] {
            assert!(first[key].is_f64(), "{key} in {first}");
        }
        assert!(
            (first["t0"].as_f64().unwrap() - start).abs() < 0.2,
            "{first}"
        );
        assert!(
            trial["snr_trajectory_db"].as_f64().unwrap() > 35.0,
            "{trial}"
        );
        assert!(trial["snr_velocity_db"].as_f64().unwrap() > 20.0, "{trial}");
        for r2 in trial["r2"].as_array().unwrap() {
            assert!(r2.as_f64().unwrap() > 0.999, "{trial}");
        }
    }
}

/// What `tandem demonstrate` records, for every worker — a reach, a grasp, a carry, and the
/// natural worker's corrections — the strokes explain without a poor-fit flag, per trial and
/// in the summary.
#[test]
fn demonstrations_of_every_worker_fit_without_a_poor_flag() {
    let dir = std::env::temp_dir().join(format!("tandem-fit-demo-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for worker in ["efficient", "lazy", "slacking", "natural", "tiring"] {
        let file = dir.join(format!("{worker}.csv"));
        let path = file.to_str().unwrap();
        let made = tandem(&[
            "demonstrate",
            "--worker",
            worker,
            "--trials",
            "3",
            "--seed",
            "4",
            "--out",
            path,
        ]);
        assert!(made.status.success(), "{worker}");
        let v = json_of(&tandem(&["fit", path, "--per-trial", "--json"]));
        let recorded = read_csv(&std::fs::read_to_string(&file).unwrap()).unwrap();
        assert_eq!(v["trials"].as_array().unwrap().len(), recorded.trials.len());
        for (trial, data) in v["trials"].as_array().unwrap().iter().zip(&recorded.trials) {
            assert!(
                trial["snr_trajectory_db"].as_f64().unwrap() > 30.0,
                "{worker}: {trial}"
            );
            // R² 0.99 on every axis that travels 5 cm: on an axis that moves a centimetre or
            // two (a reach nearly along y), the 1 mm of tracker noise alone caps R² near 0.95.
            for (r2, axis) in trial["r2"]
                .as_array()
                .unwrap()
                .iter()
                .zip([&data.x, &data.y])
            {
                let range = axis.iter().fold(f64::MIN, |a, b| a.max(*b))
                    - axis.iter().fold(f64::MAX, |a, b| a.min(*b));
                let bar = if range > 0.05 { 0.99 } else { 0.9 };
                assert!(r2.as_f64().unwrap() > bar, "{worker}: {trial}");
            }
        }
        for args in [vec!["fit", path], vec!["fit", path, "--per-trial"]] {
            let text = String::from_utf8_lossy(&tandem(&args).stdout).into_owned();
            assert!(
                text.contains("trajectory") && !text.contains("POOR"),
                "{worker}: {text}"
            );
        }
    }
}

#[test]
fn bad_files_name_the_row_and_exit_2() {
    let good = three_trials();
    let cases = [
        (
            "missing.csv",
            "trial,t,x\n1,0,0\n".to_string(),
            "lacks column `y`",
        ),
        (
            "nan.csv",
            good.replacen("7,10.050,", "7,ten,", 1),
            "line 17: `t` is not a number: `ten`",
        ),
        (
            "back.csv",
            good.replacen("7,10.050,", "7,10.000,", 1),
            "line 17: time goes backwards within trial `7`: 10 after 10.04",
        ),
        (
            "short.csv",
            "trial,t,x,y\n1,0,0,0\n1,0.1,0,0\n".to_string(),
            "trial `1` (from line 2) has 2 samples",
        ),
    ];
    for (name, text, message) in cases {
        let file = temp(name, &text);
        let out = tandem(&["fit", file.to_str().unwrap(), "--json"]);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{name}: {stderr}");
        assert!(out.stdout.is_empty(), "{name}");
        assert!(
            stderr.contains(message),
            "{name}: expected `{message}` in {stderr}"
        );
    }
    assert_eq!(tandem(&["fit", "/no/such/file.csv"]).status.code(), Some(2));
}
