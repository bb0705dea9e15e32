//! What the command-line tests share.

use std::process::{Command, Output};

/// `tandem ARGS...`, run from the repository's root.
pub fn tandem(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_tandem"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("the tandem binary runs")
}
