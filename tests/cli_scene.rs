//! `tandem scene generate`: a random line that `tandem run` completes.

mod common;

use common::tandem;

fn generate(out: &std::path::Path, seed: &str) -> String {
    let dir = out.display().to_string();
    let r = tandem(&[
        "scene",
        "generate",
        "--actions",
        "7",
        "--robots",
        "1",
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
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let v: serde_json::Value = serde_json::from_slice(&r.stdout).unwrap();
    assert_eq!(v["completed"], true, "{v}");
    assert_eq!(v["actions"].as_array().unwrap().len(), 7);
    std::fs::remove_dir_all(&base).ok();
}

#[test]
fn bad_generate_arguments_exit_2_with_one_line() {
    for (args, says) in [
        (vec!["--actions", "0"], "--actions must be between 1 and"),
        (vec!["--actions", "99"], "--actions must be between 1 and"),
        (vec!["--actions", "3", "--robots", "2"], "one arm for now"),
    ] {
        let mut all = vec!["scene", "generate", "--out", "/tmp/tandem_never_written"];
        all.extend(args);
        let r = tandem(&all);
        assert_eq!(r.status.code(), Some(2));
        let err = String::from_utf8_lossy(&r.stderr);
        assert!(err.contains(says) && err.lines().count() == 1, "{err}");
    }
}
