//! Model configuration, read from checkpoint metadata (safetensors `__metadata__["config"]`,
//! the same JSON keys as the official `SeqModel` constructor) so the official model, the
//! small golden config and our own variants load through one code path.

use crate::GcDanceError;
use serde::{Deserialize, Serialize};

/// Body branch width: 4 contacts + 3 root + 22 joints × 6D (spec §1).
pub const BODY_FEATS: usize = 139;
/// Hand branch width: 30 joints × 6D.
pub const HAND_FEATS: usize = 180;
/// Full motion frame width.
pub const NFEATS: usize = BODY_FEATS + HAND_FEATS;
/// Width of the STFT ("basic") music feature.
pub const STFT_WIDTH: usize = 193;
/// Width of `cond_hand`'s projection of the music condition.
pub const COND_HAND_WIDTH: usize = 32;

/// A music feature a checkpoint can expect, in the order they are concatenated per frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MusicFeature {
    /// Wav2CLIP ResNet-18 embedding (width = `latent_dim`, 512 officially), §2b.
    Wav2clip,
    /// Real part of the librosa STFT, 193 bins, §2a.
    Stft,
}

/// Hyper-parameters of `SeqModel` (spec §4).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ModelConfig {
    #[serde(default = "default_seq_len")]
    pub seq_len: usize,
    pub latent_dim: usize,
    pub ff_size: usize,
    pub num_layers: usize,
    pub num_heads: usize,
    /// Dropout used in training (inactive at inference).
    #[serde(default)]
    pub dropout: f64,
    /// Music condition width; must be `latent_dim + 193` (Wav2CLIP width tied to the latent
    /// width, as in the official code).
    pub cond_feature_dim: usize,
    /// Features the condition is made of, in order. Official: Wav2CLIP then STFT.
    #[serde(default = "default_features")]
    pub features: Vec<MusicFeature>,
}

fn default_seq_len() -> usize {
    120
}

fn default_features() -> Vec<MusicFeature> {
    vec![MusicFeature::Wav2clip, MusicFeature::Stft]
}

impl ModelConfig {
    /// The official GCDance configuration (87,636,863 parameters).
    pub fn official() -> Self {
        ModelConfig {
            seq_len: 120,
            latent_dim: 512,
            ff_size: 1024,
            num_layers: 8,
            num_heads: 8,
            dropout: 0.1,
            cond_feature_dim: 705,
            features: default_features(),
        }
    }

    /// Parse the metadata JSON (unknown keys such as `nfeats` or `activation` are ignored).
    pub fn from_json(s: &str) -> Result<Self, GcDanceError> {
        let c: ModelConfig =
            serde_json::from_str(s).map_err(|e| GcDanceError::ConfigJson { msg: e.to_string() })?;
        c.validate()?;
        Ok(c)
    }

    /// Check the invariants the forward pass relies on.
    pub fn validate(&self) -> Result<(), GcDanceError> {
        for (v, name) in [
            (self.latent_dim, "latent_dim"),
            (self.ff_size, "ff_size"),
            (self.num_layers, "num_layers"),
            (self.num_heads, "num_heads"),
            (self.seq_len, "seq_len"),
        ] {
            if v == 0 {
                return Err(GcDanceError::ConfigZero { field: name });
            }
        }
        if !self.latent_dim.is_multiple_of(self.num_heads) {
            return Err(GcDanceError::ConfigHeads {
                latent: self.latent_dim,
                heads: self.num_heads,
            });
        }
        if !self.latent_dim.is_multiple_of(2) {
            return Err(GcDanceError::ConfigOddLatent {
                latent: self.latent_dim,
            });
        }
        if self.cond_feature_dim != self.latent_dim + STFT_WIDTH {
            return Err(GcDanceError::ConfigCondDim {
                got: self.cond_feature_dim,
                want: self.latent_dim + STFT_WIDTH,
            });
        }
        if self.features != default_features() {
            return Err(GcDanceError::ConfigFeatures {
                got: self.features.clone(),
            });
        }
        Ok(())
    }

    /// Width of the text (CLIP) vector: tied to the latent width in the official code.
    pub fn text_dim(&self) -> usize {
        self.latent_dim
    }

    /// Memory length of the cross-attention: music frames + 1 text + 2 time tokens.
    pub fn memory_len(&self) -> usize {
        self.seq_len + 3
    }

    /// The config as the metadata JSON we write into checkpoints.
    pub fn to_json(&self) -> String {
        serde_json::to_string(self).expect("config serialises")
    }

    /// Parameter count implied by the config (excludes the rotary buffers).
    pub fn parameter_count(&self) -> usize {
        let d = self.latent_dim;
        let f = self.ff_size;
        let lin = |i: usize, o: usize| i * o + o;
        let layer =
            2 * (lin(d, 3 * d) + lin(d, d)) + lin(d, f) + lin(f, d) + 3 * 2 * d + 3 * lin(d, 2 * d);
        let common = |in_feats: usize| {
            lin(d, d) * 2 // text_mlp
                + lin(d, 4 * d) + lin(4 * d, d) + lin(4 * d, 2 * d) // time
                + self.seq_len * d + d // null embeddings
                + 2 * d // norm_cond
                + lin(in_feats, d)
                + 2 * d + lin(d, d) * 2 // non_attn_cond_projection
                + self.num_layers * layer
                + lin(d, in_feats) // final_layer
        };
        let body = common(BODY_FEATS) + lin(d, d) * 2 + lin(STFT_WIDTH, d);
        let hand = common(HAND_FEATS) + lin(BODY_FEATS + COND_HAND_WIDTH, d) + lin(d, d);
        body + hand + lin(self.cond_feature_dim, COND_HAND_WIDTH)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn official_parameter_count_matches_spec() {
        assert_eq!(ModelConfig::official().parameter_count(), 87_636_863);
        ModelConfig::official().validate().unwrap();
    }

    #[test]
    fn small_golden_metadata_parses() {
        let json = r#"{"nfeats": 319, "seq_len": 120, "latent_dim": 64, "ff_size": 128, "num_layers": 2, "num_heads": 4, "dropout": 0.0, "cond_feature_dim": 257, "activation": "gelu"}"#;
        let c = ModelConfig::from_json(json).unwrap();
        assert_eq!((c.latent_dim, c.num_layers, c.num_heads), (64, 2, 4));
        assert_eq!(c.parameter_count(), 567_487);
        let bad = json.replace("257", "705");
        assert!(matches!(
            ModelConfig::from_json(&bad),
            Err(GcDanceError::ConfigCondDim { .. })
        ));
        let bad = json.replace("\"num_heads\": 4", "\"num_heads\": 5");
        assert!(matches!(
            ModelConfig::from_json(&bad),
            Err(GcDanceError::ConfigHeads { .. })
        ));
    }
}
