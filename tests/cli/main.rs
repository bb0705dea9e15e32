//! The command line's end-to-end tests, one module per command, in one test binary: one link
//! instead of one per file, and their tests run side by side.

mod common;
mod fit;
mod plan;
mod replay;
mod robot;
mod run;
mod scene;
mod shard;
mod tune;
