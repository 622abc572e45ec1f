//! Global tempo as `librosa.feature.tempo` (0.11 defaults): the autocorrelation tempogram
//! (8-s periodic-Hann windows, centred with linear-ramp padding, each lag profile
//! normalised by its maximum) averaged over time, weighted by a log-normal prior
//! `-0.5 ((log2 bpm - log2 120) / 1)²`, tempi ≥ 320 BPM excluded.

use realfft::num_complex::Complex;
use realfft::RealFftPlanner;

use crate::stft::hann_periodic;

/// Tempo estimator settings (librosa defaults).
#[derive(Debug, Clone, Copy)]
pub struct TempoOptions {
    /// Centre of the log-normal prior, BPM.
    pub start_bpm: f64,
    /// Width of the prior, octaves.
    pub std_bpm: f64,
    /// Autocorrelation window, seconds.
    pub ac_size_s: f64,
    /// Exclusive upper limit, BPM.
    pub max_tempo: f64,
}

impl Default for TempoOptions {
    fn default() -> Self {
        TempoOptions {
            start_bpm: 120.0,
            std_bpm: 1.0,
            ac_size_s: 8.0,
            max_tempo: 320.0,
        }
    }
}

/// Time-averaged autocorrelation tempogram: `mean_t tempogram(onset)[lag, t]`, lags
/// `0..win_length`.
pub fn mean_tempogram(onset: &[f32], win_length: usize) -> Vec<f64> {
    let n = onset.len();
    let half = win_length / 2;
    // np.pad(mode="linear_ramp", end_values=0), kept in float32 as numpy does.
    let mut padded = Vec::with_capacity(n + 2 * half);
    let (first, last) = (onset[0] as f64, onset[n - 1] as f64);
    padded.extend((0..half).map(|i| (i as f64 * (first / half as f64)) as f32));
    padded.extend_from_slice(onset);
    padded.extend((0..half).map(|i| ((half - 1 - i) as f64 * (last / half as f64)) as f32));

    let window = hann_periodic(win_length);
    let n_fft = (2 * win_length - 1).next_power_of_two();
    let mut planner = RealFftPlanner::<f64>::new();
    let fwd = planner.plan_fft_forward(n_fft);
    let inv = planner.plan_fft_inverse(n_fft);
    let mut buf = vec![0f64; n_fft];
    let mut spec: Vec<Complex<f64>> = fwd.make_output_vec();
    let mut s_fw = fwd.make_scratch_vec();
    let mut s_inv = inv.make_scratch_vec();
    let mut acc = vec![0f64; win_length];
    for t in 0..n {
        let frame = &padded[t..t + win_length];
        for (b, (&x, &w)) in buf.iter_mut().zip(frame.iter().zip(&window)) {
            *b = x as f64 * w;
        }
        buf[win_length..].fill(0.0);
        fwd.process_with_scratch(&mut buf, &mut spec, &mut s_fw)
            .expect("sizes from the plan");
        for c in spec.iter_mut() {
            *c = Complex::new(c.norm_sqr(), 0.0);
        }
        inv.process_with_scratch(&mut spec, &mut buf, &mut s_inv)
            .expect("sizes from the plan");
        let ac = &buf[..win_length];
        let max = ac.iter().fold(0f64, |m, v| m.max(v.abs()));
        // util.normalize: leave (near-)zero columns as they are.
        let scale = if max < f64::MIN_POSITIVE { 1.0 } else { max };
        for (a, &v) in acc.iter_mut().zip(ac) {
            *a += v / scale;
        }
    }
    acc.iter().map(|a| a / n as f64).collect()
}

/// Autocorrelation window in frames, `time_to_frames(ac_size, sr, hop)`.
pub fn tempo_win_length(ac_size_s: f64, sr: f64, hop: usize) -> usize {
    ((ac_size_s * sr) as usize) / hop
}

/// Tempo (BPM) of an onset envelope sampled at `sr / hop` frames per second.
pub fn tempo(onset: &[f32], sr: f64, hop: usize, opts: &TempoOptions) -> f64 {
    if onset.is_empty() {
        return 0.0;
    }
    let win = tempo_win_length(opts.ac_size_s, sr, hop).max(2);
    let tg = mean_tempogram(onset, win);
    let bpm = |k: usize| {
        if k == 0 {
            f64::INFINITY
        } else {
            60.0 * sr / (hop as f64 * k as f64)
        }
    };
    let max_idx = (0..win).find(|&k| bpm(k) < opts.max_tempo).unwrap_or(0);
    let mut best = (0usize, f64::NEG_INFINITY);
    for (k, &v) in tg.iter().enumerate() {
        let prior = if k < max_idx || k == 0 {
            f64::NEG_INFINITY
        } else {
            -0.5 * ((bpm(k).log2() - opts.start_bpm.log2()) / opts.std_bpm).powi(2)
        };
        let score = (1e6 * v).ln_1p() + prior;
        if score > best.1 {
            best = (k, score);
        }
    }
    bpm(best.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn impulse_train_at_0_5_s_gives_120_bpm() {
        let mut env = vec![0f32; 600];
        for t in (7..600).step_by(15) {
            env[t] = 1.0;
        }
        let bpm = tempo(&env, 15360.0, 512, &TempoOptions::default());
        assert!((bpm - 120.0).abs() < 1e-9, "{bpm}");
    }

    #[test]
    fn win_length_matches_librosa() {
        assert_eq!(tempo_win_length(8.0, 15360.0, 512), 240);
        assert_eq!(tempo_win_length(8.0, 22050.0, 512), 344);
    }
}
