//! Which share of a sweep's jobs one process runs, and the file a shard writes so that the
//! shards can be put back together exactly ([`read_all`]).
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

use crate::LabError;

/// Which share of the jobs this process runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    pub index: usize,
    pub count: usize,
}

/// The batch schedulers' array index variables, in the order `auto` tries them.
pub const INDEX_VARIABLES: [&str; 2] = ["SLURM_ARRAY_TASK_ID", "JOB_COMPLETION_INDEX"];

impl Shard {
    /// The whole sweep in one process.
    pub const ALL: Shard = Shard { index: 0, count: 1 };

    /// Reads `I/N`, or `auto/N` (I from `SLURM_ARRAY_TASK_ID` or `JOB_COMPLETION_INDEX`).
    pub fn parse(text: &str) -> Result<Shard, LabError> {
        let bad = |why: String| LabError::Shard {
            text: text.to_string(),
            why,
        };
        let (i, n) = text
            .split_once('/')
            .ok_or_else(|| bad("expected I/N (or auto/N)".into()))?;
        let count: usize = n
            .parse()
            .map_err(|_| bad(format!("N must be a whole number, got `{n}`")))?;
        if count == 0 {
            return Err(bad("N must be at least 1".into()));
        }
        let index = if i == "auto" {
            let (var, value) = INDEX_VARIABLES
                .iter()
                .find_map(|v| std::env::var(v).ok().map(|x| (*v, x)))
                .ok_or_else(|| {
                    bad(format!(
                        "auto needs one of {} in the environment",
                        INDEX_VARIABLES.join(", ")
                    ))
                })?;
            value
                .trim()
                .parse()
                .map_err(|_| bad(format!("{var} = `{value}` is not a whole number")))?
        } else {
            i.parse()
                .map_err(|_| bad(format!("I must be a whole number or auto, got `{i}`")))?
        };
        if index >= count {
            return Err(bad(format!(
                "I must be below N (shards are 0 to {})",
                count - 1
            )));
        }
        Ok(Shard { index, count })
    }

    pub fn takes(&self, job: usize) -> bool {
        job % self.count == self.index
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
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
) -> Result<(), LabError> {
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
    std::fs::write(path, text).map_err(|e| LabError::file(path, e))
}

/// Reads one shard file, checking that it is whole.
pub fn read(path: &Path) -> Result<ShardFile, LabError> {
    let bad = |why: &str| LabError::file(path, why);
    let text = std::fs::read_to_string(path).map_err(|e| LabError::file(path, e))?;
    let mut lines = text.lines();
    if lines.next() != Some(MAGIC) {
        return Err(bad(
            "not a tandem shard file (written by --csv of compare or tune)",
        ));
    }
    let mut field = |name: &str| -> Result<String, LabError> {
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
pub fn read_all(paths: &[PathBuf]) -> Result<Merged, LabError> {
    let files: Vec<(PathBuf, ShardFile)> = paths
        .iter()
        .map(|p| read(p).map(|f| (p.clone(), f)))
        .collect::<Result<_, _>>()?;
    let (first_path, first) = files.first().ok_or(LabError::NoShards)?;
    let mut seen: BTreeMap<usize, &PathBuf> = BTreeMap::new();
    for (p, f) in &files {
        let differs = |what: &'static str| LabError::ShardsDiffer {
            first: first_path.clone(),
            other: p.clone(),
            what,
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
            return Err(LabError::ShardTwice {
                first: other.to_path_buf(),
                other: p.clone(),
                shard: f.shard.to_string(),
            });
        }
    }
    let missing: Vec<String> = (0..first.shard.count)
        .filter(|i| !seen.contains_key(i))
        .map(|i| format!("{i}/{}", first.shard.count))
        .collect();
    if !missing.is_empty() {
        return Err(LabError::MissingShards(missing.join(", ")));
    }
    let (kind, run, header) = (first.kind.clone(), first.run.clone(), first.header.clone());
    let mut rows: Vec<(usize, String)> = files.into_iter().flat_map(|(_, f)| f.rows).collect();
    rows.sort_by_key(|r| r.0);
    if rows.windows(2).any(|w| w[0].0 == w[1].0) || rows.iter().enumerate().any(|(i, r)| r.0 != i) {
        return Err(LabError::ShardJobs);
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
