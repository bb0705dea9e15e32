//! `tandem run` and `tandem compare` on the default scene.

use crate::common::{json_of, tandem};

#[test]
fn run_prints_the_documented_json_and_is_reproducible() {
    let args = [
        "run",
        "--worker",
        "lazy",
        "--planner",
        "robust",
        "--seed",
        "4",
        "--json",
    ];
    let out = tandem(&args);
    let v = json_of(&out);
    assert_eq!(v["completed"], true);
    assert!(v["completion_s"].as_f64().unwrap() > 5.0);
    let actions = v["actions"].as_array().unwrap();
    assert_eq!(actions.len(), 5);
    for a in actions {
        assert!(a["name"].is_string() && a["start_s"].is_f64() && a["end_s"].is_f64());
        assert!(
            ["human", "robot0"].contains(&a["agent"].as_str().unwrap()),
            "{a}"
        );
    }
    assert!(v["replans"].as_u64().unwrap() > 0);
    assert_eq!(v["failed_actions"], 0);
    assert!(v["conflicts"].is_u64());
    // The same seed, the same bytes; wall-clock figures only on request.
    assert!(v.get("planner_time_s").is_none());
    assert_eq!(tandem(&args).stdout, out.stdout);
    let mut timed = args.to_vec();
    timed.push("--timing");
    let t: serde_json::Value = serde_json::from_slice(&tandem(&timed).stdout).unwrap();
    assert!(t["planner_time_s"].as_f64().unwrap() > 0.0);
}

#[test]
fn run_writes_a_gantt_chart() {
    let path = std::env::temp_dir().join(format!("tandem-gantt-{}.svg", std::process::id()));
    let out = tandem(&[
        "run",
        "--worker",
        "slacking",
        "--seed",
        "2",
        "--gantt",
        path.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let svg = std::fs::read_to_string(&path).unwrap();
    assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
    for name in ["fan", "memory", "tape", "label", "hood", "human", "robot0"] {
        assert!(
            svg.contains(&format!(">{name}<")),
            "{name} missing from the chart"
        );
    }
    std::fs::remove_file(&path).ok();
}

#[test]
fn bad_run_options_are_refused() {
    let out = tandem(&["run", "--worker", "sleepy"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr)
        .contains("unknown worker `sleepy` (known: efficient, lazy, slacking, natural, tiring)"));
    let out = tandem(&["run", "--planner", "greedy"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("unknown planner `greedy`"));
    // A seed of the earlier cycles' would calibrate the episode on itself.
    let out = tandem(&["run", "--seed", "1099511627776"]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("are the earlier cycles'"), "{err}");
    assert_eq!(err.lines().count(), 1, "{err}");
}

#[test]
fn compare_gives_every_cell_with_an_interval() {
    let csv = std::env::temp_dir().join(format!("tandem-compare-{}.csv", std::process::id()));
    // One earlier cycle per worker: the report's shape is under test, not the calibration.
    let out = tandem(&[
        "compare",
        "--seeds",
        "2",
        "--warm-up",
        "1",
        "--json",
        "--csv",
        csv.to_str().unwrap(),
    ]);
    let v = json_of(&out);
    let cells = v["cells"].as_array().unwrap();
    assert_eq!(cells.len(), 20, "five workers x four planners");
    for c in cells {
        assert_eq!(c["n"], 2);
        let f = |k: &str| c[k].as_f64().unwrap();
        let (lo, mean, hi) = (
            c["ci95_s"][0].as_f64().unwrap(),
            f("mean_s"),
            c["ci95_s"][1].as_f64().unwrap(),
        );
        assert!(lo <= mean && mean <= hi, "{c}");
        // The tail: between the mean and the worst of two episodes, in order.
        assert!(
            mean <= f("p90_s") && f("p90_s") <= f("p95_s") && f("p95_s") <= f("max_s"),
            "{c}"
        );
    }
    // A plain CSV: the header, then one row per episode (no `#` lines: those are a shard's).
    let text = std::fs::read_to_string(&csv).unwrap();
    let rows: Vec<&str> = text.lines().collect();
    assert!(rows.iter().all(|l| !l.starts_with('#')), "{text}");
    assert_eq!(rows.len(), 1 + 40);
    assert!(rows[0].starts_with("job,worker,planner,seed,completed,completion_s"));
    // Paired comparisons: robust against baseline, adaptive and the human alone, per worker,
    // counting every seed once.
    let paired = v["paired"].as_array().unwrap();
    assert_eq!(paired.len(), 15);
    assert!(cells.iter().any(|c| c["planner"] == "human"));
    assert_eq!(paired.iter().filter(|p| p["b"] == "human").count(), 5);
    for p in paired {
        let n = p["wins"].as_u64().unwrap()
            + p["ties"].as_u64().unwrap()
            + p["losses"].as_u64().unwrap();
        assert_eq!(n, p["n"].as_u64().unwrap(), "{p}");
        assert_eq!(p["a"], "robust");
    }
    // The tails' paired differences, each with its bootstrap interval around it.
    let tails = v["paired_p95"].as_array().unwrap();
    assert_eq!(tails.len(), 15);
    for p in tails {
        let d = p["p95_diff_s"].as_f64().unwrap();
        let (lo, hi) = (
            p["ci95_s"][0].as_f64().unwrap(),
            p["ci95_s"][1].as_f64().unwrap(),
        );
        assert!(lo <= hi && p["resamples"] == 2000, "{p}");
        assert!(d.is_finite(), "{p}");
    }
    assert_eq!(v["calibration"].as_array().unwrap().len(), 5);
    // Same arguments, same bytes (wall-clock figures only with --timing).
    assert!(v.get("wall_s").is_none());
    let again = tandem(&["compare", "--seeds", "2", "--warm-up", "1", "--json"]);
    assert_eq!(out.stdout, again.stdout);
    std::fs::remove_file(&csv).ok();
}

#[test]
fn run_traces_every_step_and_reports_safety() {
    let trace = std::env::temp_dir().join(format!("tandem_trace_{}.csv", std::process::id()));
    let path = trace.display().to_string();
    let out = tandem(&[
        "run", "--worker", "lazy", "--seed", "4", "--safety", "pfl", "--trace", &path, "--json",
    ]);
    let v = json_of(&out);
    let s = &v["safety"];
    assert_eq!(s["mode"], "pfl", "{s}");
    for key in [
        "min_separation_m",
        "below_protective_s",
        "ssm_slowdown_s",
        "contacts_while_moving",
        "contacts_by_person",
        "exceedances",
    ] {
        assert!(s[key].is_number(), "{key}: {s}");
    }
    assert_eq!(s["stops"]["category"], 2, "{s}");
    assert!(s["stops"]["separation"].is_number() && s["stops"]["contact"].is_number());
    // One entry per body region, each with the limit that applies to it.
    let regions = s["regions"].as_array().unwrap();
    let names: Vec<&str> = regions
        .iter()
        .map(|r| r["region"].as_str().unwrap())
        .collect();
    assert_eq!(names, ["hand", "lower_arm", "upper_arm", "chest", "head"]);
    let limit = |name: &str| {
        regions.iter().find(|r| r["region"] == name).unwrap()["limit_n"]
            .as_f64()
            .unwrap()
    };
    assert_eq!(limit("hand"), 280.0);
    assert_eq!(limit("head"), 130.0);
    for r in regions {
        for key in ["contacts", "max_force_n", "clamped", "person_contacts"] {
            assert!(r[key].is_number(), "{key}: {r}");
        }
        assert!(
            r["max_force_n"].as_f64().unwrap() <= r["limit_n"].as_f64().unwrap(),
            "{r}"
        );
    }
    let text = std::fs::read_to_string(&trace).unwrap();
    std::fs::remove_file(&trace).ok();
    let mut lines = text.lines();
    assert_eq!(
        lines.next(),
        Some(
            "t,hand_x,hand_y,hand_z,robot_speed_mps,separation_m,nearest_region,\
             protective_distance_m,speed_override,robot_state,contact_n"
        )
    );
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    // One row per physics step of the episode (240 Hz).
    let steps = v["completion_s"].as_f64().unwrap() * 240.0;
    assert!(
        (rows.len() as f64 - steps).abs() < 2.0,
        "{} rows",
        rows.len()
    );
    // PFL slows the arm near the person and stops it near the hand on the table.
    let states: std::collections::HashSet<&str> = rows.iter().map(|r| r[9]).collect();
    for state in ["idle", "moving", "slowed", "stopped"] {
        assert!(states.contains(state), "{state} never in {states:?}");
    }
    let regions_seen: std::collections::HashSet<&str> = rows.iter().map(|r| r[6]).collect();
    assert!(
        regions_seen.len() >= 2,
        "the nearest region changes: {regions_seen:?}"
    );
    // The override is the monitor's: in [0, 1]; a working arm is stopped exactly at 0.
    for r in &rows {
        let k: f64 = r[8].parse().unwrap();
        assert!((0.0..=1.0).contains(&k));
        if r[9] != "idle" {
            assert_eq!(r[9] == "stopped", k == 0.0, "{r:?}");
        }
    }
}

#[test]
fn an_unknown_safety_mode_is_refused() {
    let out = tandem(&["run", "--safety", "careful"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("unknown safety mode `careful`"));
}
