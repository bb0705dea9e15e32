//! Which share of a sweep's jobs one process runs.
//!
//! A sweep is a list of jobs in a fixed order (for `compare`: worker × planner × seed; for
//! `tune`: the speed scales). Shard I of N runs the jobs whose index is I modulo N. Every job's
//! randomness comes from its own seed, never from the shard or from thread scheduling, so the
//! rows are the same whoever computes them.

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
