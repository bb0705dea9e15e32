//! `tandem merge`: shard files of one sweep back into the table and JSON that the unsharded
//! run prints — the same bytes, since both are computed from the same rows in job order. The
//! merge itself is the library's ([`tandem_lab::merge`]).

use std::path::{Path, PathBuf};

use tandem_lab::merge::{merge, Sweep};

use crate::shard::{self, Shard};
use crate::UsageError;

pub fn run(files: &[PathBuf], json: bool, csv: Option<&Path>) -> Result<(), UsageError> {
    let (merged, sweep) = merge(files)?;
    if let Some(out) = csv {
        let m = &merged;
        shard::write(out, &m.kind, &m.run, Shard::ALL, &m.header, &m.rows)?;
    }
    match sweep {
        Sweep::Compare { seeds, rows } => crate::tables::report(&rows, seeds, json, None),
        Sweep::Tune { scene, runs } => crate::tune_cmd::report(Path::new(&scene), &runs, json),
    }
}
