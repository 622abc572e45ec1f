//! The one error type of the crate: every fallible public function returns
//! [`GcDanceError`], whose variants name the file, tensor or setting that was wrong.

use crate::config::MusicFeature;
use crate::genre::Genre;
use std::path::PathBuf;

/// Everything that can go wrong in dancebot-gcdance, grouped by where it arises.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum GcDanceError {
    // --- files -------------------------------------------------------------------------
    /// A file or folder could not be read or written.
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// A file is unreadable or not in the expected format (checkpoint, genre table,
    /// Wav2CLIP weights, PRNG manifest).
    #[error("{path}: {msg}")]
    File { path: PathBuf, msg: String },

    // --- model configuration -----------------------------------------------------------
    #[error("invalid model config JSON: {msg}")]
    ConfigJson { msg: String },
    #[error("latent_dim {latent} is not divisible by num_heads {heads}")]
    ConfigHeads { latent: usize, heads: usize },
    #[error("latent_dim {latent} must be even (rotary embedding)")]
    ConfigOddLatent { latent: usize },
    #[error("cond_feature_dim {got} must be latent_dim + 193 = {want} (the Wav2CLIP width is tied to latent_dim)")]
    ConfigCondDim { got: usize, want: usize },
    #[error("config {field} must be > 0")]
    ConfigZero { field: &'static str },
    #[error("features must be [\"wav2clip\", \"stft\"] (the official layout); got {got:?}")]
    ConfigFeatures { got: Vec<MusicFeature> },

    // --- checkpoints -------------------------------------------------------------------
    /// The checkpoint's config metadata is unusable (`source` is a `Config*` variant).
    #[error("{path}: bad model config: {source}")]
    CheckpointConfig {
        path: PathBuf,
        #[source]
        source: Box<GcDanceError>,
    },
    #[error("{path}: weights do not fit the config: {msg}")]
    CheckpointWeights { path: PathBuf, msg: String },
    /// The genre table in (or for) a checkpoint is unusable (`source` is a `GenreTable*`
    /// variant).
    #[error("{path}: genre table: {source}")]
    CheckpointGenre {
        path: PathBuf,
        #[source]
        source: Box<GcDanceError>,
    },

    // --- genre tables ------------------------------------------------------------------
    #[error("genre table has shape {got:?}, expected [16, width]")]
    GenreTableShape { got: Vec<usize> },
    #[error("genre table row {row} ({genre}) contains a non-finite value")]
    GenreTableNotFinite { row: usize, genre: Genre },

    // --- generation --------------------------------------------------------------------
    #[error("the checkpoint expects the {feature:?} music feature, which was not supplied{hint}")]
    MissingFeature { feature: MusicFeature, hint: String },
    #[error("music feature {feature:?} has {got} values per frame, the checkpoint expects {want}")]
    FeatureWidth {
        feature: MusicFeature,
        got: usize,
        want: usize,
    },
    #[error("no music frames")]
    NoMusic,
    #[error("the checkpoint carries no genre-embedding table; supply one (16 × {width}, CLIP text features of the genre prompts)")]
    NoGenreTable { width: usize },
    #[error("genre table width {got} does not match the model's text width {want}")]
    GenreWidth { got: usize, want: usize },
    #[error("known motion has {got} frames, expected {want}")]
    KnownFrames { got: usize, want: usize },
    /// A tensor operation of the denoiser (or of training) failed.
    #[error("model: {0}")]
    Candle(#[from] candle_core::Error),
    #[error("generated motion: {0}")]
    Motion(#[from] dancebot_motion::MotionError),

    // --- Wav2CLIP ----------------------------------------------------------------------
    #[error("{path}: not usable Wav2CLIP weights: {msg}")]
    Wav2ClipWeights { path: PathBuf, msg: String },
    #[error("audio has {got} samples; Wav2CLIP needs at least one {frame}-sample frame", frame = crate::wav2clip::FRAME)]
    Wav2ClipTooShort { got: usize },
    /// A tensor operation of the Wav2CLIP encoder failed.
    #[error("wav2clip: {0}")]
    Wav2ClipCandle(#[source] candle_core::Error),

    // --- the generator (crate::generator): one context per step, its cause as `source` --
    #[error("loading checkpoint {path}")]
    LoadCheckpoint {
        path: PathBuf,
        #[source]
        source: Box<GcDanceError>,
    },
    #[error("{table}: genre table for {checkpoint}")]
    GenreTableFor {
        table: PathBuf,
        checkpoint: PathBuf,
        #[source]
        source: Box<GcDanceError>,
    },
    #[error(
        "{checkpoint} carries no genre-embedding table (official .pt checkpoints don't): pass \
             --genre-table FILE (16 × {width} CLIP text features of \"This is a {{genre}} type of \
             music.\", as .npy, .safetensors or .json), or bake one in with \
             `dancebot convert {checkpoint} model.safetensors --genre-table FILE`"
    )]
    NoGenreTableIn { checkpoint: PathBuf, width: usize },
    #[error("{checkpoint}: this model's Wav2CLIP width is {latent} (latent_dim), but Wav2CLIP gives {width}; drop --wav2clip")]
    Wav2ClipWidth {
        checkpoint: PathBuf,
        latent: usize,
        width: usize,
    },
    #[error("loading Wav2CLIP weights {path}")]
    LoadWav2Clip {
        path: PathBuf,
        #[source]
        source: Box<GcDanceError>,
    },
    #[error("{checkpoint} expects Wav2CLIP music features (condition width {cond} = {latent} Wav2CLIP + 193 STFT): \
             pass --wav2clip WAV2CLIP.pt (the official lyrebird-wav2clip weights, or safetensors \
             with the same names), or --zero-wav2clip to feed zeros (degraded output)")]
    Wav2ClipNeeded {
        checkpoint: PathBuf,
        cond: usize,
        latent: usize,
    },
    #[error("Wav2CLIP features of {song}")]
    Wav2ClipFeatures {
        song: String,
        #[source]
        source: Box<GcDanceError>,
    },
    #[error("generating with {checkpoint}")]
    GeneratingWith {
        checkpoint: PathBuf,
        #[source]
        source: Box<GcDanceError>,
    },

    // --- PRNG test weights -------------------------------------------------------------
    #[error("tensor {key}: {what}")]
    PrngCheck { key: String, what: String },

    // --- training ----------------------------------------------------------------------
    /// A training data file or folder is unusable.
    #[error("{path}: {problem}")]
    TrainData { path: PathBuf, problem: String },
    /// A training checkpoint is missing a part or does not fit the model.
    #[error("checkpoint {path}: {problem}")]
    TrainCheckpoint { path: PathBuf, problem: String },
    /// Nash-MTL: the Gram matrix cannot be balanced.
    #[error("Nash-MTL: Gram matrix is not finite or has a non-positive diagonal (a task has a zero gradient)")]
    NashDegenerate,
    /// Nash-MTL: Newton's method found no fixed point.
    #[error("Nash-MTL: no fixed point α·(GGᵀα) = 1 found after {steps} Newton steps (conflicting gradients make the problem unbounded)")]
    NashNoConvergence { steps: usize },
}

/// `Result` with [`GcDanceError`].
pub type Result<T, E = GcDanceError> = std::result::Result<T, E>;
