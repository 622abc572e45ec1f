//! dancebot-gcdance: the GCDance diffusion model in candle.
//!
//! Owns the SeqModel denoiser (body and hand FiLM transformer decoders), checkpoint
//! loading, the cosine diffusion schedule with DDIM/DDPM sampling, inpainting and
//! long-form generation, genre embeddings, the free-text genre classifier and the
//! Wav2CLIP audio encoder (music features).

pub mod checkpoint;
pub mod config;
pub mod diffusion;
pub mod edit;
pub mod error;
pub mod generate;
pub mod generator;
pub mod genre;
pub mod model;
pub mod prng;
pub mod sample;
pub mod train;
pub mod wav2clip;

pub use error::GcDanceError;
pub use generator::{Generator, GeneratorSpec, Wav2ClipFeed};
