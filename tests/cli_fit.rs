//! `tandem fit` on trajectory files.

mod common;

use std::path::PathBuf;

use common::{json_of, tandem};
use tandem_human::lognormal::Lognormal;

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
    let out = tandem(&["fit", file.to_str().unwrap(), "--json"]);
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
    let out = tandem(&["fit", file.to_str().unwrap(), "--json", "--per-trial"]);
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
    let text = tandem(&["fit", file.to_str().unwrap(), "--per-trial"]);
    assert!(String::from_utf8_lossy(&text.stdout).contains("trial 9: SNR"));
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
