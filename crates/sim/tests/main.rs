//! Integration tests of dancebot-sim, one binary. The MuJoCo tests load MuJoCo the
//! documented way or set it up in the project's .venv as `dancebot setup mujoco` does
//! (`mujoco::load_or_setup`); where that fails they fail with the reason, never pass unrun.
mod balance;
mod builtin;
mod cdp;
mod clips;
mod common;
mod meshes;
mod mjcf;
mod page;
mod physics;
mod preview;
