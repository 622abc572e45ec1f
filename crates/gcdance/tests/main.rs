//! The integration tests of dancebot-gcdance, one test binary (`[[test]] name = "main"`):
//! golden parity with the official code, checkpoints, sampling, training and Wav2CLIP.
//! Run with `--release` (candle is ~150x slower in debug).

mod common;
mod diffusion_golden;
mod model_parity;
mod official_pt;
mod sampling;
mod training;
mod wav2clip_reference;
