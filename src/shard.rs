//! Sharded sweeps: which share of a sweep's jobs one process runs, and the file a shard
//! writes so that `tandem merge` can put the shards back together exactly.
//!
//! A sweep is a list of jobs in a fixed order (for `compare`: worker × planner × seed; for
//! `tune`: the speed scales). Shard I of N runs the jobs whose index is I modulo N. Every job's
//! randomness comes from its own seed, never from the shard or from thread scheduling, so the
//! rows are the same whoever computes them.
//!
//! A shard file is CSV with `#` lines around it:
//!
//! ```text
//! # tandem shard 1
//! # kind compare
//! # run {"scene":"scenes/desktop_assembly.toml","scene_fnv64":"…","seeds":100,…}
//! # shard 2/8
//! # jobs 150
//! job,worker,planner,seed,…
//! …one row per job…
//! # end
//! ```
//!
//! `run` holds every parameter of the sweep (merging refuses files of different runs); `jobs`
//! the number of rows this shard must hold and `# end` the last line (so a truncated file is
//! found out); the first column is the job's index in the whole sweep.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use crate::UsageError;

pub use tandem_lab::shard::Shard;

/// A shard must write its rows somewhere.
pub fn needs_csv(shard: Shard, csv: Option<&Path>) -> Result<(), UsageError> {
    if shard != Shard::ALL && csv.is_none() {
        return Err(UsageError(
            "--shard needs --csv FILE: a shard writes its rows for `tandem merge`".into(),
        ));
    }
    Ok(())
}

/// Writes a shard's rows; for a shard (not the whole sweep) says so on standard error and
/// returns true: the shard's work is done.
pub fn write_rows(
    path: &Path,
    kind: &str,
    run: &str,
    shard: Shard,
    header: &str,
    rows: &[(usize, String)],
) -> Result<bool, UsageError> {
    write(path, kind, run, shard, header, rows)?;
    if shard == Shard::ALL {
        return Ok(false);
    }
    eprintln!(
        "shard {shard}: {} {kind} jobs written to {}",
        rows.len(),
        path.display()
    );
    Ok(true)
}

/// A shard file's contents.
#[derive(Debug, Clone, PartialEq)]
pub struct ShardFile {
    pub kind: String,
    pub run: String,
    pub shard: Shard,
    pub header: String,
    /// (job index, the rest of the row as written).
    pub rows: Vec<(usize, String)>,
}

const MAGIC: &str = "# tandem shard 1";

/// Writes a shard file. `rows` are (job index, CSV fields after the index). The whole sweep
/// (`Shard::ALL`: an unsharded run, or a merge) is a plain CSV, its header first, that any
/// CSV reader takes as it is; a shard carries its `#` lines for `tandem merge`.
pub fn write(
    path: &Path,
    kind: &str,
    run: &str,
    shard: Shard,
    header: &str,
    rows: &[(usize, String)],
) -> Result<(), UsageError> {
    let whole = shard == Shard::ALL;
    let mut text = if whole {
        format!("job,{header}\n")
    } else {
        format!(
            "{MAGIC}\n# kind {kind}\n# run {run}\n# shard {shard}\n# jobs {}\njob,{header}\n",
            rows.len()
        )
    };
    for (job, row) in rows {
        text += &format!("{job},{row}\n");
    }
    if !whole {
        text += "# end\n";
    }
    std::fs::write(path, text).map_err(|e| UsageError(format!("{}: {e}", path.display())))
}

/// Reads one shard file, checking that it is whole.
pub fn read(path: &Path) -> Result<ShardFile, UsageError> {
    let shown = path.display();
    let bad = |why: &str| UsageError(format!("{shown}: {why}"));
    let text = std::fs::read_to_string(path).map_err(|e| UsageError(format!("{shown}: {e}")))?;
    let mut lines = text.lines();
    if lines.next() != Some(MAGIC) {
        return Err(bad(
            "not a tandem shard file (written by --csv of compare or tune)",
        ));
    }
    let mut field = |name: &str| -> Result<String, UsageError> {
        lines
            .next()
            .and_then(|l| l.strip_prefix(&format!("# {name} ")))
            .map(str::to_string)
            .ok_or_else(|| bad(&format!("the `# {name}` line is missing")))
    };
    let kind = field("kind")?;
    let run = field("run")?;
    let shard = Shard::parse(&field("shard")?).map_err(|e| bad(&e.to_string()))?;
    let jobs: usize = field("jobs")?
        .parse()
        .map_err(|_| bad("`# jobs` is not a number"))?;
    let header = lines
        .next()
        .and_then(|l| l.strip_prefix("job,"))
        .ok_or_else(|| bad("the column header is missing"))?
        .to_string();
    let mut rows = Vec::with_capacity(jobs);
    let mut ended = false;
    for line in lines {
        if line == "# end" {
            ended = true;
            break;
        }
        let (job, rest) = line
            .split_once(',')
            .ok_or_else(|| bad(&format!("row {} is malformed", rows.len() + 1)))?;
        let job: usize = job.parse().map_err(|_| {
            bad(&format!(
                "row {}: job `{job}` is not a number",
                rows.len() + 1
            ))
        })?;
        if !shard.takes(job) {
            return Err(bad(&format!("job {job} does not belong to shard {shard}")));
        }
        rows.push((job, rest.to_string()));
    }
    if !ended || !text.ends_with("# end\n") {
        return Err(bad(&format!(
            "truncated: {} of {jobs} rows and no `# end` line",
            rows.len()
        )));
    }
    if rows.len() != jobs {
        return Err(bad(&format!(
            "holds {} rows, its header says {jobs}",
            rows.len()
        )));
    }
    Ok(ShardFile {
        kind,
        run,
        shard,
        header,
        rows,
    })
}

/// The shards of one run put back together.
pub struct Merged {
    pub kind: String,
    /// The run's parameters, as the shards recorded them.
    pub run: String,
    pub header: String,
    /// Every row, in job order.
    pub rows: Vec<(usize, String)>,
}

/// Reads shard files and checks that together they are one whole run: same kind and
/// parameters, shards 0 to N − 1 each exactly once.
pub fn read_all(paths: &[PathBuf]) -> Result<Merged, UsageError> {
    let files: Vec<(PathBuf, ShardFile)> = paths
        .iter()
        .map(|p| read(p).map(|f| (p.clone(), f)))
        .collect::<Result<_, _>>()?;
    let (first_path, first) = files
        .first()
        .ok_or_else(|| UsageError("merge needs at least one shard file".into()))?;
    let mut seen: BTreeMap<usize, &PathBuf> = BTreeMap::new();
    for (p, f) in &files {
        let differs = |what: &str| {
            UsageError(format!(
                "{} and {} are shards of different runs ({what} differs)",
                first_path.display(),
                p.display()
            ))
        };
        if f.kind != first.kind {
            return Err(differs("kind"));
        }
        if f.run != first.run {
            return Err(differs("parameters"));
        }
        if f.shard.count != first.shard.count || f.header != first.header {
            return Err(differs("shard count"));
        }
        if let Some(other) = seen.insert(f.shard.index, p) {
            return Err(UsageError(format!(
                "{} and {} are both shard {}",
                other.display(),
                p.display(),
                f.shard
            )));
        }
    }
    let missing: Vec<String> = (0..first.shard.count)
        .filter(|i| !seen.contains_key(i))
        .map(|i| format!("{i}/{}", first.shard.count))
        .collect();
    if !missing.is_empty() {
        return Err(UsageError(format!(
            "missing shards: {}",
            missing.join(", ")
        )));
    }
    let (kind, run, header) = (first.kind.clone(), first.run.clone(), first.header.clone());
    let mut rows: Vec<(usize, String)> = files.into_iter().flat_map(|(_, f)| f.rows).collect();
    rows.sort_by_key(|r| r.0);
    if rows.windows(2).any(|w| w[0].0 == w[1].0) || rows.iter().enumerate().any(|(i, r)| r.0 != i) {
        return Err(UsageError(
            "the shards' jobs do not make up the run (a job missing or twice)".into(),
        ));
    }
    Ok(Merged {
        kind,
        run,
        header,
        rows,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_split_the_jobs_and_parse_their_spec() {
        let s = Shard::parse("2/5").unwrap();
        assert_eq!((s.index, s.count), (2, 5));
        assert!(s.takes(7) && !s.takes(8));
        assert_eq!((0..12).filter(|j| s.takes(*j)).count(), 2);
        for bad in ["5/5", "1", "a/3", "1/0", "-1/3"] {
            assert!(Shard::parse(bad).is_err(), "{bad}");
        }
    }
}
