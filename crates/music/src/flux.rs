//! Onset features for the bar-pointer beat tracker: multi-band SuperFlux (Böck & Widmer,
//! "Maximum filter vibrato suppression for onset detection", DAFx 2013).
//!
//! At 15 360 Hz: STFT of 1024 points (67 ms, periodic Hann, centred) every 256 samples
//! (60 frames/s); magnitudes summed into triangular bands spaced [`BANDS_PER_OCTAVE`] per
//! octave from 30 Hz to 7 kHz (bands narrower than an FFT bin merged, as madmom's
//! `unique_filters`); `log10(1 + |X|)`; the previous frame maximum-filtered over 3 bands
//! (a partial that glides by a band between frames is not an onset: vibrato suppression);
//! half-wave rectified difference. The flux is kept per band group — low (≲ 250 Hz: kick and
//! bass), mid and high (snare, hi-hat) — and summed.
//!
//! Optionally the log-band spectrogram is first split harmonic/percussive by median
//! filtering (the crate's HPSS idea, on the 40-odd bands instead of 1025 bins so that it
//! costs little) and the flux taken of the percussive part.

use crate::stft::{hann_periodic, n_frames};
use realfft::RealFftPlanner;

/// Feature hop at 15 360 Hz: 256 samples = 60 frames/s.
pub const FEATURE_HOP: usize = 256;
/// FFT size of the feature STFT.
pub const FEATURE_N_FFT: usize = 1024;
/// Band density of the log-frequency filterbank.
pub const BANDS_PER_OCTAVE: f64 = 6.0;
const F_MIN_HZ: f64 = 30.0;
const F_MAX_HZ: f64 = 7000.0;
/// Upper edge of the "low" band group (kick drum, bass).
const LOW_MAX_HZ: f64 = 250.0;
/// Upper edge of the "mid" group.
const MID_MAX_HZ: f64 = 2000.0;

/// Per-frame onset features at [`OnsetFeatures::fps`] frames per second.
#[derive(Debug, Clone)]
pub struct OnsetFeatures {
    /// Frames per second (60 at 15 360 Hz).
    pub fps: f64,
    /// SuperFlux summed over all bands.
    pub all: Vec<f32>,
    /// SuperFlux of the bands below 250 Hz.
    pub low: Vec<f32>,
    /// Log-band spectrogram, frame-major `frames × n_bands` (for harmonic-change cues).
    pub log_bands: Vec<f32>,
    /// Number of bands per frame.
    pub n_bands: usize,
}

/// Triangular log-spaced filters over FFT bins: `(first bin, weights)` and centre freqs.
fn log_filterbank(sr: f64, n_fft: usize) -> Vec<(usize, Vec<f32>, f64)> {
    let n_bins = n_fft / 2 + 1;
    let bin_hz = sr / n_fft as f64;
    let n_oct = (F_MAX_HZ.min(0.5 * sr) / F_MIN_HZ).log2();
    let n_freqs = (n_oct * BANDS_PER_OCTAVE).floor() as usize + 1;
    // Centre bins, rounded and made unique (madmom: unique_filters=True).
    let mut centres: Vec<usize> = (0..n_freqs)
        .map(|i| (F_MIN_HZ * 2f64.powf(i as f64 / BANDS_PER_OCTAVE) / bin_hz).round() as usize)
        .filter(|&b| b >= 1 && b < n_bins - 1)
        .collect();
    centres.dedup();
    let mut out = Vec::new();
    for w in centres.windows(3) {
        let (lo, c, hi) = (w[0], w[1], w[2]);
        let mut weights = Vec::with_capacity(hi - lo + 1);
        for b in lo..=hi {
            let v = if b <= c {
                if c == lo {
                    1.0
                } else {
                    (b - lo) as f32 / (c - lo) as f32
                }
            } else {
                (hi - b) as f32 / (hi - c) as f32
            };
            weights.push(v);
        }
        // Peak-normalised triangles (madmom's default `norm_filters` is area-normalised;
        // with log compression afterwards either works, and peak-normalised keeps wide
        // high bands from dominating the low ones).
        out.push((lo, weights, c as f64 * bin_hz));
    }
    out
}

/// Which axis of a frame-major (frames × bands) matrix a median filter runs along.
#[derive(Clone, Copy)]
enum Axis {
    Time,
    Frequency,
}

/// Running median of width `k` along `axis`, the window cut short at the edges.
fn median_filter(x: &[f32], n_frames: usize, n_bands: usize, k: usize, axis: Axis) -> Vec<f32> {
    let half = k / 2;
    let mut out = vec![0f32; x.len()];
    let mut buf = Vec::with_capacity(k);
    let (len, at): (usize, fn(usize, usize, usize) -> usize) = match axis {
        Axis::Time => (n_frames, |t, b, n_bands| t * n_bands + b),
        Axis::Frequency => (n_bands, |b, t, n_bands| t * n_bands + b),
    };
    let other = if matches!(axis, Axis::Time) {
        n_bands
    } else {
        n_frames
    };
    for o in 0..other {
        for i in 0..len {
            buf.clear();
            let lo = i.saturating_sub(half);
            let hi = (i + half + 1).min(len);
            buf.extend((lo..hi).map(|u| x[at(u, o, n_bands)]));
            out[at(i, o, n_bands)] = crate::hpss::median_of(&mut buf);
        }
    }
    out
}

/// Onset features of mono `y` at `sr` (15 360 Hz in the pipeline). `percussive`: take the
/// flux of the percussive part of the log-band spectrogram.
pub fn onset_features(y: &[f32], sr: f64, percussive: bool) -> OnsetFeatures {
    let fb = log_filterbank(sr, FEATURE_N_FFT);
    let n_bands = fb.len();
    let t_n = n_frames(y.len(), FEATURE_HOP);
    // A centred, zero-padded STFT in f32 (this feature needs no librosa parity).
    let fft = RealFftPlanner::<f32>::new().plan_fft_forward(FEATURE_N_FFT);
    let window: Vec<f32> = hann_periodic(FEATURE_N_FFT)
        .into_iter()
        .map(|w| w as f32)
        .collect();
    let mut frame = fft.make_input_vec();
    let mut out = fft.make_output_vec();
    let mut scratch = fft.make_scratch_vec();
    let mut spec = vec![0f32; t_n * n_bands];
    let mut mag = vec![0f32; out.len()];
    let half = (FEATURE_N_FFT / 2) as isize;
    for t in 0..t_n {
        let start = (t * FEATURE_HOP) as isize - half;
        if start >= 0 && start as usize + FEATURE_N_FFT <= y.len() {
            let seg = &y[start as usize..start as usize + FEATURE_N_FFT];
            for ((f, &v), &w) in frame.iter_mut().zip(seg).zip(&window) {
                *f = v * w;
            }
        } else {
            for (k, f) in frame.iter_mut().enumerate() {
                let i = start + k as isize;
                *f = if i >= 0 && (i as usize) < y.len() {
                    y[i as usize] * window[k]
                } else {
                    0.0
                };
            }
        }
        fft.process_with_scratch(&mut frame, &mut out, &mut scratch)
            .expect("buffer sizes come from the plan");
        for (m, c) in mag.iter_mut().zip(&out) {
            *m = (c.re * c.re + c.im * c.im).sqrt();
        }
        let row = &mut spec[t * n_bands..(t + 1) * n_bands];
        for (r, (first, w, _)) in row.iter_mut().zip(&fb) {
            let e: f32 = w.iter().zip(&mag[*first..]).map(|(a, b)| a * b).sum();
            *r = (1.0 + e).log10();
        }
    }
    let src = if percussive {
        let h = median_filter(&spec, t_n, n_bands, 15, Axis::Time);
        let p = median_filter(&spec, t_n, n_bands, 7, Axis::Frequency);
        spec.iter()
            .zip(h.iter().zip(&p))
            .map(|(&s, (&h, &p))| {
                let (h2, p2) = (h * h, p * p);
                if h2 + p2 > 0.0 {
                    s * p2 / (h2 + p2)
                } else {
                    0.0
                }
            })
            .collect()
    } else {
        Vec::new()
    };
    let src = if percussive { &src } else { &spec };
    let low_n = fb.iter().filter(|b| b.2 <= LOW_MAX_HZ).count();
    let _mid_n = fb.iter().filter(|b| b.2 <= MID_MAX_HZ).count();
    let mut all = vec![0f32; t_n];
    let mut low = vec![0f32; t_n];
    let mut prev_max = vec![0f32; n_bands];
    for t in 1..t_n {
        let prev = &src[(t - 1) * n_bands..t * n_bands];
        for b in 0..n_bands {
            let lo = b.saturating_sub(1);
            let hi = (b + 2).min(n_bands);
            prev_max[b] = prev[lo..hi].iter().cloned().fold(f32::MIN, f32::max);
        }
        let cur = &src[t * n_bands..(t + 1) * n_bands];
        let mut s_all = 0f32;
        let mut s_low = 0f32;
        for b in 0..n_bands {
            let d = (cur[b] - prev_max[b]).max(0.0);
            s_all += d;
            if b < low_n {
                s_low += d;
            }
        }
        all[t] = s_all;
        low[t] = s_low;
    }
    OnsetFeatures {
        fps: sr / FEATURE_HOP as f64,
        all,
        low,
        log_bands: spec,
        n_bands,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn filterbank_is_log_spaced_and_covers_30hz_to_7khz() {
        let fb = log_filterbank(15360.0, FEATURE_N_FFT);
        assert!(fb.len() > 30, "{} bands", fb.len());
        assert!(fb.windows(2).all(|w| w[1].2 > w[0].2));
        assert!(fb[0].2 < 60.0 && fb.last().unwrap().2 > 5000.0);
    }

    #[test]
    fn a_click_is_an_onset_and_a_vibrato_tone_is_not() {
        let sr = 15360.0;
        let n = 3 * 15360;
        // 1 kHz tone with ±3 % vibrato at 6 Hz: its partial moves across bands.
        let mut phase = 0f64;
        let mut y: Vec<f32> = (0..n)
            .map(|i| {
                let t = i as f64 / sr;
                let f = 1000.0 * (1.0 + 0.03 * (std::f64::consts::TAU * 6.0 * t).sin());
                phase += std::f64::consts::TAU * f / sr;
                0.3 * phase.sin() as f32
            })
            .collect();
        let feat = onset_features(&y, sr, false);
        let vib: f32 = feat.all[20..160].iter().cloned().fold(0.0, f32::max);
        // Add a click at 2 s.
        for v in y[2 * 15360..2 * 15360 + 30].iter_mut() {
            *v += 0.8;
        }
        let feat = onset_features(&y, sr, false);
        let click = feat.all[118..124].iter().cloned().fold(0.0, f32::max);
        assert!(click > 5.0 * vib, "click {click} vs vibrato {vib}");
    }
}
