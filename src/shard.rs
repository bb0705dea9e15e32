//! Sharded sweeps on the command line: a shard must write its rows (`--csv`), and says on
//! standard error what it wrote. The jobs, the shard files and their merge are the
//! library's ([`tandem_lab::shard`]).

use std::path::Path;

use crate::UsageError;

pub use tandem_lab::shard::{write, Shard};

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
