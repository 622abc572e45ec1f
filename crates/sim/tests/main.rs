//! Integration tests of dancebot-sim, one binary.
mod mjcf;
