//! Reproducible pseudo-random weights: the splitmix64 rule of the golden
//! `full_prng_manifest.json` (so the full-size official model can be checked without
//! shipping 350 MB of weights), and a manifest-free variant for benchmarks.

use crate::config::ModelConfig;
use crate::GcDanceError;
use candle_core::{Device, Tensor};
use serde::Deserialize;
use std::collections::HashMap;
use std::path::Path;

/// splitmix64 uniform values: element k (1-based) of a tensor with seed s is
/// offset + scale·(2u − 1), u = top 24 bits of splitmix64(s + k·golden) / 2^24, rounded to f32.
pub fn splitmix_values(seed: u64, n: usize, offset: f64, scale: f64) -> Vec<f32> {
    (1..=n as u64)
        .map(|k| {
            let mut z = seed.wrapping_add(k.wrapping_mul(0x9E37_79B9_7F4A_7C15));
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            z ^= z >> 31;
            let u = (z >> 40) as f64 * (1.0 / (1u64 << 24) as f64);
            (offset + scale * (2.0 * u - 1.0)) as f32
        })
        .collect()
}

/// One manifest entry.
#[derive(Debug, Clone, Deserialize)]
pub struct ManifestTensor {
    pub key: String,
    pub shape: Vec<usize>,
    pub kind: String,
    #[serde(default)]
    pub seed: u64,
    #[serde(default)]
    pub offset: f64,
    #[serde(default)]
    pub scale: f64,
    #[serde(default)]
    pub check_sum_f64: f64,
    #[serde(default)]
    pub check_first: Vec<f64>,
}

#[derive(Debug, Clone, Deserialize)]
struct Manifest {
    tensors: Vec<ManifestTensor>,
}

/// Regenerate every parameter of a manifest, verifying `check_first` (bit-exact) and
/// `check_sum_f64` (rel 1e-9). Buffers (`rotary.freqs`) are skipped: they are computed.
pub fn tensors_from_manifest(
    path: &Path,
    dev: &Device,
) -> Result<HashMap<String, Tensor>, GcDanceError> {
    let text = std::fs::read_to_string(path).map_err(|e| GcDanceError::File {
        path: path.to_path_buf(),
        msg: e.to_string(),
    })?;
    let m: Manifest = serde_json::from_str(&text).map_err(|e| GcDanceError::File {
        path: path.to_path_buf(),
        msg: e.to_string(),
    })?;
    let mut out = HashMap::new();
    for t in m.tensors.iter().filter(|t| t.kind == "param") {
        let n: usize = t.shape.iter().product();
        let v = splitmix_values(t.seed, n, t.offset, t.scale);
        for (i, want) in t.check_first.iter().enumerate() {
            if v[i] != *want as f32 {
                return Err(GcDanceError::PrngCheck {
                    key: t.key.clone(),
                    what: format!("element {i} = {} but manifest says {want}", v[i]),
                });
            }
        }
        let sum: f64 = v.iter().map(|&x| x as f64).sum();
        if (sum - t.check_sum_f64).abs() > 1e-9 * t.check_sum_f64.abs().max(1.0) {
            return Err(GcDanceError::PrngCheck {
                key: t.key.clone(),
                what: format!("sum {sum} but manifest says {}", t.check_sum_f64),
            });
        }
        out.insert(t.key.clone(), Tensor::from_vec(v, t.shape.clone(), dev)?);
    }
    Ok(out)
}

/// Random weights for any config without a manifest (benchmarks, shape tests): every
/// parameter the model asks for is drawn uniformly in ±1/√fan_in, LayerNorm weights 1.
pub fn random_varbuilder(
    cfg: &ModelConfig,
    seed: u64,
    dev: &Device,
) -> candle_core::Result<candle_nn::VarBuilder<'static>> {
    // Build once through a VarMap to learn names and shapes, then refill deterministically.
    let vm = candle_nn::VarMap::new();
    {
        let vb = candle_nn::VarBuilder::from_varmap(&vm, candle_core::DType::F32, dev);
        crate::model::SeqModel::new(cfg, vb)?;
    }
    let mut names: Vec<(String, Tensor)> = vm
        .data()
        .lock()
        .expect("varmap lock")
        .iter()
        .map(|(k, v)| (k.clone(), v.as_tensor().clone()))
        .collect();
    names.sort_by(|a, b| a.0.cmp(&b.0));
    let mut out = HashMap::new();
    for (i, (k, t)) in names.into_iter().enumerate() {
        let shape = t.dims().to_vec();
        let n = t.elem_count();
        let fan_in = *shape.last().unwrap_or(&1) as f64;
        let is_norm_w = k.ends_with("weight") && shape.len() == 1;
        let v = if is_norm_w {
            vec![1f32; n]
        } else if k.contains("null_cond") {
            splitmix_values(seed ^ (i as u64 + 1), n, 0.0, 1.0)
        } else {
            splitmix_values(seed ^ (i as u64 + 1), n, 0.0, 1.0 / fan_in.sqrt())
        };
        out.insert(k, Tensor::from_vec(v, shape, dev)?);
    }
    Ok(candle_nn::VarBuilder::from_tensors(
        out,
        candle_core::DType::F32,
        dev,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn splitmix_matches_first_manifest_tensor() {
        // cond_hand.weight of the golden manifest: seed 1, scale 0.03766217885773547.
        let v = splitmix_values(1, 3, 0.0, 0.037_662_178_857_735_47);
        let want: [f64; 3] = [
            0.005_013_703_834_265_470_5,
            0.018_513_349_816_203_117,
            0.035_477_977_246_046_066,
        ];
        for (a, b) in v.iter().zip(want) {
            assert_eq!(*a, b as f32);
        }
    }
}
