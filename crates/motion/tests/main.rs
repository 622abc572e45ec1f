//! Golden and file tests of dancebot-motion, one binary to save link time. They read
//! `../shared` in place (the repository's sibling folder).

#[path = "suite/clips.rs"]
mod clips;
#[path = "suite/common.rs"]
mod common;
#[path = "suite/fk.rs"]
mod fk;
#[path = "suite/formats.rs"]
mod formats;
#[path = "suite/frame319.rs"]
mod frame319;
#[path = "suite/malformed.rs"]
mod malformed;
#[path = "suite/metrics.rs"]
mod metrics;
#[path = "suite/rotations.rs"]
mod rotations;
