//! tandem-sim's integration tests, one module per subject, in one test binary: one link
//! instead of one per file.

mod arms;
mod ik;
mod motion;
mod robots;
