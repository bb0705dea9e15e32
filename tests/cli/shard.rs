//! Sharded sweeps: shards run as separate processes and merged give exactly the bytes of the
//! unsharded run; merging refuses what is not one whole run.

use std::path::PathBuf;
use std::process::{Command, Output};

fn tandem(args: &[&str], env: &[(&str, &str)]) -> Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_tandem"));
    c.args(args).current_dir(env!("CARGO_MANIFEST_DIR"));
    for (k, v) in env {
        c.env(k, v);
    }
    for v in ["SLURM_ARRAY_TASK_ID", "JOB_COMPLETION_INDEX"] {
        if !env.iter().any(|(k, _)| *k == v) {
            c.env_remove(v);
        }
    }
    c.output().expect("tandem runs")
}

fn ok(out: Output) -> Vec<u8> {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    out.stdout
}

fn refused(out: Output, expected: &str) {
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.lines().count(), 1, "one line: {err}");
    assert!(err.contains(expected), "expected `{expected}` in: {err}");
    assert!(out.stdout.is_empty());
}

fn temp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("tandem-shard-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

fn s(p: &std::path::Path) -> &str {
    p.to_str().unwrap()
}

#[test]
fn compare_shards_merge_to_the_unsharded_bytes() {
    // One earlier cycle per worker: the shards' rows, not the calibration, are under test.
    let whole_csv = temp("whole.csv");
    let json = ok(tandem(
        &[
            "compare",
            "--warm-up",
            "1",
            "--seeds",
            "2",
            "--json",
            "--csv",
            s(&whole_csv),
        ],
        &[],
    ));
    let table = ok(tandem(&["compare", "--warm-up", "1", "--seeds", "2"], &[]));
    let (a, b) = (temp("c0.csv"), temp("c1.csv"));
    ok(tandem(
        &[
            "compare",
            "--warm-up",
            "1",
            "--seeds",
            "2",
            "--shard",
            "0/2",
            "--csv",
            s(&a),
        ],
        &[],
    ));
    // The second shard takes its index from the batch scheduler's variable.
    ok(tandem(
        &[
            "compare",
            "--warm-up",
            "1",
            "--seeds",
            "2",
            "--shard",
            "auto/2",
            "--csv",
            s(&b),
        ],
        &[("JOB_COMPLETION_INDEX", "1")],
    ));
    let merged_csv = temp("merged.csv");
    let merged = ok(tandem(
        &["merge", s(&b), s(&a), "--json", "--csv", s(&merged_csv)],
        &[],
    ));
    assert_eq!(merged, json, "merged JSON = unsharded JSON, byte for byte");
    assert_eq!(ok(tandem(&["merge", s(&a), s(&b)], &[])), table);
    assert_eq!(
        std::fs::read(&merged_csv).unwrap(),
        std::fs::read(&whole_csv).unwrap()
    );

    // What is not one whole run is refused, naming the problem.
    refused(tandem(&["merge", s(&a)], &[]), "missing shards: 1/2");
    refused(
        tandem(&["merge", s(&a), s(&a), s(&b)], &[]),
        "are both shard 0/2",
    );
    let other = temp("other.csv");
    ok(tandem(
        &[
            "compare",
            "--warm-up",
            "1",
            "--seeds",
            "3",
            "--shard",
            "1/2",
            "--csv",
            s(&other),
        ],
        &[],
    ));
    refused(
        tandem(&["merge", s(&a), s(&other)], &[]),
        "shards of different runs",
    );
    // A shard written before the coverage columns counted the truth at most the top (no
    // `row_format` in its run) is of another run.
    let older = temp("older.csv");
    let header = std::fs::read_to_string(&b).unwrap();
    assert!(header.contains(",\"row_format\":2"), "{}", &header[..300]);
    std::fs::write(&older, header.replacen(",\"row_format\":2", "", 1)).unwrap();
    refused(
        tandem(&["merge", s(&a), s(&older)], &[]),
        "shards of different runs",
    );
    let text = std::fs::read_to_string(&b).unwrap();
    let cut = temp("cut.csv");
    let keep = text.lines().count() - 3;
    let short: String = text.lines().take(keep).map(|l| format!("{l}\n")).collect();
    std::fs::write(&cut, short).unwrap();
    refused(tandem(&["merge", s(&a), s(&cut)], &[]), "truncated");
    refused(
        tandem(
            &[
                "compare",
                "--warm-up",
                "1",
                "--seeds",
                "2",
                "--shard",
                "2/2",
                "--csv",
                s(&a),
            ],
            &[],
        ),
        "I must be below N",
    );
    refused(
        tandem(
            &[
                "compare",
                "--warm-up",
                "1",
                "--seeds",
                "2",
                "--shard",
                "auto/2",
                "--csv",
                s(&a),
            ],
            &[],
        ),
        "auto needs one of SLURM_ARRAY_TASK_ID, JOB_COMPLETION_INDEX",
    );
    refused(
        tandem(
            &[
                "compare",
                "--warm-up",
                "1",
                "--seeds",
                "2",
                "--shard",
                "0/2",
            ],
            &[],
        ),
        "--shard needs --csv",
    );
}

#[test]
fn tune_shards_merge_to_the_unsharded_bytes() {
    let scales = ["tune", "--speed-scale", "0.5,1,2", "--json"];
    let json = ok(tandem(&scales, &[]));
    let files: Vec<PathBuf> = (0..2).map(|i| temp(&format!("t{i}.csv"))).collect();
    for (i, f) in files.iter().enumerate() {
        let shard = format!("{i}/2");
        ok(tandem(
            &[
                "tune",
                "--speed-scale",
                "0.5,1,2",
                "--shard",
                &shard,
                "--csv",
                s(f),
            ],
            &[("SLURM_ARRAY_TASK_ID", "7")],
        ));
    }
    let merged = ok(tandem(
        &["merge", s(&files[0]), s(&files[1]), "--json"],
        &[],
    ));
    assert_eq!(merged, json);
}
