//! tandem-plan's integration tests, one module per subject, in one test binary: one link
//! instead of one per file.

mod cases;
mod exact;
mod oracle;
mod schedule;
