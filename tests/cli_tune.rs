//! `tandem tune` on the default scene.

use std::process::Command;

#[test]
fn tune_reports_every_robot_action_at_each_speed() {
    let out = Command::new(env!("CARGO_BIN_EXE_tandem"))
        .args(["tune", "--speed-scale", "1,2", "--json"])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("tandem runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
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
        let (e, x) = (
            slow["estimated_s"].as_f64().unwrap(),
            slow["executed_s"].as_f64().unwrap(),
        );
        assert!(e > 1.0 && (e - x).abs() < 0.1, "{slow}");
        assert!(
            fast["executed_s"].as_f64().unwrap() < x,
            "faster at twice the speed: {fast} vs {slow}"
        );
    }
}

#[test]
fn bad_speed_scales_are_refused() {
    let out = Command::new(env!("CARGO_BIN_EXE_tandem"))
        .args(["tune", "--speed-scale", "1,-2"])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("tandem runs");
    assert_eq!(out.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("--speed-scale values must be > 0, got -2")
    );
}
