//! `tandem plan` and the default command, run as a user runs them.

use std::io::Write;
use std::path::PathBuf;
use std::process::{Command, Output, Stdio};

use crate::common::json_of;

fn tandem(args: &[&str], stdin: &str) -> Output {
    let mut child = Command::new(env!("CARGO_BIN_EXE_tandem"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the tandem binary runs");
    child
        .stdin
        .take()
        .expect("stdin")
        .write_all(stdin.as_bytes())
        .expect("write stdin");
    child.wait_with_output().expect("tandem finishes")
}

const EXAMPLE: &str = r#"{ "mode": "robust", "epsilon": 0.005,
  "human_current": { "remaining_s": 1.2, "sigma_s": 0.3 },
  "actions": [
    { "name": "fan", "human_s": 2.0, "human_sigma_s": 0.4, "robot_s": [3.1] },
    { "name": "hood", "human_s": 1.5, "human_sigma_s": 0.2, "robot_s": [null] } ] }"#;

#[test]
fn plan_reads_stdin_and_prints_the_documented_json() {
    let out = tandem(&["plan", "-"], EXAMPLE);
    let v = json_of(&out);
    assert_eq!(
        v["assignment"],
        serde_json::json!({ "fan": "robot0", "hood": "human" })
    );
    // Robust: the human's side is 1.2 + 1.5 plus the deviations 0.3 + 0.2.
    assert!(
        (v["makespan_s"].as_f64().unwrap() - 3.2).abs() < 1e-9,
        "{v}"
    );
    assert_eq!(v["optimal"], true);
    assert!(v["nodes"].is_u64() && v["solve_us"].is_u64(), "{v}");
    let keys: Vec<&String> = v.as_object().unwrap().keys().collect();
    assert_eq!(
        keys,
        [
            "assignment",
            "makespan_s",
            "optimal",
            "gap",
            "nodes",
            "solve_us"
        ]
    );
}

#[test]
fn plan_reads_a_file_and_an_idle_human() {
    let dir = std::env::temp_dir().join(format!("tandem-plan-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("problem.json");
    let text = r#"{"mode":"baseline","actions":[
        {"name":"a","human_s":2.0,"robot_s":[3.0]},
        {"name":"b","human_s":2.0,"robot_s":[3.0]}]}"#;
    std::fs::write(&file, text).unwrap();
    let out = tandem(&["plan", file.to_str().unwrap()], "");
    let v = json_of(&out);
    // One each: max(2, 3) = 3 beats 4 (both to the human) and 6 (both to the robot).
    assert_eq!(v["makespan_s"], 3.0);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn bad_problems_fail_with_one_line_and_exit_2() {
    let cases = [
        ("{ \"mode\": \"robust\", ", "EOF"),
        (r#"{"mode":"fast","actions":[]}"#, "unknown variant `fast`"),
        (
            r#"{"mode":"robust","actions":[{"name":"a","human_s":1,"robot_s":[1]},{"name":"a","human_s":1,"robot_s":[1]}]}"#,
            "duplicate action name `a`",
        ),
        (
            r#"{"mode":"robust","actions":[{"name":"a","human_s":-1,"robot_s":[1]}]}"#,
            "human_s must be a finite number >= 0",
        ),
        (
            r#"{"mode":"robust","actions":[{"name":"a","human_s":1,"human_sigma_s":-0.5,"robot_s":[1]}]}"#,
            "human_sigma_s",
        ),
        (
            r#"{"mode":"robust","actions":[{"name":"a","human_s":1,"robot_s":[1e999]}]}"#,
            "out of range",
        ),
        (
            r#"{"mode":"robust","human_current":{"remaining_s":-2},"actions":[]}"#,
            "human_current.remaining_s",
        ),
        (
            r#"{"mode":"robust","epsilon":1.5,"actions":[]}"#,
            "epsilon must lie in (0, 1)",
        ),
        (
            r#"{"mode":"robust","epsilon":0,"actions":[]}"#,
            "epsilon must lie in (0, 1)",
        ),
        (
            r#"{"mode":"robust","budget":-1,"actions":[]}"#,
            "budget must be a finite number >= 0",
        ),
        (
            r#"{"mode":"robust","model":"schedule","budget":-0.5,"actions":[]}"#,
            "budget must be a finite number >= 0",
        ),
        (
            r#"{"mode":"robust","actions":[{"name":"x","human_s":null,"robot_s":[null]}]}"#,
            "infeasible: no agent can do action `x`",
        ),
        (
            r#"{"mode":"robust","actions":[{"name":"x","human_s":1,"robot_s":[1],"speed":2}]}"#,
            "unknown field `speed`",
        ),
        (
            r#"{"mode":"robust","actions":[{"name":"x","human_s":1,"robot_s":[1],"after":["y"]}]}"#,
            "`after` and `under_way` belong to \"model\": \"schedule\"",
        ),
        (
            r#"{"mode":"robust","model":"schedule","actions":[{"name":"x","human_s":1,"robot_s":[1],"after":["y"]}]}"#,
            "action `x`: after names `y`, which is not an action",
        ),
        (
            r#"{"mode":"robust","model":"schedule","actions":[{"name":"x","human_s":1,"robot_s":[1],"after":["x"]}]}"#,
            "run in a cycle through `x`",
        ),
        (
            r#"{"mode":"robust","model":"schedule","actions":[{"name":"x","human_s":null,"robot_s":[1],"under_way":"human"}]}"#,
            "action `x` is under way by human, but that agent cannot do it",
        ),
        (
            r#"{"mode":"robust","model":"schedule","actions":[{"name":"x","human_s":1,"robot_s":[1],"under_way":"arm"}]}"#,
            "under_way must be `human` or `robotN`, got `arm`",
        ),
        (
            r#"{"mode":"robust","model":"schedule","human_current":{"remaining_s":1},"actions":[]}"#,
            "an action with \"under_way\": \"human\"",
        ),
    ];
    for (input, message) in cases {
        let out = tandem(&["plan", "-"], input);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{input}: {stderr}");
        assert!(
            out.stdout.is_empty(),
            "{input}: stdout {:?}",
            String::from_utf8_lossy(&out.stdout)
        );
        assert!(
            stderr.contains(message),
            "{input}: expected `{message}` in {stderr}"
        );
        assert_eq!(
            stderr.trim_end().lines().count(),
            1,
            "{input}: one line, got {stderr}"
        );
    }
    let out = tandem(&["plan", "/nonexistent/problem.json"], "");
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("/nonexistent/problem.json"));
}

#[test]
fn the_task_command_shows_the_desktop_task_and_its_plans() {
    let out = tandem(&["task"], "");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("5 actions"), "{text}");
    assert!(text.contains("human only"), "{text}");
    assert_eq!(
        text.matches("baseline").count(),
        4,
        "one baseline plan per first human action: {text}"
    );
    assert_eq!(text.matches("robust").count(), 4, "{text}");
}

#[test]
fn a_broken_scene_is_a_clear_error() {
    let dir = std::env::temp_dir().join(format!("tandem-scene-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let scene = dir.join("bad.toml");
    std::fs::write(&scene, "[task]\nroot = \"x\"\n[[task.actions]]\nname = \"x\"\nobject = \"nope\"\narea = \"a\"\nagents = [\"robot\"]\n").unwrap();
    let out = tandem(&["task", scene.to_str().unwrap()], "");
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("bad.toml: line 5, column 10: action `x` names object `nope`"),
        "{stderr}"
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_time_limit_returns_the_best_plan_with_an_honest_gap() {
    // Thirty actions and three identical robots: hundreds of thousands of nodes, far more than
    // the first clock check's 256, so a zero limit stops the search there, whatever the machine.
    let actions: Vec<String> = (0..30)
        .map(|i| {
            let h = 1.0 + (i * 7 % 11) as f64 * 0.173 + (i * i % 5) as f64 * 0.061;
            let r = 1.5 + (i * 5 % 13) as f64 * 0.197 + (i * 3 % 7) as f64 * 0.043;
            format!(
                r#"{{ "name": "a{i}", "human_s": {h}, "human_sigma_s": {}, "robot_s": [{r}, {r}, {r}] }}"#,
                0.1 * h
            )
        })
        .collect();
    let problem = format!(
        r#"{{ "mode": "robust", "epsilon": 0.3, "actions": [{}] }}"#,
        actions.join(",")
    );
    let out = tandem(&["plan", "-", "--time-limit", "0"], &problem);
    let v = json_of(&out);
    assert_eq!(v["optimal"], false, "{v}");
    let gap = v["gap"].as_f64().unwrap();
    assert!(gap > 0.0 && gap < 1.0, "{v}");
    assert_eq!(v["assignment"].as_object().unwrap().len(), 30);
    // Without a limit the gap is 0.
    let small = tandem(&["plan", "-", "--time-limit", "60"], EXAMPLE);
    let v: serde_json::Value = serde_json::from_slice(&small.stdout).unwrap();
    assert_eq!(
        (v["optimal"].clone(), v["gap"].as_f64()),
        (true.into(), Some(0.0))
    );
    // Refused before the problem is read: nothing to send it.
    let bad = tandem(&["plan", "-", "--time-limit=-1"], "");
    assert_eq!(bad.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&bad.stderr).contains("--time-limit"));
    // A looser optimality gap proves the same hard problem within the limit.
    let loose = tandem(
        &["plan", "-", "--gap", "0.01", "--time-limit", "60"],
        &problem,
    );
    let v: serde_json::Value = serde_json::from_slice(&loose.stdout).unwrap();
    assert_eq!(v["optimal"], true, "{v}");
    let bad = tandem(&["plan", "-", "--gap", "2"], "");
    assert_eq!(bad.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&bad.stderr).contains("--gap must be a fraction"));
}

/// The schedule model: the person tapes (2 s left), the screws follow the tape and the robot
/// drives them five times as fast, the hood follows both and may not overlap the label. Past
/// the horizon the person labels and the robot drives the screws (6.5 s); the horizon's
/// loads alone would have the robot label (3.8 s < 2 + 2 s).
#[test]
fn a_schedule_sees_past_the_horizon() {
    let problem = r#"{"mode":"baseline","model":"schedule","actions":[
        {"name":"tape","human_s":2.0,"robot_s":[null],"under_way":"human"},
        {"name":"label","human_s":2.0,"robot_s":[3.8]},
        {"name":"screws","human_s":5.0,"robot_s":[1.0],"after":["tape"]},
        {"name":"hood","human_s":2.5,"robot_s":[null],"after":["tape","screws"]}],
        "conflicts":[["label","hood"]]}"#;
    let out = tandem(&["plan", "-"], problem);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["assignment"]["label"], "human", "{v}");
    assert_eq!(v["assignment"]["screws"], "robot0", "{v}");
    assert!(
        (v["makespan_s"].as_f64().unwrap() - 6.5).abs() < 1e-9,
        "{v}"
    );
    assert_eq!(v["optimal"], true);
    let start = |a: &str| v["start_s"][a].as_f64().unwrap();
    assert_eq!(start("tape"), 0.0);
    assert!((start("hood") - 4.0).abs() < 1e-9, "{v}");
}

/// A budget given instead of ε's (as the robust planner's calibrated one is): on the robust
/// schedule of four of the person's actions, γ = 1 counts the largest σ alone, where ε's
/// budget (the box for four terms) counts every one.
#[test]
fn a_given_budget_replaces_epsilons() {
    let problem = |budget: &str| {
        format!(
            r#"{{"mode":"robust","model":"schedule",{budget}"actions":[
            {{"name":"a","human_s":1.0,"human_sigma_s":0.4,"robot_s":[null]}},
            {{"name":"b","human_s":1.0,"human_sigma_s":0.3,"robot_s":[null]}},
            {{"name":"c","human_s":1.0,"human_sigma_s":0.2,"robot_s":[null]}},
            {{"name":"d","human_s":1.0,"human_sigma_s":0.1,"robot_s":[null]}}]}}"#
        )
    };
    let makespan = |budget: &str| {
        let v = json_of(&tandem(&["plan", "-"], &problem(budget)));
        v["makespan_s"].as_f64().unwrap()
    };
    assert!((makespan("") - 5.0).abs() < 1e-9);
    assert!((makespan(r#""budget":1,"#) - 4.4).abs() < 1e-9);
    assert!((makespan(r#""budget":2.5,"#) - 4.8).abs() < 1e-9);
}

/// A copy of scene `file` with `from` replaced by `to`, its paths made absolute, in a fresh
/// folder named after `tag` (the caller removes it); the folder and the scene.
fn altered_scene(file: &str, from: &str, to: &str, tag: &str) -> (PathBuf, PathBuf) {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(root.join(file)).unwrap();
    let altered = text
        .replacen(from, to, 1)
        .replacen("\"../robots/", &format!("\"{}/robots/", root.display()), 1)
        .replacen(
            "\"desktop_demonstrations.csv\"",
            &format!("\"{}/scenes/desktop_demonstrations.csv\"", root.display()),
            1,
        );
    assert_ne!(altered, text, "{from} not in {file}");
    let dir = std::env::temp_dir().join(format!("tandem-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let scene = dir.join(format!("{tag}.toml"));
    std::fs::write(&scene, altered).unwrap();
    (dir, scene)
}

/// The line of `tandem task`'s output that describes `action`.
fn task_line<'a>(stdout: &'a str, action: &str) -> &'a str {
    stdout
        .lines()
        .find(|l| l.trim_start().starts_with(&format!("{action} ")))
        .unwrap()
}

/// An arm set down two metres from the desk cannot reach any object: `tandem task` says so,
/// as out of reach rather than as a search that failed.
#[test]
fn the_task_command_says_why_a_robot_cannot_do_an_action() {
    let (dir, scene) = altered_scene(
        "scenes/desktop_assembly.toml",
        "base = [0.0, 0.42, 0.0]",
        "base = [0.0, 2.42, 0.0]",
        "far",
    );
    let out = tandem(&["task", scene.to_str().unwrap()], "");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let fan = task_line(&stdout, "fan");
    assert!(
        fan.contains("robot cannot from its home pose:") && fan.contains("out of reach ("),
        "{fan}"
    );
    std::fs::remove_dir_all(&dir).ok();
}

/// The two 7-joint arms on the desk plan every action the robot may take from their home pose
/// (the Panda the fan too, which rapier's damped least squares did not find), and the iiwa
/// standing where the UR5 stands cannot: its elbow would have to fold past ±120° with the tool
/// down, and `tandem task` says the search found nothing within reach (not "out of reach").
#[test]
fn the_seven_joint_arms_plan_every_robot_action_of_the_desk() {
    const ROBOT_ACTIONS: [&str; 4] = ["fan", "memory", "tape", "label"];
    for scene in ["scenes/desktop_panda.toml", "scenes/desktop_iiwa.toml"] {
        let out = tandem(&["task", scene], "");
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let stdout = String::from_utf8_lossy(&out.stdout);
        for action in ROBOT_ACTIONS {
            let line = task_line(&stdout, action);
            assert!(
                line.contains(", robot ") && !line.contains("cannot"),
                "{scene}: {line}"
            );
        }
    }
    let (dir, scene) = altered_scene(
        "scenes/desktop_iiwa.toml",
        "base = [0.0, 0.58, 0.0]",
        "base = [0.0, 0.42, 0.0]",
        "iiwa-near",
    );
    let out = tandem(&["task", scene.to_str().unwrap()], "");
    let stdout = String::from_utf8_lossy(&out.stdout);
    for action in ROBOT_ACTIONS {
        let line = task_line(&stdout, action);
        assert!(
            line.contains("robot cannot from its home pose:")
                && line.contains("not found within reach"),
            "{line}"
        );
    }
    std::fs::remove_dir_all(&dir).ok();
}
