//! Integration tests of dancebot-retarget, one binary.
mod clips;
mod robots;
mod synth;
mod synthetic;
