//! Errors of the choreographer. Every variant names the song (or producer) and the problem.

/// What can go wrong turning a song into a dance.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ChoreoError {
    /// The song is unusable as a rhythm source (empty, NaN times, beats out of order...).
    #[error("{song}: {problem}")]
    Song { song: String, problem: String },
    /// The produced motion broke one of `Motion`'s invariants (a bug, reported not hidden).
    #[error("choreographer produced an invalid motion: {0}")]
    Internal(String),
}
