//! `tandem scene generate`: a random line that `tandem run` completes.

use crate::common::{json_of, tandem};

fn generate(out: &std::path::Path, seed: &str) -> String {
    generate_line(out, "7", seed, "1")
}

fn generate_with(out: &std::path::Path, seed: &str, robots: &str) -> String {
    generate_line(out, "7", seed, robots)
}

/// `tandem scene generate` into `out`; the scene file it wrote.
fn generate_line(out: &std::path::Path, actions: &str, seed: &str, robots: &str) -> String {
    let dir = out.display().to_string();
    let r = tandem(&[
        "scene",
        "generate",
        "--actions",
        actions,
        "--robots",
        robots,
        "--seed",
        seed,
        "--out",
        &dir,
    ]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    std::fs::read_to_string(out.join("scene.toml")).unwrap()
}

#[test]
fn a_generated_line_is_self_contained_reproducible_and_runs_to_the_end() {
    let base = std::env::temp_dir().join(format!("tandem_scene_{}", std::process::id()));
    let (a, b, c) = (base.join("a"), base.join("b"), base.join("c"));
    let text = generate(&a, "5");
    assert_eq!(text, generate(&b, "5"), "same seed, same scene");
    assert_ne!(text, generate(&c, "6"));
    // Everything it needs is in its folder.
    for f in [
        "scene.toml",
        "demonstrations.csv",
        "robots/ur5/ur_description/urdf/ur5_robot.urdf",
        "robots/ur5/ur_description/meshes/ur5/collision/wrist_3.stl",
    ] {
        assert!(a.join(f).exists(), "{f} missing");
    }
    // The tree mixes node kinds over seven actions.
    assert_eq!(text.matches("[[task.actions]]").count(), 7);
    assert!(text.contains("kind = "));
    let scene = a.join("scene.toml").display().to_string();
    let r = tandem(&["run", &scene, "--worker", "efficient", "--json"]);
    let v = json_of(&r);
    assert_eq!(v["completed"], true, "{v}");
    assert_eq!(v["actions"].as_array().unwrap().len(), 7);
    std::fs::remove_dir_all(&base).ok();
}

/// Two UR5s side by side: both work, their paths are checked against each other, and they
/// never come within a centimetre of each other.
#[test]
fn a_two_arm_line_runs_with_both_arms_and_they_keep_apart() {
    let dir = std::env::temp_dir().join(format!("tandem_scene_two_{}", std::process::id()));
    let text = generate_with(&dir, "4", "2");
    assert_eq!(text.matches("[[robots]]").count(), 2, "{text}");
    let scene = dir.join("scene.toml").display().to_string();
    let mut used = std::collections::BTreeSet::new();
    // Over four seeds: on some the paths keep one arm out of actions the plan gives it, on
    // others the plan keeps an arm at home; over all of them both arms work.
    for seed in ["2", "3", "4", "5"] {
        // One earlier cycle: the arms' paths are under test, not the calibration.
        let r = tandem(&[
            "run",
            &scene,
            "--worker",
            "lazy",
            "--seed",
            seed,
            "--json",
            "--warm-up",
            "1",
        ]);
        let v = json_of(&r);
        assert_eq!(v["completed"], true, "{v}");
        let apart = v["safety"]["min_arm_separation_m"].as_f64().unwrap();
        assert!(apart > 0.01, "the arms came {apart} m apart: {v}");
        let waits = v["safety"]["arm_path_waits"].as_u64().unwrap();
        assert!(waits > 0, "no start was held back: {v}");
        for a in v["actions"].as_array().unwrap() {
            used.insert(a["agent"].as_str().unwrap().to_string());
        }
    }
    assert!(
        used.contains("robot0") && used.contains("robot1"),
        "{used:?}"
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn bad_generate_arguments_exit_2_with_one_line() {
    for (args, says) in [
        (vec!["--actions", "0"], "--actions must be between 1 and"),
        (vec!["--actions", "99"], "--actions must be between 1 and"),
        (
            vec!["--actions", "3", "--robots", "0"],
            "--robots must be between 1 and 3",
        ),
        (
            vec!["--actions", "3", "--robots", "4"],
            "--robots must be between 1 and 3",
        ),
    ] {
        let mut all = vec!["scene", "generate", "--out", "/tmp/tandem_never_written"];
        all.extend(args);
        let r = tandem(&all);
        assert_eq!(r.status.code(), Some(2));
        let err = String::from_utf8_lossy(&r.stderr);
        assert!(err.contains(says) && err.lines().count() == 1, "{err}");
    }
}

/// On the 20-action line of seed 2 a lazy worker (with no safety layer: PFL slows the arm near
/// the person and so takes fewer parts from under the hand; the search starts at seed 20, as
/// none of 0–19 does so since the belief counts the person's set-down, and 25 is the first)
/// gives up a grasp (the robot took the part) and starts its next reach with the hand
/// down on the table, beside the arm: the hand rises to hover height as it goes, never in one step. (It used to
/// jump 5 cm in one 4 ms step, 12 m/s, and the contact at that moment counted 2,600 N.)
#[test]
fn a_hand_that_gave_up_a_grasp_rises_smoothly() {
    let dir = std::env::temp_dir().join(format!("tandem_scene_lift_{}", std::process::id()));
    generate_line(&dir, "20", "2", "1");
    let trace = dir.join("trace.csv");
    let scene = dir.join("scene.toml").display().to_string();
    let trace_arg = trace.display().to_string();
    // The motion of the hand is the truth's: no earlier cycles for the calibration needed.
    let v = (20..60)
        .map(|seed| {
            let seed = seed.to_string();
            json_of(&tandem(&[
                "run",
                &scene,
                "--worker",
                "lazy",
                "--seed",
                &seed,
                "--safety",
                "off",
                "--json",
                "--trace",
                &trace_arg,
                "--warm-up",
                "0",
            ]))
        })
        .find(|v| v["conflicts"].as_u64().unwrap() > 0)
        .expect("no lazy worker of 40 gave up a grasp");
    let text = std::fs::read_to_string(&trace).unwrap();
    let rows: Vec<[f64; 4]> = text
        .lines()
        .skip(1)
        .map(|l| {
            let f: Vec<f64> = l.split(',').take(4).map(|x| x.parse().unwrap()).collect();
            [f[0], f[1], f[2], f[3]]
        })
        .collect();
    let fastest = rows
        .windows(2)
        .map(|w| {
            let d = (1..4)
                .map(|k| (w[1][k] - w[0][k]).powi(2))
                .sum::<f64>()
                .sqrt();
            d / (w[1][0] - w[0][0])
        })
        .fold(0.0, f64::max);
    assert!(
        fastest < 2.0,
        "the hand moved at {fastest:.1} m/s between two steps"
    );
    for r in v["safety"]["regions"].as_array().unwrap() {
        assert!(r["max_person_force_n"].as_f64().unwrap() < 1000.0, "{r}");
    }
    std::fs::remove_dir_all(&dir).ok();
}
