//! What goes wrong with what a user asked for.

use std::path::PathBuf;

use tandem_cosim::{CosimError, WARM_UP_SEEDS};

/// A failure caused by the user's input (a name, a seed, a file), one line naming it.
#[derive(Debug, thiserror::Error)]
pub enum LabError {
    #[error("unknown worker `{name}` (known: {known})")]
    UnknownWorker { name: String, known: String },
    #[error("unknown planner `{0}` (robust, baseline, adaptive or human)")]
    UnknownPlanner(String),
    #[error("unknown safety mode `{0}` (ssm, pfl or off)")]
    UnknownSafetyMode(String),
    #[error(
        "seed {0}: seeds from {WARM_UP_SEEDS} (2^40) on are the earlier cycles' (--warm-up); use a smaller one"
    )]
    SeedTaken(u64),
    #[error("--shard {text}: {why}")]
    Shard { text: String, why: String },
    #[error("merge needs at least one shard file")]
    NoShards,
    #[error("{} and {} are shards of different runs ({what} differs)", first.display(), other.display())]
    ShardsDiffer {
        first: PathBuf,
        other: PathBuf,
        what: &'static str,
    },
    #[error("{} and {} are both shard {shard}", first.display(), other.display())]
    ShardTwice {
        first: PathBuf,
        other: PathBuf,
        shard: String,
    },
    #[error("missing shards: {0}")]
    MissingShards(String),
    #[error("the shards' jobs do not make up the run (a job missing or twice)")]
    ShardJobs,
    /// What the rows or parameters of merged shards do not give (the message names the job).
    #[error("{0}")]
    ShardRows(String),
    #[error("--seeds must be at least 2 (a spread needs two episodes), got {0}")]
    TooFewSeeds(u64),
    #[error("`{0}`: expected `auto`, `per-axis` or a number of strokes ≥ 1")]
    StrokeCount(String),
    /// A file that could not be read, parsed or written.
    #[error("{}: {message}", path.display())]
    File { path: PathBuf, message: String },
    #[error("the earlier cycles (--warm-up {cycles}): {source}")]
    EarlierCycles { cycles: u64, source: CosimError },
    /// An option outside its range (the message names the option).
    #[error("{0}")]
    Option(String),
    /// What a scene's physical part or its demonstrations cannot give (the message names the
    /// file).
    #[error("{0}")]
    Scene(String),
    /// A sweep told to stop by its watcher before it ended.
    #[error("stopped before the end, as asked")]
    Stopped,
    /// The scene, or an episode of it.
    #[error(transparent)]
    Cosim(#[from] CosimError),
}

impl LabError {
    /// A failure of the file at `path`.
    pub fn file(path: &std::path::Path, e: impl std::fmt::Display) -> LabError {
        LabError::File {
            path: path.to_path_buf(),
            message: e.to_string(),
        }
    }
}
