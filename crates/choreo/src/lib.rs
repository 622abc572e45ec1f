//! dancebot-choreo: the built-in beat-synced choreographer.
//!
//! Owns the move vocabulary (keyframed in beats, grouped by genre family) and the
//! phrase-level sequencer that turns a `Song` and a genre into a `Motion`.
