//! Integration tests of dancebot-retarget, one binary.
mod robots;
