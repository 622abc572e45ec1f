//! Integration tests of dancebot-sim, one binary. MuJoCo tests print `SKIP <test>: <why>`
//! and pass when no MuJoCo library can be found (install one with `dancebot setup mujoco`).
mod builtin;
mod clips;
mod common;
mod mjcf;
mod physics;
mod preview;
