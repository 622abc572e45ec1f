//! librosa-compatible onset strength (`librosa.onset.onset_strength`, 0.11 defaults) and the
//! loudness envelope.
//!
//! Onset strength: power mel spectrogram (n_fft 2048, periodic Hann, centred, zero padding,
//! 128 Slaney mels up to sr/2, Slaney area normalisation), `power_to_db` (ref 1, amin
//! 1e-10, top_db 80 below the global maximum), first difference with lag 1 (no max
//! filter), half-wave rectification, aggregated over bands (mean, or median for the BAS
//! path), shifted right by `lag + n_fft / (2 hop)` frames and cut to the frame count.

use crate::stft::{n_frames, Stft};

/// FFT size of the mel spectrogram.
pub const ONSET_N_FFT: usize = 2048;
/// Number of mel bands.
pub const N_MELS: usize = 128;

/// How band-wise onset values are combined into one envelope.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Aggregate {
    /// `np.mean` (librosa's `onset_strength` default).
    Mean,
    /// `np.median` (what `beat_track(y=...)` and GCDance's BAS feature use).
    Median,
}

/// A Slaney-style mel filterbank stored sparsely: per band, the first FFT bin and weights.
#[derive(Debug, Clone)]
pub struct MelFilterbank {
    bands: Vec<(usize, Vec<f32>)>,
}

fn hz_to_mel(f: f64) -> f64 {
    let f_sp = 200.0 / 3.0;
    let min_log_hz = 1000.0;
    let min_log_mel = min_log_hz / f_sp;
    let logstep = 6.4f64.ln() / 27.0;
    if f >= min_log_hz {
        min_log_mel + (f / min_log_hz).ln() / logstep
    } else {
        f / f_sp
    }
}

fn mel_to_hz(m: f64) -> f64 {
    let f_sp = 200.0 / 3.0;
    let min_log_hz = 1000.0;
    let min_log_mel = min_log_hz / f_sp;
    let logstep = 6.4f64.ln() / 27.0;
    if m >= min_log_mel {
        min_log_hz * (logstep * (m - min_log_mel)).exp()
    } else {
        f_sp * m
    }
}

/// `np.linspace(a, b, n)` (endpoint included, last value exactly `b`).
fn linspace(a: f64, b: f64, n: usize) -> Vec<f64> {
    let step = (b - a) / (n - 1) as f64;
    (0..n)
        .map(|i| if i == n - 1 { b } else { a + i as f64 * step })
        .collect()
}

impl MelFilterbank {
    /// `librosa.filters.mel(sr=sr, n_fft=n_fft, n_mels=n_mels, fmin=0, fmax=fmax)`
    /// (htk=False, norm='slaney', float32 weights).
    pub fn new(sr: f64, n_fft: usize, n_mels: usize, fmax: f64) -> Self {
        let n_bins = n_fft / 2 + 1;
        let fftfreqs: Vec<f64> = (0..n_bins).map(|k| k as f64 * sr / n_fft as f64).collect();
        let mel_f: Vec<f64> = linspace(hz_to_mel(0.0), hz_to_mel(fmax), n_mels + 2)
            .into_iter()
            .map(mel_to_hz)
            .collect();
        let bands = (0..n_mels)
            .map(|i| {
                let fd0 = mel_f[i + 1] - mel_f[i];
                let fd1 = mel_f[i + 2] - mel_f[i + 1];
                let enorm = 2.0 / (mel_f[i + 2] - mel_f[i]);
                let w: Vec<f32> = fftfreqs
                    .iter()
                    .map(|&f| {
                        let lower = -(mel_f[i] - f) / fd0;
                        let upper = (mel_f[i + 2] - f) / fd1;
                        let w32 = 0f64.max(lower.min(upper)) as f32;
                        (w32 as f64 * enorm) as f32
                    })
                    .collect();
                let first = w.iter().position(|&v| v != 0.0).unwrap_or(0);
                let last = w.iter().rposition(|&v| v != 0.0).map_or(first, |l| l + 1);
                (first, w[first..last].to_vec())
            })
            .collect();
        MelFilterbank { bands }
    }

    /// Number of bands.
    pub fn n_mels(&self) -> usize {
        self.bands.len()
    }

    /// Mel energies of one power spectrum.
    pub fn apply(&self, power: &[f64], out: &mut [f64]) {
        for (o, (first, w)) in out.iter_mut().zip(&self.bands) {
            *o = w
                .iter()
                .zip(&power[*first..])
                .map(|(&a, &p)| a as f64 * p)
                .sum();
        }
    }
}

/// Log-power mel spectrogram `power_to_db(melspectrogram(y, sr, n_fft=2048, hop))`,
/// frame-major: `frames × 128`.
pub fn log_mel_spectrogram(y: &[f32], sr: f64, hop: usize) -> Vec<f64> {
    let mel = MelFilterbank::new(sr, ONSET_N_FFT, N_MELS, 0.5 * sr);
    let mut stft = Stft::new(ONSET_N_FFT, hop);
    let t_n = n_frames(y.len(), hop);
    let mut s = vec![0f64; t_n * N_MELS];
    let mut power = vec![0f64; stft.n_bins()];
    stft.for_each_frame(y, |t, spec| {
        for (p, c) in power.iter_mut().zip(spec) {
            // complex64 then |.|² in float32, as librosa.
            let (re, im) = (c.re as f32, c.im as f32);
            *p = (re * re + im * im) as f64;
        }
        mel.apply(&power, &mut s[t * N_MELS..(t + 1) * N_MELS]);
    });
    power_to_db_inplace(&mut s);
    s
}

/// `librosa.power_to_db(S)` with ref 1.0, amin 1e-10, top_db 80 (in place).
pub fn power_to_db_inplace(s: &mut [f64]) {
    let mut max = f64::NEG_INFINITY;
    for v in s.iter_mut() {
        *v = 10.0 * v.max(1e-10).log10();
        max = max.max(*v);
    }
    let floor = max - 80.0;
    for v in s.iter_mut() {
        *v = v.max(floor);
    }
}

/// Onset strength from a frame-major log-mel spectrogram (`frames × n_mels`).
pub fn onset_from_log_mel(s: &[f64], n_mels: usize, hop: usize, agg: Aggregate) -> Vec<f32> {
    let t_n = s.len() / n_mels;
    let lag = 1;
    let shift = lag + ONSET_N_FFT / (2 * hop);
    let mut env = vec![0f32; t_n];
    let mut diff = vec![0f64; n_mels];
    for (t, e) in env.iter_mut().enumerate().skip(shift) {
        // env[t] = agg_f max(0, S[f, t - shift + lag] - S[f, t - shift])
        let cur = &s[(t - shift + lag) * n_mels..(t - shift + lag + 1) * n_mels];
        let prev = &s[(t - shift) * n_mels..(t - shift + 1) * n_mels];
        for ((d, &c), &p) in diff.iter_mut().zip(cur).zip(prev) {
            *d = (c - p).max(0.0);
        }
        *e = match agg {
            Aggregate::Mean => (diff.iter().sum::<f64>() / n_mels as f64) as f32,
            Aggregate::Median => median_in_place(&mut diff) as f32,
        };
    }
    env
}

/// Median as numpy: mean of the two middle values for an even count.
pub(crate) fn median_in_place(v: &mut [f64]) -> f64 {
    let n = v.len();
    v.sort_unstable_by(|a, b| a.total_cmp(b));
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// `librosa.onset.onset_strength(y=y, sr=sr, hop_length=hop, aggregate=...)`.
pub fn onset_strength(y: &[f32], sr: f64, hop: usize, agg: Aggregate) -> Vec<f32> {
    onset_from_log_mel(&log_mel_spectrogram(y, sr, hop), N_MELS, hop, agg)
}

/// Loudness per frame in [0, 1]: RMS of the centred, zero-padded 2048-sample frame
/// (`librosa.feature.rms` framing), divided by the maximum over the song.
pub fn energy_envelope(y: &[f32], hop: usize) -> Vec<f32> {
    let half = ONSET_N_FFT / 2;
    // prefix[i] = Σ_{j<i} y[j]²
    let mut prefix = Vec::with_capacity(y.len() + 1);
    prefix.push(0f64);
    let mut acc = 0f64;
    for &v in y {
        acc += v as f64 * v as f64;
        prefix.push(acc);
    }
    let t_n = n_frames(y.len(), hop);
    let rms: Vec<f64> = (0..t_n)
        .map(|t| {
            let c = t * hop;
            let lo = c.saturating_sub(half).min(y.len());
            let hi = (c + half).min(y.len());
            ((prefix[hi] - prefix[lo]).max(0.0) / ONSET_N_FFT as f64).sqrt()
        })
        .collect();
    let max = rms.iter().cloned().fold(0.0, f64::max);
    rms.iter()
        .map(|&r| if max > 0.0 { (r / max) as f32 } else { 0.0 })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn slaney_mel_scale_round_trips_and_is_linear_below_1khz() {
        assert!((hz_to_mel(600.0) - 9.0).abs() < 1e-12);
        for f in [0.0, 123.0, 999.0, 1000.0, 4321.0, 7680.0] {
            assert!((mel_to_hz(hz_to_mel(f)) - f).abs() < 1e-9);
        }
    }

    #[test]
    fn filterbank_bands_are_triangles_covering_the_spectrum() {
        let fb = MelFilterbank::new(15360.0, 2048, 128, 7680.0);
        assert_eq!(fb.n_mels(), 128);
        // Every band has some weight; band starts increase.
        let mut last = 0;
        for (first, w) in &fb.bands {
            assert!(!w.is_empty() && w.iter().all(|&v| v >= 0.0));
            assert!(*first >= last);
            last = *first;
        }
    }

    #[test]
    fn onset_peaks_at_a_click_and_is_zero_in_silence() {
        let sr = 15360.0;
        let mut y = vec![0f32; 15360];
        for v in y[7680..7700].iter_mut() {
            *v = 0.8;
        }
        let env = onset_strength(&y, sr, 512, Aggregate::Mean);
        assert_eq!(env.len(), 31);
        let argmax = env
            .iter()
            .enumerate()
            .fold((0, 0.0f32), |a, (i, &v)| if v > a.1 { (i, v) } else { a })
            .0;
        // The click is at frame 15; the mel frame that first contains it is earlier.
        assert!((13..=16).contains(&argmax), "argmax {argmax}");
        assert_eq!(env[0], 0.0);
    }
}
