//! Integration tests of dancebot-retarget, one binary.
mod any_shape;
mod balance;
mod clips;
mod meshes;
mod props;
mod robots;
mod synth;
mod synthetic;
mod third_robot;
mod zmp;
