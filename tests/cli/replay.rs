//! `tandem run --percepts` and `tandem replay`: the decision side made again from a percept
//! log, with no simulator behind it; bad logs rejected on one line, naming the line.

use crate::common::{json_of, tandem};

fn temp(name: &str) -> std::path::PathBuf {
    std::env::temp_dir().join(format!("tandem_replay_{}_{name}", std::process::id()))
}

/// The decisions `run --json` printed, and those `replay --json` makes from its log, as JSON
/// text (byte for byte).
/// The run starts after two earlier cycles: a calibration for the log to carry, at a fifth of
/// the default's cost.
fn run_and_replay(scene: &str, worker: &str, planner: &str, seed: &str) -> (String, String) {
    run_and_replay_under(scene, worker, planner, seed, "pfl", "2")
}

/// [`run_and_replay`] with the run under safety mode `safety` (the log says which; the
/// replay plans under it), after `warm_up` earlier cycles.
fn run_and_replay_under(
    scene: &str,
    worker: &str,
    planner: &str,
    seed: &str,
    safety: &str,
    warm_up: &str,
) -> (String, String) {
    let log = temp(&format!("{worker}_{planner}_{seed}_{safety}.jsonl"));
    let log_s = log.to_str().unwrap();
    let run = json_of(&tandem(&[
        "run",
        scene,
        "--safety",
        safety,
        "--worker",
        worker,
        "--planner",
        planner,
        "--seed",
        seed,
        "--json",
        "--percepts",
        log_s,
        "--warm-up",
        warm_up,
    ]));
    let replay = json_of(&tandem(&["replay", log_s, "--json"]));
    std::fs::remove_file(&log).ok();
    (
        run["decisions"].to_string(),
        replay["decisions"].to_string(),
    )
}

#[test]
fn replay_makes_every_decision_of_the_run_again() {
    let desk = "scenes/desktop_assembly.toml";
    // The robust planner after the default ten earlier cycles: the calibration's
    // per-situation quantiles, carried by the log, are what it plans with.
    let (run, replay) = run_and_replay_under(desk, "lazy", "robust", "1", "pfl", "10");
    assert!(run.starts_with("[{\"t\":"), "{run}");
    assert_eq!(run, replay, "lazy robust 1 after ten earlier cycles");
    for (worker, planner, seed) in [
        ("lazy", "robust", "1"),
        ("slacking", "robust", "0"),
        ("slacking", "adaptive", "2"),
        // A seed on which the robot is sent (on some the schedule keeps it home beside the
        // natural worker, and then there is no decision to compare).
        ("natural", "robust", "2"),
    ] {
        let (run, replay) = run_and_replay(desk, worker, planner, seed);
        assert!(run.starts_with("[{\"t\":"), "{run}");
        assert_eq!(run, replay, "{worker} {planner} {seed}");
    }
    // Under another mode than the scene's the forecasts differ, and the log says which: the
    // baseline without safety sends the robot where under PFL it would not.
    let (off, replay) = run_and_replay_under(desk, "natural", "baseline", "3", "off", "2");
    assert!(off.starts_with("[{\"t\":"), "{off}");
    assert_eq!(off, replay);
    let (pfl, _) = run_and_replay(desk, "natural", "baseline", "3");
    assert_ne!(off, pfl);
    // The human alone: no robot start, made again as such.
    let (alone, replay) = run_and_replay(desk, "lazy", "human", "1");
    assert_eq!((alone.as_str(), replay.as_str()), ("[]", "[]"));
    // A generated line with two arms (their starts held back by each other's paths).
    let dir = temp("two");
    let out = tandem(&[
        "scene",
        "generate",
        "--actions",
        "7",
        "--robots",
        "2",
        "--seed",
        "4",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let scene = dir.join("scene.toml");
    let (run, replay) = run_and_replay(scene.to_str().unwrap(), "lazy", "robust", "1");
    assert!(run.contains("robot1"), "{run}");
    assert_eq!(run, replay);
    std::fs::remove_dir_all(&dir).ok();
}

/// The log a run writes, as lines.
fn a_log() -> Vec<String> {
    let log = temp("source.jsonl");
    let out = tandem(&[
        "run",
        "--worker",
        "efficient",
        "--seed",
        "1",
        "--percepts",
        log.to_str().unwrap(),
    ]);
    assert!(out.status.success());
    let text = std::fs::read_to_string(&log).unwrap();
    std::fs::remove_file(&log).ok();
    text.lines().map(String::from).collect()
}

/// `replay` on these lines: exit 2 and one line on stderr naming `line`.
fn rejects(lines: &[String], name: &str, line: usize, says: &str) {
    let path = temp(name);
    std::fs::write(&path, lines.join("\n")).unwrap();
    let out = tandem(&["replay", path.to_str().unwrap()]);
    std::fs::remove_file(&path).ok();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{name}: {err}");
    assert_eq!(err.trim().lines().count(), 1, "{name}: {err}");
    let at = if line == 0 {
        String::new()
    } else {
        format!("line {line}:")
    };
    assert!(err.contains(&at) && err.contains(says), "{name}: {err}");
}

#[test]
fn bad_logs_exit_2_with_one_line_naming_the_line() {
    let good = a_log();
    assert!(good.len() > 1000);
    // Unsorted times: lines 11 and 12 swapped.
    let mut unsorted = good.clone();
    unsorted.swap(10, 11);
    rejects(&unsorted, "unsorted", 12, "time order");
    // An object the scene does not have.
    let mut unknown = good.clone();
    let at = unknown
        .iter()
        .position(|l| l.contains("\"object\":\"fan\""))
        .unwrap();
    unknown[at] = unknown[at].replace("\"object\":\"fan\"", "\"object\":\"gearbox\"");
    rejects(&unknown, "unknown", at + 1, "unknown object 'gearbox'");
    // A step without its hand sample.
    let mut missing = good.clone();
    let v: serde_json::Value = serde_json::from_str(&missing[5]).unwrap();
    let mut o = v.as_object().unwrap().clone();
    o.remove("hand");
    missing[5] = serde_json::Value::Object(o).to_string();
    rejects(&missing, "missing", 6, "hand");
    // A truncated last line.
    let mut truncated = good.clone();
    let last = truncated.len() - 1;
    let half = truncated[last].len() / 2;
    truncated[last].truncate(half);
    rejects(&truncated, "truncated", last + 1, "EOF");
    // A header of another format, and an empty file.
    let mut header = good.clone();
    header[0] = header[0].replace("tandem-percepts", "something-else");
    rejects(&header, "header", 1, "format");
    rejects(&[], "empty", 0, "empty");
    // Earlier cycles' scores for two robots in a log of one.
    let mut scores = good.clone();
    assert!(scores[0].contains("\"robots\":[["), "{}", &scores[0][..300]);
    scores[0] = scores[0].replace("\"robots\":[[", "\"robots\":[[],[");
    rejects(&scores, "scores", 1, "calibration scores for 2 robots");
    // A version-3 header's person scores are in another unit: refused, not misread.
    let mut v3 = good.clone();
    assert!(v3[0].contains("\"version\":4"), "{}", &v3[0][..100]);
    v3[0] = v3[0].replace("\"version\":4", "\"version\":3");
    rejects(&v3, "v3", 1, "record the log again");
    // An answer the decisions never ask for: the log is not this decision side's.
    let mut diverged = good.clone();
    let at = diverged
        .iter()
        .position(|l| l.contains("\"query\":\"planned\""))
        .unwrap();
    diverged[at] = diverged[at].replace("\"query\":\"planned\"", "\"query\":\"dispatch\"");
    rejects(&diverged, "diverged", at + 1, "diverge");
}

/// The example log of a real cell's kind (no robot answers: the replay plans with the
/// scene's own robot model) replays, and says what it would have decided.
#[test]
fn the_example_log_replays() {
    let v = json_of(&tandem(&[
        "replay",
        "scenes/percepts/desk_efficient.jsonl",
        "--json",
    ]));
    // The robot is sent for the label at the start, and nowhere else: beside this efficient
    // person, whose hand is over the table (held to its clamped speed: it could be pressed
    // onto the table before the arm stops), the label is forecast at 2.2× its motion, and
    // every other robot action slower than the person doing it. (With the robot's interval
    // spread by a pace that shortens it too, the label's top was too late to send it.)
    let d = v["decisions"].as_array().unwrap();
    assert_eq!(d.len(), 1, "{d:?}");
    assert_eq!(
        (d[0]["robot"].as_str(), d[0]["action"].as_str()),
        (Some("robot0"), Some("label"))
    );
    assert!(d[0]["t"].as_f64().unwrap() < 0.01, "{d:?}");
    assert!(d[0]["safety_factor"].as_f64().unwrap() > 1.5, "{d:?}");
    assert_eq!(v["steps"], 2433);
    // The belief's predictions of the human, each against when the log shows the action
    // done: within a quarter second on the efficient worker.
    let p = v["predictions"].as_array().unwrap();
    let errors: Vec<f64> = p
        .iter()
        .filter_map(|x| Some(x["predicted_end_s"].as_f64()? - x["seen_end_s"].as_f64()?))
        .collect();
    assert!(errors.len() > 10, "{}", errors.len());
    let mean_abs = errors.iter().map(|e| e.abs()).sum::<f64>() / errors.len() as f64;
    assert!(mean_abs < 0.25, "{mean_abs}");
}
