//! Errors of the choreographer. Every variant names the song (or producer) and the problem.

/// What can go wrong turning a song into a dance.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ChoreoError {
    /// The song's duration is not a positive number (an empty or broken `Song`).
    #[error("{song}: duration {duration_s} s is not a positive number")]
    Duration { song: String, duration_s: f64 },
    /// A beat time is NaN or infinite.
    #[error("{song}: beat {beat} has a non-finite time")]
    BeatTime { song: String, beat: usize },
    /// Beat `beat` is not after the one before it.
    #[error("{song}: beat times are not increasing at beat {beat} ({prev_s} s then {next_s} s)")]
    BeatOrder {
        song: String,
        beat: usize,
        prev_s: f64,
        next_s: f64,
    },
    /// The loudness envelope contains NaN or infinity.
    #[error("{song}: energy envelope contains NaN or infinity")]
    Energy { song: String },
    /// The produced motion broke one of `Motion`'s invariants (a bug, reported not hidden).
    #[error("choreographer produced an invalid motion: {0}")]
    Internal(String),
}
