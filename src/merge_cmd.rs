//! `tandem merge`: shard files of one sweep back into the table and JSON that the unsharded
//! run prints — the same bytes, since both are computed from the same rows in job order.

use std::path::{Path, PathBuf};

use crate::shard::{self, Shard};
use crate::UsageError;
use tandem_lab::sweep::Row;

pub fn run(files: &[PathBuf], json: bool, csv: Option<&Path>) -> Result<(), UsageError> {
    let shard::Merged {
        kind,
        run: identity,
        header,
        rows,
    } = shard::read_all(files)?;
    let params: serde_json::Value = serde_json::from_str(&identity)
        .map_err(|e| UsageError(format!("the shards' run parameters are not readable: {e}")))?;
    if let Some(out) = csv {
        shard::write(out, &kind, &identity, Shard::ALL, &header, &rows)?;
    }
    match kind.as_str() {
        "compare" => {
            let rows: Vec<Row> = rows
                .iter()
                .map(|(job, text)| Row::from_csv(*job, text))
                .collect::<Result<_, _>>()
                .map_err(UsageError)?;
            let seeds = params["seeds"]
                .as_u64()
                .ok_or_else(|| UsageError("the shards do not say how many seeds".into()))?;
            crate::tables::report(&rows, seeds, json, None)
        }
        "tune" => {
            let runs = crate::tune_cmd::runs_from_rows(&rows)?;
            let scene = params["scene"].as_str().unwrap_or("the scene");
            crate::tune_cmd::report(Path::new(scene), &runs, json)
        }
        other => Err(UsageError(format!(
            "shards of `{other}`: merge knows compare and tune"
        ))),
    }
}
