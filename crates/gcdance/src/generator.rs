//! The checkpoint policy of `dancebot generate`/`dance`/`validate` in one place: which
//! weights a path means, where the genre table comes from, where the Wav2CLIP music
//! feature comes from (encoder weights, zeros, or refused), and the sampler settings.
//!
//! [`GeneratorSpec::load`] checks everything that does not depend on the song up front
//! (and in the order the CLI always reported it); [`Generator::generate`] then turns one
//! song and genre into a [`Motion`].

use crate::generate::{GcDance, GenerateOptions, MusicFeatures};
use crate::genre::{Genre, GenreTable};
use crate::sample::{Method, SampleOptions};
use crate::train::checkpoint::{inference_weights, trained_without_wav2clip};
use crate::wav2clip::{self, Wav2Clip};
use crate::GcDanceError;
use dancebot_motion::Motion;
use std::path::PathBuf;

/// What to load: a checkpoint and the optional pieces that complete it.
#[derive(Debug, Clone, PartialEq)]
pub struct GeneratorSpec {
    /// `.safetensors`, official `.pt`, or a `dancebot train` folder (its EMA weights).
    pub checkpoint: PathBuf,
    /// Wav2CLIP encoder weights, for checkpoints whose condition includes Wav2CLIP.
    pub wav2clip: Option<PathBuf>,
    /// Without `wav2clip`, feed zeros where the checkpoint expects Wav2CLIP (degraded;
    /// explicit opt-in). Checkpoints trained without Wav2CLIP get zeros anyway.
    pub zero_wav2clip: bool,
    /// A genre-embedding table that replaces (or supplies) the checkpoint's own.
    pub genre_table: Option<PathBuf>,
    /// Clamp the predicted clean sample to [−1, 1] at every step (the official sampler).
    pub clamp: bool,
}

/// Where a loaded generator's Wav2CLIP feature comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Wav2ClipFeed {
    /// Computed from the song with the encoder.
    Encoder,
    /// Zeros (trained without Wav2CLIP, or the user's opt-in).
    Zeros,
    /// The checkpoint does not use Wav2CLIP.
    Unused,
}

/// A checkpoint ready to sample, with its music-feature source and sampler settings.
#[derive(Debug)]
pub struct Generator {
    model: GcDance,
    /// The weights file actually loaded (a training folder's `ema.safetensors`).
    checkpoint: PathBuf,
    encoder: Option<Wav2Clip>,
    zero_wav2clip: bool,
    clamp: bool,
}

impl GeneratorSpec {
    /// Load the checkpoint and apply the policy: a `dancebot train` folder samples from its
    /// EMA weights; `genre_table` replaces the checkpoint's table, which must otherwise be
    /// inside; a model that expects Wav2CLIP needs encoder weights (of its width) or
    /// `zero_wav2clip`, unless it was trained without Wav2CLIP (then zeros, as in training).
    pub fn load(&self) -> Result<Generator, GcDanceError> {
        let ckpt = inference_weights(&self.checkpoint);
        let trained_zero = trained_without_wav2clip(&ckpt);
        let mut model = GcDance::load(&ckpt).map_err(|e| GcDanceError::LoadCheckpoint {
            path: ckpt.clone(),
            source: Box::new(e),
        })?;
        match &self.genre_table {
            Some(t) => {
                let table = GenreTable::load(t)?;
                model
                    .set_genre_table(table)
                    .map_err(|e| GcDanceError::GenreTableFor {
                        table: t.clone(),
                        checkpoint: ckpt.clone(),
                        source: Box::new(e),
                    })?;
            }
            None if model.genres.is_none() => {
                return Err(GcDanceError::NoGenreTableIn {
                    checkpoint: ckpt,
                    width: model.config().latent_dim,
                })
            }
            None => {}
        }
        let encoder = match &self.wav2clip {
            Some(w) => {
                let latent = model.config().latent_dim;
                if latent != wav2clip::WIDTH {
                    return Err(GcDanceError::Wav2ClipWidth {
                        checkpoint: ckpt,
                        latent,
                        width: wav2clip::WIDTH,
                    });
                }
                Some(Wav2Clip::load(w).map_err(|e| GcDanceError::LoadWav2Clip {
                    path: w.clone(),
                    source: Box::new(e),
                })?)
            }
            None if model.needs_wav2clip() && !trained_zero && !self.zero_wav2clip => {
                return Err(GcDanceError::Wav2ClipNeeded {
                    checkpoint: ckpt,
                    cond: model.config().cond_feature_dim,
                    latent: model.config().latent_dim,
                })
            }
            None => None,
        };
        let zero_wav2clip = trained_zero || (self.wav2clip.is_none() && self.zero_wav2clip);
        Ok(Generator {
            model,
            checkpoint: ckpt,
            encoder,
            zero_wav2clip,
            clamp: self.clamp,
        })
    }
}

impl Generator {
    /// The weights file loaded.
    pub fn checkpoint(&self) -> &std::path::Path {
        &self.checkpoint
    }

    /// The loaded model.
    pub fn model(&self) -> &GcDance {
        &self.model
    }

    /// Where the Wav2CLIP feature comes from.
    pub fn wav2clip_feed(&self) -> Wav2ClipFeed {
        if self.encoder.is_some() {
            Wav2ClipFeed::Encoder
        } else if self.zero_wav2clip {
            Wav2ClipFeed::Zeros
        } else {
            Wav2ClipFeed::Unused
        }
    }

    /// One line naming the checkpoint and the sampler settings, e.g. "GCDance diffusion
    /// model, checkpoint m.safetensors, 50 DDIM steps with Wav2CLIP features".
    pub fn describe(&self, steps: usize) -> String {
        format!(
            "GCDance diffusion model, checkpoint {}, {} DDIM steps{}{}",
            self.checkpoint.display(),
            steps,
            if self.clamp { "" } else { ", x0 unclamped" },
            match self.wav2clip_feed() {
                Wav2ClipFeed::Encoder => " with Wav2CLIP features",
                Wav2ClipFeed::Zeros => " (Wav2CLIP features: zeros)",
                Wav2ClipFeed::Unused => "",
            }
        )
    }

    /// A dance for the whole song: DDIM with `steps` steps (η = 1), long-form windows,
    /// the same `seed` giving the same dance.
    pub fn generate(
        &self,
        song: &dancebot_music::Song,
        genre: Genre,
        steps: usize,
        seed: u64,
    ) -> Result<Motion, GcDanceError> {
        let music = match &self.encoder {
            Some(enc) => MusicFeatures::from_song_with_wav2clip(song, enc).map_err(|e| {
                GcDanceError::Wav2ClipFeatures {
                    song: song.name.clone(),
                    source: Box::new(e),
                }
            })?,
            None => MusicFeatures::from_song(song),
        };
        let opts = GenerateOptions {
            sample: SampleOptions {
                method: Method::Ddim { steps, eta: 1.0 },
                seed,
                clamp_x0: self.clamp,
                ..SampleOptions::default()
            },
            long_form: true,
            zero_missing_wav2clip: self.zero_wav2clip,
        };
        self.model
            .generate(&music, genre, &opts)
            .map_err(|e| GcDanceError::GeneratingWith {
                checkpoint: self.checkpoint.clone(),
                source: Box::new(e),
            })
    }
}
