//! tandem-human's integration tests, one module per subject, in one test binary: one link
//! instead of one per file.

mod adaptation;
mod common;
mod extraction;
mod fitting;
mod nominal;
mod recognition;
mod uncertainty;
mod workers;
