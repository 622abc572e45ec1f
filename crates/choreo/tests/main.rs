//! Integration tests of the choreographer, one binary (see style.md).

mod common;
mod feet;
mod genres;
mod golden;
mod metrics;
mod physics;
mod plausibility;
mod sequencing;
