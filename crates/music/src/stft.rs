//! Short-time Fourier transform exactly as `librosa.stft` (librosa ≥ 0.10 defaults):
//! periodic Hann window of `n_fft`, `center=True` with zero padding of `n_fft / 2` on both
//! sides, `1 + n / hop` frames, no scaling. Computed in f64 (librosa multiplies the f32
//! frames by an f64 window, so its FFT runs in f64 too) and rounded to f32 at the end.
//!
//! Also GCDance's 193-d feature ([`stft_real`]) and two variants for our own models.

use crate::song::{HOP, STFT_DIM};
use realfft::num_complex::Complex;
use realfft::{RealFftPlanner, RealToComplex};
use std::sync::Arc;

/// GCDance's STFT size (spec §2a): 384 → 193 bins.
pub const GC_N_FFT: usize = 384;

/// Periodic ("fftbins=True") Hann window: `0.5 - 0.5 cos(2π n / N)`.
pub fn hann_periodic(n: usize) -> Vec<f64> {
    (0..n)
        .map(|i| 0.5 - 0.5 * (std::f64::consts::TAU * i as f64 / n as f64).cos())
        .collect()
}

/// Number of centred frames for `n` samples: `1 + floor(n / hop)`.
pub fn n_frames(n: usize, hop: usize) -> usize {
    1 + n / hop
}

/// A reusable centred STFT of one size.
pub struct Stft {
    n_fft: usize,
    hop: usize,
    window: Vec<f64>,
    fft: Arc<dyn RealToComplex<f64>>,
    frame: Vec<f64>,
    spec: Vec<Complex<f64>>,
    scratch: Vec<Complex<f64>>,
}

impl Stft {
    /// A periodic-Hann STFT with `n_fft` points and `hop` samples between frames.
    pub fn new(n_fft: usize, hop: usize) -> Self {
        let fft = RealFftPlanner::<f64>::new().plan_fft_forward(n_fft);
        let spec = fft.make_output_vec();
        let scratch = fft.make_scratch_vec();
        Stft {
            n_fft,
            hop,
            window: hann_periodic(n_fft),
            frame: vec![0.0; n_fft],
            spec,
            scratch,
            fft,
        }
    }

    /// Number of bins per frame, `n_fft / 2 + 1`.
    pub fn n_bins(&self) -> usize {
        self.n_fft / 2 + 1
    }

    /// Calls `f(t, spectrum)` for every frame `t` of `y`, in order.
    pub fn for_each_frame(&mut self, y: &[f32], mut f: impl FnMut(usize, &[Complex<f64>])) {
        let half = (self.n_fft / 2) as isize;
        for t in 0..n_frames(y.len(), self.hop) {
            let start = (t * self.hop) as isize - half;
            for (k, v) in self.frame.iter_mut().enumerate() {
                let i = start + k as isize;
                let s = if i >= 0 && (i as usize) < y.len() {
                    y[i as usize] as f64
                } else {
                    0.0
                };
                *v = s * self.window[k];
            }
            self.fft
                .process_with_scratch(&mut self.frame, &mut self.spec, &mut self.scratch)
                .expect("buffer sizes come from the plan");
            f(t, &self.spec);
        }
    }
}

/// Which per-bin value of GCDance's 384-point STFT to keep.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StftKind {
    /// Real part: GCDance's feature (the complex array is cast to float, dropping the
    /// imaginary part).
    Real,
    /// Magnitude `|X|`.
    Magnitude,
    /// `ln(1 + |X|)`: compressed magnitude, non-negative and finite for silence.
    LogMagnitude,
}

/// The 193-d STFT feature of `y` (assumed at 15 360 Hz), row-major `(1 + n/512) × 193`.
pub fn stft_feature(y: &[f32], kind: StftKind) -> Vec<f32> {
    let mut stft = Stft::new(GC_N_FFT, HOP);
    let mut out = Vec::with_capacity(n_frames(y.len(), HOP) * STFT_DIM);
    stft.for_each_frame(y, |_, spec| {
        out.extend(spec.iter().map(|c| {
            // librosa stores complex64, so round each part to f32 first.
            let (re, im) = (c.re as f32, c.im as f32);
            match kind {
                StftKind::Real => re,
                StftKind::Magnitude => re.hypot(im),
                StftKind::LogMagnitude => re.hypot(im).ln_1p(),
            }
        }))
    });
    out
}

/// GCDance's 193-d basic feature: real part of `librosa.stft(y, n_fft=384, hop_length=512)`.
pub fn stft_real(y: &[f32]) -> Vec<f32> {
    stft_feature(y, StftKind::Real)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frame_count_matches_librosa_centering() {
        assert_eq!(n_frames(153_600, 512), 301);
        assert_eq!(n_frames(511, 512), 1);
        assert_eq!(stft_real(&vec![0.0; 1024]).len(), 3 * STFT_DIM);
    }

    #[test]
    fn cosine_on_a_bin_gives_half_window_sum() {
        // x = cos(2π k n / N) at bin k: X[k] = Σ w[n] cos² ≈ N/4 for a Hann window.
        let k = 10.0;
        let y: Vec<f32> = (0..4096)
            .map(|n| (std::f64::consts::TAU * k * n as f64 / 384.0).cos() as f32)
            .collect();
        let feat = stft_feature(&y, StftKind::Magnitude);
        let row = &feat[4 * STFT_DIM..5 * STFT_DIM];
        let (argmax, peak) =
            row.iter()
                .enumerate()
                .fold((0, 0.0f32), |a, (i, &v)| if v > a.1 { (i, v) } else { a });
        assert_eq!(argmax, 10);
        assert!((peak - 96.0).abs() < 1e-3, "peak {peak}");
    }
}
