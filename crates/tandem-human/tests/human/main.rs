//! tandem-human's integration tests, one module per subject, in one test binary: one link
//! instead of one per file.

mod common;
mod adaptation;
mod extraction;
mod fitting;
mod recognition;
mod uncertainty;
mod workers;
