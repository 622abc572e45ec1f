//! The high-level API: a loaded model + schedule + genre table that turns music features
//! and a genre into a [`Motion`].

use crate::checkpoint::Checkpoint;
use crate::config::{ModelConfig, MusicFeature, NFEATS, STFT_WIDTH};
use crate::diffusion::{Schedule, T_STEPS};
use crate::edit::EditMask;
use crate::genre::{Genre, GenreTable};
use crate::model::SeqModel;
use crate::sample::{n_windows, sample, stitch_windows, Constraint, SampleOptions};
use crate::GcDanceError;
use candle_core::Tensor;
use dancebot_motion::frame319::FRAME_DIM;
use dancebot_motion::{Motion, MotionFormat};
use std::path::Path;

/// Per-frame music features at 30 fps. Missing features are an error unless
/// `zero_missing_wav2clip` is set in [`GenerateOptions`].
#[derive(Debug, Clone, Default, PartialEq)]
pub struct MusicFeatures {
    /// Real part of the STFT, frames × 193 (crates/music `Song::stft_real`).
    pub stft: Vec<f32>,
    /// Wav2CLIP embeddings, frames × 512 (see [`crate::wav2clip`]), if computed.
    pub wav2clip: Option<Vec<f32>>,
}

impl MusicFeatures {
    /// The STFT feature of a song (Wav2CLIP is added separately: it needs weights).
    pub fn from_song(song: &dancebot_music::Song) -> Self {
        MusicFeatures {
            stft: song.stft_real.clone(),
            wav2clip: None,
        }
    }

    /// The STFT feature plus Wav2CLIP embeddings of the song's 15 360 Hz samples, computed
    /// with `encoder` (one embedding per 512 samples; the shortest feature decides the
    /// frame count, as in the official dataset).
    pub fn from_song_with_wav2clip(
        song: &dancebot_music::Song,
        encoder: &crate::wav2clip::Wav2Clip,
    ) -> Result<Self, GcDanceError> {
        Ok(MusicFeatures {
            stft: song.stft_real.clone(),
            wav2clip: Some(encoder.embed(&song.samples)?),
        })
    }

    /// Number of frames for a Wav2CLIP width (the shortest feature decides, as the
    /// official dataset does).
    pub fn frames(&self, wav2clip_width: usize) -> usize {
        let n = self.stft.len() / STFT_WIDTH;
        match &self.wav2clip {
            Some(w) => n.min(w.len() / wav2clip_width.max(1)),
            None => n,
        }
    }
}

/// Generation settings.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct GenerateOptions {
    pub sample: SampleOptions,
    /// Generate the whole song with overlapping windows (otherwise only the first 4 s).
    pub long_form: bool,
    /// Feed zeros where the Wav2CLIP feature is missing (degraded; for STFT-only runs).
    pub zero_missing_wav2clip: bool,
}

/// A ready-to-sample GCDance model.
#[derive(Debug, Clone)]
pub struct GcDance {
    pub model: SeqModel,
    pub schedule: Schedule,
    pub genres: Option<GenreTable>,
}

impl GcDance {
    /// Load a checkpoint (`.safetensors` or official `.pt`).
    pub fn load(path: &Path) -> Result<Self, GcDanceError> {
        Ok(Self::from_checkpoint(Checkpoint::load(path)?))
    }

    pub fn from_checkpoint(ck: Checkpoint) -> Self {
        GcDance {
            model: ck.model,
            schedule: Schedule::cosine(T_STEPS),
            genres: ck.genres,
        }
    }

    pub fn config(&self) -> &ModelConfig {
        self.model.config()
    }

    /// Whether the checkpoint's condition includes Wav2CLIP embeddings (the official one
    /// does: 705 = 512 Wav2CLIP + 193 STFT).
    pub fn needs_wav2clip(&self) -> bool {
        self.config().features.contains(&MusicFeature::Wav2clip)
    }

    /// Replace the genre table (e.g. a user-supplied CLIP table file).
    pub fn set_genre_table(&mut self, table: GenreTable) -> Result<(), GcDanceError> {
        if table.width() != self.config().text_dim() {
            return Err(GcDanceError::GenreWidth {
                got: table.width(),
                want: self.config().text_dim(),
            });
        }
        self.genres = Some(table);
        Ok(())
    }

    fn text(&self, genre: Genre, b: usize) -> Result<Tensor, GcDanceError> {
        let d = self.config().text_dim();
        let table = self
            .genres
            .as_ref()
            .ok_or(GcDanceError::NoGenreTable { width: d })?;
        if table.width() != d {
            return Err(GcDanceError::GenreWidth {
                got: table.width(),
                want: d,
            });
        }
        let row = table.row(genre).to_vec();
        Ok(Tensor::from_vec(
            row.repeat(b),
            (b, d),
            self.model.device(),
        )?)
    }

    /// The (frames × cond_feature_dim) condition: [Wav2CLIP | STFT] per frame.
    fn cond_rows(
        &self,
        music: &MusicFeatures,
        zero_w2c: bool,
    ) -> Result<(Vec<f32>, usize), GcDanceError> {
        let d = self.config().latent_dim;
        let frames = music.frames(d);
        if frames == 0 {
            return Err(GcDanceError::NoMusic);
        }
        let w2c = match &music.wav2clip {
            Some(w) => {
                if w.len() % d != 0 {
                    return Err(GcDanceError::FeatureWidth {
                        feature: MusicFeature::Wav2clip,
                        got: w.len(),
                        want: d,
                    });
                }
                Some(w)
            }
            None if zero_w2c => None,
            None => {
                return Err(GcDanceError::MissingFeature {
                    feature: MusicFeature::Wav2clip,
                    hint: " (compute it with the Wav2CLIP encoder from the official Wav2CLIP.pt weights, \
                           CLI: --wav2clip WAV2CLIP.pt; or explicitly accept zeros, degraded: --zero-wav2clip)"
                        .into(),
                })
            }
        };
        let c = d + STFT_WIDTH;
        let mut rows = vec![0f32; frames * c];
        for t in 0..frames {
            if let Some(w) = w2c {
                rows[t * c..t * c + d].copy_from_slice(&w[t * d..(t + 1) * d]);
            }
            rows[t * c + d..(t + 1) * c]
                .copy_from_slice(&music.stft[t * STFT_WIDTH..(t + 1) * STFT_WIDTH]);
        }
        Ok((rows, frames))
    }

    /// Windows of the condition: b × L × C, offset by L/2, the tail padded by repeating
    /// the last frame.
    fn windows(
        &self,
        rows: &[f32],
        frames: usize,
        long: bool,
    ) -> Result<(Tensor, usize), GcDanceError> {
        let l = self.config().seq_len;
        let c = self.config().cond_feature_dim;
        let b = if long { n_windows(frames, l) } else { 1 };
        let mut data = Vec::with_capacity(b * l * c);
        for w in 0..b {
            for t in 0..l {
                let src = (w * l / 2 + t).min(frames - 1);
                data.extend_from_slice(&rows[src * c..(src + 1) * c]);
            }
        }
        Ok((Tensor::from_vec(data, (b, l, c), self.model.device())?, b))
    }

    /// Raw 319-d frames for the music: one 4-s window, or long-form the whole song in
    /// 120 + 60(b − 1) frames.
    pub fn generate_frames(
        &self,
        music: &MusicFeatures,
        genre: Genre,
        opts: &GenerateOptions,
    ) -> Result<Vec<[f32; NFEATS]>, GcDanceError> {
        let (rows, frames) = self.cond_rows(music, opts.zero_missing_wav2clip)?;
        let (cond, b) = self.windows(&rows, frames, opts.long_form)?;
        let text = self.text(genre, b)?;
        let x = sample(
            &self.model,
            &self.schedule,
            &cond,
            &text,
            &opts.sample,
            None,
            opts.long_form,
        )?;
        // Long form: 120 + 60(b − 1) frames, as the official long mode writes; the last
        // window may run past the music (its condition repeats the last frame).
        stitch_windows(&x).map_err(Into::into)
    }

    /// Generate a dance as a [`Motion`] (30 fps, contacts from the 4 contact dims), as long
    /// as the music: the windows cover whole 2-s strides, and a robot that goes on dancing
    /// after the song has ended is not what anyone asked for, so the frames past the last
    /// music frame are dropped ([`Self::generate_frames`] keeps the official length).
    pub fn generate(
        &self,
        music: &MusicFeatures,
        genre: Genre,
        opts: &GenerateOptions,
    ) -> Result<Motion, GcDanceError> {
        let mut frames = self.generate_frames(music, genre, opts)?;
        frames.truncate(music.frames(self.config().latent_dim).max(1));
        frames_to_motion(&frames)
    }

    /// Edit one window: keep `known` (L × 319 frames) where `mask` says so, generate the rest.
    pub fn edit(
        &self,
        music: &MusicFeatures,
        genre: Genre,
        known: &[[f32; NFEATS]],
        mask: &EditMask,
        opts: &GenerateOptions,
    ) -> Result<Vec<[f32; NFEATS]>, GcDanceError> {
        let l = self.config().seq_len;
        if known.len() != l || mask.frames() != l {
            return Err(GcDanceError::KnownFrames {
                got: known.len(),
                want: l,
            });
        }
        let (rows, frames) = self.cond_rows(music, opts.zero_missing_wav2clip)?;
        let (cond, _) = self.windows(&rows, frames, false)?;
        let text = self.text(genre, 1)?;
        let value = Tensor::from_vec(known.concat(), (1, l, NFEATS), self.model.device())?;
        let x = sample(
            &self.model,
            &self.schedule,
            &cond,
            &text,
            &opts.sample,
            Some(Constraint {
                value: &value,
                mask,
            }),
            false,
        )?;
        stitch_windows(&x).map_err(Into::into)
    }
}

/// 319-d frames → Motion: contacts clamped to [0, 1], rotations through Gram-Schmidt and
/// axis-angle (motion crate).
pub fn frames_to_motion(frames: &[[f32; NFEATS]]) -> Result<Motion, GcDanceError> {
    let frames: Vec<[f32; FRAME_DIM]> = frames
        .iter()
        .map(|f| {
            let mut g = *f;
            g[..4].iter_mut().for_each(|c| *c = c.clamp(0.0, 1.0));
            g
        })
        .collect();
    Ok(Motion::from_frames319(
        &frames,
        dancebot_motion::GCDANCE_FPS,
        MotionFormat::Generated {
            generator: "gcdance".into(),
        },
        "GCDance output",
    )?)
}
