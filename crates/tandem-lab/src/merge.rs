//! Shards of one sweep put back together as the sweep's own results: the rows of a compare
//! sweep, the runs of a tune sweep, exactly as the unsharded sweep gives them.

use std::path::PathBuf;

use crate::shard::{read_all, Merged};
use crate::sweep::Row;
use crate::tune::Run;
use crate::LabError;

/// What the merged shards hold.
#[derive(Debug, Clone, PartialEq)]
pub enum Sweep {
    /// A compare sweep over `seeds` seeds: every row, in job order.
    Compare { seeds: u64, rows: Vec<Row> },
    /// A tune sweep of the scene file `scene` (as the shards name it): every run, in job order.
    Tune { scene: String, runs: Vec<Run> },
}

/// Reads the shard files of one sweep, checks that together they are the whole of it
/// ([`read_all`]), and reads their rows back.
pub fn merge(files: &[PathBuf]) -> Result<(Merged, Sweep), LabError> {
    let merged = read_all(files)?;
    let bad = LabError::ShardRows;
    let params: serde_json::Value = serde_json::from_str(&merged.run)
        .map_err(|e| bad(format!("the shards' run parameters are not readable: {e}")))?;
    let sweep = match merged.kind.as_str() {
        crate::compare::SHARD_KIND => Sweep::Compare {
            seeds: params["seeds"]
                .as_u64()
                .ok_or_else(|| bad("the shards do not say how many seeds".into()))?,
            rows: merged
                .rows
                .iter()
                .map(|(job, text)| Row::from_csv(*job, text))
                .collect::<Result<_, _>>()
                .map_err(bad)?,
        },
        crate::tune::SHARD_KIND => Sweep::Tune {
            scene: params["scene"].as_str().unwrap_or("the scene").to_string(),
            runs: merged
                .rows
                .iter()
                .map(|(job, text)| Run::from_row(*job, text))
                .collect::<Result<_, _>>()
                .map_err(bad)?,
        },
        other => {
            return Err(bad(format!(
                "shards of `{other}`: merge knows compare and tune"
            )))
        }
    };
    Ok((merged, sweep))
}
