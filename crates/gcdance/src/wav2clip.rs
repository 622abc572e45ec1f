//! Wav2CLIP audio encoder (spec §2b; `descriptinc/lyrebird-wav2clip` `ResNetExtractor` as
//! `wav2clip.get_model(frame_length=512, hop_length=512)` builds it): 512-d embeddings, one
//! per 512-sample frame of 15 360 Hz audio, that form dims 0..512 of GCDance's music
//! condition.
//!
//! Per file: `librosa.util.frame(y, 512, 512)` (no padding, T_w = ⌊(N − 512)/512⌋ + 1) →
//! per frame torchaudio `Spectrogram(n_fft 512, hop 353, power 2)` (periodic Hann, centred,
//! reflect padding: 257 bins × 2 columns) → log(x + 1e-7) → ONE mean and unbiased std over
//! all frames of the file (batch-wide, as the official code normalises the whole batch) →
//! ResNet-18 trunk (BatchNorm in eval mode with running statistics) → global average pool →
//! `transform` MLP 512→512→512 (ReLU; its dropout is inactive at eval).
//!
//! Weights are user-supplied: the official `Wav2CLIP.pt` (`audio_encoder.*`,
//! `audio_transform.*`), a `ResNetExtractor` state_dict (`encoder.*`, `transform.*`), as
//! `.pt` (candle's pickle reader) or `.safetensors` with the same names.

use crate::GcDanceError;
use candle_core::{DType, Device, Module, Tensor};
use candle_nn::{Conv2d, Conv2dConfig, Linear, VarBuilder};
use realfft::RealFftPlanner;
use std::collections::HashMap;
use std::path::Path;

/// Samples per Wav2CLIP frame and hop between frames (GCDance: 512 / 512 at 15 360 Hz).
pub const FRAME: usize = 512;
/// torchaudio Spectrogram settings of the encoder.
pub const N_FFT: usize = 512;
pub const SPEC_HOP: usize = 353;
/// Frequency bins (n_fft/2 + 1) and STFT columns per 512-sample frame (1 + 512/353).
pub const BINS: usize = N_FFT / 2 + 1;
pub const COLS: usize = 1 + FRAME / SPEC_HOP;
/// Embedding width.
pub const WIDTH: usize = 512;
/// Frames per trunk batch (memory bound only; BatchNorm in eval mode is per sample, so
/// the result does not depend on it).
const CHUNK: usize = 128;

/// Number of Wav2CLIP frames of `n` samples (`librosa.util.frame`, no padding).
pub fn n_frames(n: usize) -> usize {
    if n < FRAME {
        0
    } else {
        (n - FRAME) / FRAME + 1
    }
}

/// Power spectrogram of one 512-sample frame, (257, 2) row-major: torchaudio
/// `Spectrogram(n_fft=512, hop_length=353)` = |torch.stft(center=True, reflect pad,
/// periodic Hann)|², computed in f64.
#[derive(Clone)]
pub struct Spectrogram {
    window: Vec<f64>,
    fft: std::sync::Arc<dyn realfft::RealToComplex<f64>>,
}

impl std::fmt::Debug for Spectrogram {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Spectrogram").finish_non_exhaustive()
    }
}

impl Spectrogram {
    /// `window` = the checkpoint's `spectrogram.window` buffer if it has one, else the
    /// periodic Hann window torchaudio builds.
    pub fn new(window: Option<Vec<f32>>) -> Self {
        let window = match window {
            Some(w) => w.into_iter().map(f64::from).collect(),
            None => (0..N_FFT)
                .map(|n| 0.5 - 0.5 * (2.0 * std::f64::consts::PI * n as f64 / N_FFT as f64).cos())
                .collect(),
        };
        Spectrogram {
            window,
            fft: RealFftPlanner::<f64>::new().plan_fft_forward(N_FFT),
        }
    }

    /// One frame → 257 × 2 powers, `out[bin * 2 + col]`.
    pub fn frame(&self, x: &[f32], out: &mut [f32]) {
        debug_assert_eq!(x.len(), FRAME);
        let pad = N_FFT / 2;
        // Reflect padding (edge sample not repeated), as torch.stft(center=True).
        let padded = |i: usize| -> f64 {
            let j = i as isize - pad as isize;
            let n = FRAME as isize;
            let k = if j < 0 {
                -j
            } else if j >= n {
                2 * (n - 1) - j
            } else {
                j
            };
            x[k as usize] as f64
        };
        let mut buf = self.fft.make_input_vec();
        let mut spec = self.fft.make_output_vec();
        for col in 0..COLS {
            for (n, b) in buf.iter_mut().enumerate() {
                *b = padded(col * SPEC_HOP + n) * self.window[n];
            }
            self.fft
                .process(&mut buf, &mut spec)
                .expect("fft sizes are fixed");
            for (bin, c) in spec.iter().enumerate() {
                out[bin * COLS + col] = (c.re * c.re + c.im * c.im) as f32;
            }
        }
    }
}

/// Log power spectrograms of every frame, z-normalised with one mean and unbiased std over
/// the whole file: (T_w, 1, 257, 2) plus (mean, std) of the log values.
pub fn log_normalized(
    spec: &Spectrogram,
    samples: &[f32],
) -> Result<(Vec<f32>, f64, f64), GcDanceError> {
    let t = n_frames(samples.len());
    if t == 0 {
        return Err(GcDanceError::Wav2ClipTooShort { got: samples.len() });
    }
    let per = BINS * COLS;
    let mut logs = vec![0f32; t * per];
    for (i, out) in logs.chunks_mut(per).enumerate() {
        spec.frame(&samples[i * FRAME..(i + 1) * FRAME], out);
        // log in f32, as torch.log(x + 1e-7) on the f32 spectrogram.
        out.iter_mut().for_each(|v| *v = (*v + 1e-7).ln());
    }
    let n = logs.len() as f64;
    let mean = logs.iter().map(|&v| v as f64).sum::<f64>() / n;
    let var = logs.iter().map(|&v| (v as f64 - mean).powi(2)).sum::<f64>() / (n - 1.0).max(1.0);
    let (m, s) = (mean as f32, var.sqrt() as f32);
    let denom = s + 1e-9;
    logs.iter_mut().for_each(|v| *v = (*v - m) / denom);
    Ok((logs, mean, var.sqrt()))
}

/// BatchNorm2d in eval mode, folded into a per-channel affine map.
#[derive(Debug, Clone)]
struct Bn {
    scale: Tensor,
    shift: Tensor,
}

impl Bn {
    fn new(c: usize, vb: VarBuilder) -> candle_core::Result<Self> {
        let w = vb.get(c, "weight")?.to_vec1::<f32>()?;
        let b = vb.get(c, "bias")?.to_vec1::<f32>()?;
        let mean = vb.get(c, "running_mean")?.to_vec1::<f32>()?;
        let var = vb.get(c, "running_var")?.to_vec1::<f32>()?;
        // torch's CPU inference kernel: alpha = w / sqrt(var + eps), beta = b − mean·alpha.
        let alpha: Vec<f32> = (0..c).map(|i| w[i] / (var[i] + 1e-5).sqrt()).collect();
        let beta: Vec<f32> = (0..c).map(|i| b[i] - mean[i] * alpha[i]).collect();
        let dev = vb.device();
        Ok(Bn {
            scale: Tensor::from_vec(alpha, (1, c, 1, 1), dev)?,
            shift: Tensor::from_vec(beta, (1, c, 1, 1), dev)?,
        })
    }

    fn forward(&self, x: &Tensor) -> candle_core::Result<Tensor> {
        x.broadcast_mul(&self.scale)?.broadcast_add(&self.shift)
    }
}

fn conv(
    i: usize,
    o: usize,
    k: usize,
    stride: usize,
    padding: usize,
    vb: VarBuilder,
) -> candle_core::Result<Conv2d> {
    candle_nn::conv2d_no_bias(
        i,
        o,
        k,
        Conv2dConfig {
            padding,
            stride,
            ..Default::default()
        },
        vb,
    )
}

/// torchvision-style BasicBlock.
#[derive(Debug, Clone)]
struct Block {
    conv1: Conv2d,
    bn1: Bn,
    conv2: Conv2d,
    bn2: Bn,
    down: Option<(Conv2d, Bn)>,
}

impl Block {
    fn new(i: usize, o: usize, stride: usize, vb: VarBuilder) -> candle_core::Result<Self> {
        let down = if stride != 1 || i != o {
            Some((
                conv(i, o, 1, stride, 0, vb.pp("downsample").pp("0"))?,
                Bn::new(o, vb.pp("downsample").pp("1"))?,
            ))
        } else {
            None
        };
        Ok(Block {
            conv1: conv(i, o, 3, stride, 1, vb.pp("conv1"))?,
            bn1: Bn::new(o, vb.pp("bn1"))?,
            conv2: conv(o, o, 3, 1, 1, vb.pp("conv2"))?,
            bn2: Bn::new(o, vb.pp("bn2"))?,
            down,
        })
    }

    fn forward(&self, x: &Tensor) -> candle_core::Result<Tensor> {
        let y = self.bn1.forward(&self.conv1.forward(x)?)?.relu()?;
        let y = self.bn2.forward(&self.conv2.forward(&y)?)?;
        let id = match &self.down {
            Some((c, b)) => b.forward(&c.forward(x)?)?,
            None => x.clone(),
        };
        (y + id)?.relu()
    }
}

/// The Wav2CLIP audio encoder with its transform MLP.
#[derive(Debug, Clone)]
pub struct Wav2Clip {
    spec: Spectrogram,
    conv1: Conv2d,
    bn1: Bn,
    blocks: Vec<Block>,
    transform: (Linear, Linear),
    device: Device,
}

/// Map the accepted weight names onto `encoder.*` / `transform.*`.
fn canonical(name: &str) -> Option<String> {
    let n = name.strip_prefix("module.").unwrap_or(name);
    for (from, to) in [
        ("audio_encoder.", "encoder."),
        ("audio_transform.", "transform."),
        ("encoder.", "encoder."),
        ("transform.", "transform."),
    ] {
        if let Some(rest) = n.strip_prefix(from) {
            return Some(format!("{to}{rest}"));
        }
    }
    None
}

impl Wav2Clip {
    /// Load user-supplied weights (`.pt` / `.pth` or `.safetensors`) onto the CPU.
    pub fn load(path: &Path) -> Result<Self, GcDanceError> {
        Self::load_on(path, &Device::Cpu)
    }

    pub fn load_on(path: &Path, dev: &Device) -> Result<Self, GcDanceError> {
        let (tensors, _) =
            crate::checkpoint::read_tensors(path).map_err(|e| GcDanceError::File {
                path: path.to_path_buf(),
                msg: e.to_string(),
            })?;
        Self::from_tensors(path, tensors, dev)
    }

    /// Build from named tensors (names as in [`crate::wav2clip`]'s module doc).
    pub fn from_tensors(
        path: &Path,
        tensors: HashMap<String, Tensor>,
        dev: &Device,
    ) -> Result<Self, GcDanceError> {
        let werr = |msg: String| GcDanceError::Wav2ClipWeights {
            path: path.to_path_buf(),
            msg,
        };
        let mut map = HashMap::new();
        for (k, t) in tensors {
            if let Some(c) = canonical(&k) {
                if c.ends_with("num_batches_tracked") {
                    continue;
                }
                let t = t
                    .to_dtype(DType::F32)
                    .and_then(|t| t.to_device(dev))
                    .map_err(|e| werr(format!("{k}: {e}")))?;
                map.insert(c, t);
            }
        }
        if !map.contains_key("encoder.conv1.weight") {
            return Err(werr(
                "no audio_encoder.conv1.weight (expected the official Wav2CLIP.pt state_dict: audio_encoder.*, audio_transform.*)".into(),
            ));
        }
        if !map.contains_key("transform.sequential.0.weight") {
            return Err(werr(
                "no audio_transform.sequential.0.weight: the transform MLP that get_model(pretrained=True) uses is missing".into(),
            ));
        }
        let window = match map.remove("encoder.spectrogram.window") {
            Some(w) => {
                if w.dims() != [N_FFT] {
                    return Err(werr(format!(
                        "spectrogram.window has shape {:?}, expected [{N_FFT}]",
                        w.dims()
                    )));
                }
                Some(w.to_vec1::<f32>().map_err(|e| werr(e.to_string()))?)
            }
            None => None,
        };
        let vb = VarBuilder::from_tensors(map, DType::F32, dev);
        let build = || -> candle_core::Result<Wav2Clip> {
            let e = vb.pp("encoder");
            let mut blocks = Vec::new();
            let mut inp = 64;
            for (li, width) in [64usize, 128, 256, 512].into_iter().enumerate() {
                let layer = e.pp(format!("layer{}", li + 1));
                let stride = if li == 0 { 1 } else { 2 };
                blocks.push(Block::new(inp, width, stride, layer.pp("0"))?);
                blocks.push(Block::new(width, width, 1, layer.pp("1"))?);
                inp = width;
            }
            let t = vb.pp("transform").pp("sequential");
            Ok(Wav2Clip {
                spec: Spectrogram::new(window.clone()),
                conv1: conv(1, 64, 7, 2, 3, e.pp("conv1"))?,
                bn1: Bn::new(64, e.pp("bn1"))?,
                blocks,
                transform: (
                    candle_nn::linear(WIDTH, WIDTH, t.pp("0"))?,
                    candle_nn::linear(WIDTH, WIDTH, t.pp("3"))?,
                ),
                device: dev.clone(),
            })
        };
        build().map_err(|e| werr(e.to_string()))
    }

    pub fn spectrogram(&self) -> &Spectrogram {
        &self.spec
    }

    /// conv1 → bn1 → ReLU → 3×3/2 max-pool of normalised spectrograms (N, 1, 257, 2).
    pub fn stem(&self, z: &Tensor) -> candle_core::Result<Tensor> {
        let x = self.bn1.forward(&self.conv1.forward(z)?)?.relu()?;
        // max-pool padding 1: after the ReLU every value is ≥ 0 and each window holds a
        // real value, so zero padding gives torch's −∞-padded result.
        x.pad_with_zeros(2, 1, 1)?
            .pad_with_zeros(3, 1, 1)?
            .max_pool2d_with_stride(3, 2)
    }

    /// ResNet trunk + global average pool: (N, 1, 257, 2) → (N, 512).
    pub fn trunk(&self, z: &Tensor) -> candle_core::Result<Tensor> {
        let mut x = self.stem(z)?;
        for b in &self.blocks {
            x = b.forward(&x)?;
        }
        x.flatten_from(2)?.mean(2)
    }

    /// transform MLP: Linear → ReLU → (Dropout, inactive) → Linear.
    pub fn transform(&self, x: &Tensor) -> candle_core::Result<Tensor> {
        self.transform
            .1
            .forward(&self.transform.0.forward(x)?.relu()?)
    }

    /// Trunk features before the transform, (T_w, 512).
    pub fn embed_trunk(&self, samples: &[f32]) -> Result<Tensor, GcDanceError> {
        let (z, _, _) = log_normalized(&self.spec, samples)?;
        let t = n_frames(samples.len());
        let per = BINS * COLS;
        let run = || -> candle_core::Result<Tensor> {
            let mut parts = Vec::new();
            for start in (0..t).step_by(CHUNK) {
                let n = CHUNK.min(t - start);
                let x = Tensor::from_slice(
                    &z[start * per..(start + n) * per],
                    (n, 1, BINS, COLS),
                    &self.device,
                )?;
                parts.push(self.trunk(&x)?);
            }
            Tensor::cat(&parts, 0)
        };
        run().map_err(GcDanceError::Wav2ClipCandle)
    }

    /// Embeddings of 15 360 Hz audio: (T_w, 512) = `embed_audio(y, model)[0].T`.
    pub fn embed_tensor(&self, samples: &[f32]) -> Result<Tensor, GcDanceError> {
        self.transform(&self.embed_trunk(samples)?)
            .map_err(GcDanceError::Wav2ClipCandle)
    }

    /// Embeddings row-major, T_w × 512 (what [`crate::generate::MusicFeatures`] takes).
    pub fn embed(&self, samples: &[f32]) -> Result<Vec<f32>, GcDanceError> {
        self.embed_tensor(samples)?
            .flatten_all()
            .and_then(|t| t.to_vec1())
            .map_err(GcDanceError::Wav2ClipCandle)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frame_count_is_librosa_frame() {
        assert_eq!(n_frames(511), 0);
        assert_eq!(n_frames(512), 1);
        assert_eq!(n_frames(1023), 1);
        assert_eq!(n_frames(1024), 2);
        assert_eq!(n_frames(60 * 512 + 300), 60);
    }

    #[test]
    fn spectrogram_of_a_bin_centred_tone_peaks_there() {
        let s = Spectrogram::new(None);
        let x: Vec<f32> = (0..FRAME)
            .map(|n| (2.0 * std::f64::consts::PI * 32.0 * n as f64 / N_FFT as f64).cos() as f32)
            .collect();
        let mut out = vec![0f32; BINS * COLS];
        s.frame(&x, &mut out);
        for col in 0..COLS {
            let best = (0..BINS)
                .max_by(|&a, &b| out[a * COLS + col].total_cmp(&out[b * COLS + col]))
                .unwrap();
            assert_eq!(best, 32, "column {col}");
        }
    }

    #[test]
    fn too_short_audio_is_an_error() {
        let s = Spectrogram::new(None);
        assert!(matches!(
            log_normalized(&s, &[0.0; 100]),
            Err(GcDanceError::Wav2ClipTooShort { got: 100 })
        ));
    }

    #[test]
    fn weights_without_the_encoder_are_rejected() {
        let e = Wav2Clip::from_tensors(Path::new("x.pt"), HashMap::new(), &Device::Cpu)
            .unwrap_err()
            .to_string();
        assert!(e.contains("x.pt") && e.contains("audio_encoder"), "{e}");
    }
}
