//! Harmonic-percussive separation (`librosa.effects.hpss`, 0.11 defaults) and GCDance's BAS
//! music-beat path: beats of the median-aggregated onset strength of the percussive part
//! (column 52/53 of the AIST++ 438-d feature, spec §2 and §7).
//!
//! HPSS: STFT (2048, hop 512, periodic Hann, centred, zero padding); median filters of 31
//! along time (harmonic) and along frequency (percussive), `mode='reflect'`; Wiener-style
//! soft masks with power 2; inverse STFT with window-sum-square normalisation.

use crate::beat::{beat_track, BeatOptions};
use crate::onset::{onset_strength, Aggregate};
use crate::stft::{hann_periodic, n_frames, Stft};
use realfft::num_complex::Complex;
use realfft::RealFftPlanner;

const N_FFT: usize = 2048;
const KERNEL: usize = 31;

/// scipy.ndimage "reflect" index: (d c b a | a b c d | d c b a).
fn reflect(i: isize, n: usize) -> usize {
    let n = n as isize;
    let mut i = i;
    loop {
        if i < 0 {
            i = -i - 1;
        } else if i >= n {
            i = 2 * n - i - 1;
        } else {
            return i as usize;
        }
    }
}

/// The median of `buf` (the upper one of an even count), reordering it.
pub(crate) fn median_of(buf: &mut [f32]) -> f32 {
    let mid = buf.len() / 2;
    let (_, m, _) = buf.select_nth_unstable_by(mid, |a, b| a.total_cmp(b));
    *m
}

/// The percussive signal of `y` (same length), as `librosa.effects.hpss(y)[1]`.
pub fn hpss_percussive(y: &[f32], hop: usize) -> Vec<f32> {
    let n_bins = N_FFT / 2 + 1;
    let t_n = n_frames(y.len(), hop);
    // Frame-major complex64 spectrogram and its magnitude.
    let mut spec: Vec<Complex<f32>> = Vec::with_capacity(t_n * n_bins);
    let mut stft = Stft::new(N_FFT, hop);
    stft.for_each_frame(y, |_, s| {
        spec.extend(s.iter().map(|c| Complex::new(c.re as f32, c.im as f32)))
    });
    let mag: Vec<f32> = spec.iter().map(|c| c.norm()).collect();
    let half = (KERNEL / 2) as isize;
    let mut buf = vec![0f32; KERNEL];
    let mut out_spec = vec![Complex::new(0f64, 0f64); t_n * n_bins];
    for t in 0..t_n {
        for f in 0..n_bins {
            for (k, b) in buf.iter_mut().enumerate() {
                let tt = reflect(t as isize + k as isize - half, t_n);
                *b = mag[tt * n_bins + f];
            }
            let harm = median_of(&mut buf);
            for (k, b) in buf.iter_mut().enumerate() {
                let ff = reflect(f as isize + k as isize - half, n_bins);
                *b = mag[t * n_bins + ff];
            }
            let perc = median_of(&mut buf);
            let z = harm.max(perc);
            let mask = if z < f32::MIN_POSITIVE {
                0.0
            } else {
                let p = (perc / z).powi(2);
                let h = (harm / z).powi(2);
                p / (p + h)
            };
            // S * mask * phase == D * mask (the phase of D is D / |D|).
            let d = spec[t * n_bins + f];
            out_spec[t * n_bins + f] = Complex::new((d.re * mask) as f64, (d.im * mask) as f64);
        }
    }
    istft(&mut out_spec, n_bins, hop, y.len())
}

/// `librosa.istft(D, hop_length=hop, length=len)` for a frame-major spectrogram.
fn istft(spec: &mut [Complex<f64>], n_bins: usize, hop: usize, length: usize) -> Vec<f32> {
    let n_fft = 2 * (n_bins - 1);
    let window = hann_periodic(n_fft);
    let t_n = spec.len() / n_bins;
    let padded_len = length + 2 * (n_fft / 2);
    let t_used = t_n.min(padded_len.div_ceil(hop));
    let total = n_fft + hop * (t_used.saturating_sub(1));
    let mut out = vec![0f64; total];
    let mut wss = vec![0f64; total];
    let inv = RealFftPlanner::<f64>::new().plan_fft_inverse(n_fft);
    let mut frame = inv.make_output_vec();
    let mut scratch = inv.make_scratch_vec();
    for t in 0..t_used {
        let s = &mut spec[t * n_bins..(t + 1) * n_bins];
        // irfft ignores the imaginary parts of DC and Nyquist.
        s[0].im = 0.0;
        s[n_bins - 1].im = 0.0;
        inv.process_with_scratch(s, &mut frame, &mut scratch)
            .expect("sizes from the plan");
        let off = t * hop;
        for k in 0..n_fft {
            out[off + k] += frame[k] / n_fft as f64 * window[k];
            wss[off + k] += window[k] * window[k];
        }
    }
    let tiny = f32::MIN_POSITIVE as f64;
    for (o, &w) in out.iter_mut().zip(&wss) {
        if w > tiny {
            *o /= w;
        }
    }
    let start = n_fft / 2;
    let mut y: Vec<f32> = out
        .iter()
        .skip(start)
        .take(length)
        .map(|&v| v as f32)
        .collect();
    y.resize(length, 0.0);
    y
}

/// GCDance's BAS music path: onset strength (median over mel bands) of the percussive part.
pub fn percussive_onset_strength(y: &[f32], sr: f64, hop: usize) -> Vec<f32> {
    onset_strength(&hpss_percussive(y, hop), sr, hop, Aggregate::Median)
}

/// Music beats for BAS as GCDance's `get_mb`: beat frames of the percussive onset envelope
/// of `y` (at 15 360 Hz), keeping frames below `max_frames` (the official code uses 119).
pub fn bas_music_beats(y: &[f32], max_frames: usize) -> Vec<usize> {
    let env = percussive_onset_strength(y, crate::MODEL_SR as f64, crate::HOP);
    let (_, beats) = beat_track(
        &env,
        crate::MODEL_SR as f64,
        crate::HOP,
        &BeatOptions::default(),
    );
    beats.into_iter().filter(|&b| b < max_frames).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reflect_matches_scipy() {
        let idx: Vec<usize> = (-3..7).map(|i| reflect(i, 4)).collect();
        assert_eq!(idx, vec![2, 1, 0, 0, 1, 2, 3, 3, 2, 1]);
    }

    #[test]
    fn clicks_are_percussive_and_a_tone_is_not() {
        let sr = 15360.0;
        let n = 30720;
        let tone: Vec<f32> = (0..n)
            .map(|i| (std::f64::consts::TAU * 440.0 * i as f64 / sr).sin() as f32 * 0.5)
            .collect();
        let p = hpss_percussive(&tone, 512);
        let e_in: f32 = tone[4096..n - 4096].iter().map(|v| v * v).sum();
        let e_p: f32 = p[4096..n - 4096].iter().map(|v| v * v).sum();
        assert!(e_p < 0.01 * e_in, "tone leaked {e_p} / {e_in}");
        let mut clicks = vec![0f32; n];
        for c in (2000..n).step_by(5000) {
            clicks[c] = 1.0;
        }
        let p = hpss_percussive(&clicks, 512);
        let e_in: f32 = clicks.iter().map(|v| v * v).sum();
        let e_p: f32 = p.iter().map(|v| v * v).sum();
        assert!(e_p > 0.5 * e_in, "clicks lost {e_p} / {e_in}");
    }
}
