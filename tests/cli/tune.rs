//! `tandem tune` on the default scene.

use crate::common::tandem;
use std::process::Output;

/// The JSON a successful run printed.
fn json_of(out: &Output) -> serde_json::Value {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

#[test]
fn tune_reports_every_robot_action_at_each_speed() {
    let out = tandem(&["tune", "--speed-scale", "1,2", "--json"]);
    let v = json_of(&out);
    let runs = v["runs"].as_array().unwrap();
    assert_eq!(runs.len(), 2);
    assert_eq!(runs[0]["speed_scale"], 1.0);
    let names: Vec<&str> = runs[0]["actions"]
        .as_array()
        .unwrap()
        .iter()
        .map(|a| a["name"].as_str().unwrap())
        .collect();
    // The hood is the human's alone.
    assert_eq!(names, ["fan", "memory", "tape", "label"]);
    for (slow, fast) in runs[0]["actions"]
        .as_array()
        .unwrap()
        .iter()
        .zip(runs[1]["actions"].as_array().unwrap())
    {
        assert_eq!(slow["placed"], true, "{slow}");
        assert_eq!(fast["placed"], true, "{fast}");
        let (e, d, x) = (
            slow["estimated_s"].as_f64().unwrap(),
            slow["dry_run_s"].as_f64().unwrap(),
            slow["executed_s"].as_f64().unwrap(),
        );
        // Nobody near: the dry run is the execution; the plan leaves out the settling.
        assert!((d - x).abs() < 1e-9, "{slow}");
        assert!(e > 1.0 && e < x && x < 1.1 * e, "{slow}");
        assert!(slow["tracking_error_rad"].as_f64().unwrap() > 0.0, "{slow}");
        assert!(
            fast["executed_s"].as_f64().unwrap() < x,
            "faster at twice the speed: {fast} vs {slow}"
        );
    }
}

#[test]
fn bad_speed_scales_are_refused() {
    let out = tandem(&["tune", "--speed-scale", "1,-2"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("--speed-scale values must be > 0, got -2")
    );
}

#[test]
fn tune_episodes_report_completion_and_safety_and_plot_them() {
    let svg = std::env::temp_dir().join(format!("tandem_tune_{}.svg", std::process::id()));
    let svg_arg = svg.display().to_string();
    let out = tandem(&[
        "tune",
        "--speed-scale",
        "1,4",
        "--episodes",
        "3",
        "--worker",
        "lazy",
        "--planner",
        "adaptive",
        "--json",
        "--svg",
        &svg_arg,
    ]);
    let v = json_of(&out);
    let runs = v["runs"].as_array().unwrap();
    for r in runs {
        let e = &r["episodes"];
        assert_eq!(e["n"], 3, "{e}");
        let (lo, mean, hi) = (
            e["ci95_s"][0].as_f64().unwrap(),
            e["mean_s"].as_f64().unwrap(),
            e["ci95_s"][1].as_f64().unwrap(),
        );
        assert!(lo <= mean && mean <= hi && mean > 5.0, "{e}");
        for key in [
            "ssm_slowdown_s",
            "protective_stops",
            "drops",
            "min_separation_m",
        ] {
            assert!(e[key].is_number(), "{key}: {e}");
        }
    }
    // At 4x the fan falls from the cup in the lone-robot run.
    let fan = &runs[1]["actions"][0];
    assert_eq!(fan["placed"], false, "{fan}");
    let text = std::fs::read_to_string(&svg).unwrap();
    assert!(text.starts_with("<svg") && text.contains("completion time"));
    std::fs::remove_file(&svg).ok();
    // --svg without episodes is refused.
    let out = tandem(&["tune", "--svg", "x.svg"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--episodes"));
}
