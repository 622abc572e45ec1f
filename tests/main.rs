//! End-to-end tests of the `dancebot` binary, one test binary (the cli crate's `main` test
//! target): the README's main job on both robots (bit-identical to its recorded
//! fingerprints), a real song through `dance` and `play` over the servo emulator, the MuJoCo
//! gate from a copy of the binary outside the source tree, bad input, `validate`, official
//! checkpoints, and `train` end to end. Model steps are slow in debug builds: run them with
//! `--release`, as the README's test command does.

mod conventions;
mod e2e;
mod meshes;
mod support;
mod train;
