//! Errors of training: each names the file (or checkpoint) and what was wrong with it.

use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum TrainError {
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// A training data file or folder is unusable.
    #[error("{path}: {problem}")]
    Data { path: PathBuf, problem: String },
    /// A checkpoint is missing a part or does not fit the model.
    #[error("checkpoint {path}: {problem}")]
    Checkpoint { path: PathBuf, problem: String },
    #[error(transparent)]
    Candle(#[from] candle_core::Error),
}
