//! Tandem's experiments as a library: what the command line and the Python package share.
//!
//! - [`episode`]: one episode from names and a seed, as `tandem run` runs it: the worker (a
//!   preset or the scene's own), the planner, the safety mode, the line's earlier cycles the
//!   calibration starts from, and what it writes besides its result (recording, trace,
//!   percept log);
//! - [`report`]: the episode as `tandem run --json` prints it;
//! - [`fit`]: a trial's strokes as `tandem fit --per-trial --json` prints them;
//! - [`compare`]: a compare sweep (every preset worker × planner over the same seeds), its
//!   jobs and rows ([`sweep`]), which share of them a process runs and the files shards
//!   write ([`shard`]), shards put back together ([`merge`]), and their statistics
//!   ([`stats`]: what `tandem compare --json` prints);
//! - [`tune`]: the robot's actions at several speed scales, alone and with a person (a
//!   sweep over the scales with shards, as `tandem tune` runs it); [`watch`]: how a sweep
//!   reports its progress;
//! - [`generate`]: a random assembly line on the desk, as a scene folder, and [`demonstrate`]:
//!   demonstrations of a simulated worker for a scene's human model;
//! - [`identity`]: the digest that names a scene and the data it reads.
//!
//! Nothing here prints or exits: errors are [`LabError`]s, each one line naming what and where.

pub mod compare;
pub mod demonstrate;
pub mod episode;
pub mod error;
pub mod fit;
pub mod generate;
pub mod identity;
pub mod merge;
pub mod report;
pub mod shard;
pub mod stats;
pub mod sweep;
pub mod trace;
pub mod tune;
pub mod watch;

pub use episode::{
    check_seed, earlier_cycles, episode, planner, safety_mode, setup, worker, Files, WARM_UP_CYCLES,
};
pub use error::LabError;
pub use report::{decisions, DecisionOut, EpisodeReport};
pub use watch::{Quietly, Watch};
