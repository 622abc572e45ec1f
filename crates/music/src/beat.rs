//! The dynamic-programming beat tracker of Ellis (2007), exactly as
//! `librosa.beat.beat_track` 0.11 (tightness 100, trim on).
//!
//! librosa runs it in numba on the float32 onset envelope, storing the local score and the
//! cumulative score as float32 while computing each candidate in float64; this port does
//! the same so that near-ties resolve the same way and beat frames match exactly.

use crate::tempo::{tempo, TempoOptions};

/// Beat tracker settings.
#[derive(Debug, Clone, Copy)]
pub struct BeatOptions {
    /// Tempo estimator settings (used when `bpm` is `None`).
    pub tempo: TempoOptions,
    /// How strictly beats follow the tempo (librosa: 100).
    pub tightness: f64,
    /// Drop weak leading/trailing beats.
    pub trim: bool,
    /// Use this tempo instead of estimating one.
    pub bpm: Option<f64>,
}

impl Default for BeatOptions {
    fn default() -> Self {
        BeatOptions {
            tempo: TempoOptions::default(),
            tightness: 100.0,
            trim: true,
            bpm: None,
        }
    }
}

/// `(tempo_bpm, beat_frames)` of an onset envelope at `sr / hop` frames per second.
/// An all-zero envelope gives `(0.0, [])`, as librosa.
pub fn beat_track(onset: &[f32], sr: f64, hop: usize, opts: &BeatOptions) -> (f64, Vec<usize>) {
    if onset.iter().all(|&v| v == 0.0) {
        return (0.0, Vec::new());
    }
    let bpm = opts
        .bpm
        .unwrap_or_else(|| tempo(onset, sr, hop, &opts.tempo));
    if !(bpm > 0.0 && bpm.is_finite()) {
        return (bpm, Vec::new());
    }
    let frame_rate = sr / hop as f64;
    let fpb = (frame_rate * 60.0 / bpm).round_ties_even().max(1.0);
    let local = local_score(&normalize_onsets(onset), fpb);
    let (backlink, cumscore) = dp(&local, fpb as f32, opts.tightness as f32);
    let tail = last_beat(&cumscore);
    let mut beats = vec![false; onset.len()];
    let mut n = tail as isize;
    while n >= 0 {
        beats[n as usize] = true;
        n = backlink[n as usize] as isize;
    }
    trim_beats(&local, &mut beats, opts.trim);
    let frames = beats
        .iter()
        .enumerate()
        .filter_map(|(i, &b)| b.then_some(i))
        .collect();
    (bpm, frames)
}

/// onset / (std(onset, ddof=1) + tiny), in float32 exactly as numpy computes it on a
/// float32 array (pairwise sums in float32, divisions by the integer count in float64).
/// The exact rounding matters: the DP compares candidates that can tie to within an ulp.
fn normalize_onsets(onset: &[f32]) -> Vec<f32> {
    let n = onset.len();
    let mean = (pairwise_sum_f32(onset) as f64 / n as f64) as f32;
    let sq: Vec<f32> = onset
        .iter()
        .map(|&v| {
            let d = v - mean;
            d * d
        })
        .collect();
    let var = (pairwise_sum_f32(&sq) as f64 / n.saturating_sub(1).max(1) as f64) as f32;
    let norm = var.sqrt() + f32::MIN_POSITIVE;
    onset.iter().map(|&v| v / norm).collect()
}

/// numpy's float32 `add.reduce`: pairwise summation with 8 accumulators in blocks of
/// at most 128 elements (numpy/_core/src/umath/loops_utils.h.src).
pub(crate) fn pairwise_sum_f32(a: &[f32]) -> f32 {
    let n = a.len();
    if n < 8 {
        let mut res = 0f32;
        for &v in a {
            res += v;
        }
        res
    } else if n <= 128 {
        let mut r = [0f32; 8];
        r.copy_from_slice(&a[..8]);
        let full = n - n % 8;
        let mut i = 8;
        while i < full {
            for j in 0..8 {
                r[j] += a[i + j];
            }
            i += 8;
        }
        let mut res = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]));
        for &v in &a[full..] {
            res += v;
        }
        res
    } else {
        let mut n2 = n / 2;
        n2 -= n2 % 8;
        pairwise_sum_f32(&a[..n2]) + pairwise_sum_f32(&a[n2..])
    }
}

/// Same-mode convolution with a Gaussian of ±1 beat (librosa's `__beat_local_score`,
/// including its loop bounds, which leave out the last tap).
fn local_score(onset: &[f32], fpb: f64) -> Vec<f32> {
    let k_len = 2 * fpb as usize + 1;
    let window: Vec<f64> = (0..k_len)
        .map(|k| (-0.5 * ((k as f64 - fpb) * 32.0 / fpb).powi(2)).exp())
        .collect();
    let n = onset.len();
    let half = k_len / 2;
    (0..n)
        .map(|i| {
            let lo = (i + half + 1).saturating_sub(n);
            let hi = (i + half).min(k_len);
            let mut acc = 0f32;
            for (k, &w) in window.iter().enumerate().take(hi).skip(lo) {
                acc = (acc as f64 + w * onset[i + half - k] as f64) as f32;
            }
            acc
        })
        .collect()
}

/// The forward pass: best predecessor for every frame.
fn dp(local: &[f32], fpb: f32, tightness: f32) -> (Vec<i64>, Vec<f32>) {
    let n = local.len();
    let max = local.iter().cloned().fold(f32::NEG_INFINITY, f32::max);
    let score_thresh = 0.01 * max as f64;
    let mut backlink = vec![-1i64; n];
    let mut cumscore = vec![0f32; n];
    // np.log of a float32 element is float32.
    let log_fpb = fpb.ln() as f64;
    // Python's round() on fpb / 2 rounds half to even.
    let near = (fpb / 2.0).round_ties_even() as i64;
    let far = (2.0 * fpb) as i64;
    let mut first_beat = true;
    for i in 0..n {
        let mut best = f64::NEG_INFINITY;
        let mut loc_best = -1i64;
        let mut loc = i as i64 - near;
        while loc >= i as i64 - far {
            if loc < 0 {
                break;
            }
            let d = ((i as i64 - loc) as f64).ln() - log_fpb;
            // Each candidate is rounded to float32 before the comparison: librosa's results
            // on mathematically tied candidates (common, since penalties of integer gaps
            // sum symmetrically) are reproduced only this way (checked on all 14 golden
            // envelopes; f64 candidates break 2 of them).
            let score = (cumscore[loc as usize] as f64 - tightness as f64 * (d * d)) as f32 as f64;
            if score > best {
                best = score;
                loc_best = loc;
            }
            loc -= 1;
        }
        let s = local[i];
        cumscore[i] = if loc_best >= 0 {
            (s as f64 + best) as f32
        } else {
            s
        };
        if first_beat && (s as f64) < score_thresh {
            backlink[i] = -1;
        } else {
            backlink[i] = loc_best;
            first_beat = false;
        }
    }
    (backlink, cumscore)
}

/// `librosa.util.localmax`: x[i] > x[i-1] and x[i] >= x[i+1], edges padded by repetition.
pub(crate) fn localmax(x: &[f32]) -> Vec<bool> {
    let n = x.len();
    (0..n)
        .map(|i| {
            let prev = x[i.saturating_sub(1)];
            let next = x[(i + 1).min(n - 1)];
            x[i] > prev && x[i] >= next
        })
        .collect()
}

/// Last frame that is a local maximum of the cumulative score and at least half the median
/// of those maxima.
fn last_beat(cumscore: &[f32]) -> usize {
    let lm = localmax(cumscore);
    let mut peaks: Vec<f64> = cumscore
        .iter()
        .zip(&lm)
        .filter_map(|(&c, &m)| m.then_some(c as f64))
        .collect();
    let n = cumscore.len();
    if peaks.is_empty() {
        return n - 1;
    }
    let threshold = 0.5 * crate::onset::median_in_place(&mut peaks);
    (0..n)
        .rev()
        .find(|&i| lm[i] && cumscore[i] as f64 >= threshold)
        .unwrap_or(n - 1)
}

/// Remove leading/trailing frames whose local score is at most half the RMS of the
/// Hann-smoothed local score at the beats (librosa's `__trim_beats`).
fn trim_beats(local: &[f32], beats: &mut [bool], trim: bool) {
    let threshold = if trim {
        let at: Vec<f64> = local
            .iter()
            .zip(beats.iter())
            .filter_map(|(&l, &b)| b.then_some(l as f64))
            .collect();
        let w: Vec<f64> = (0..5)
            .map(|k| 0.5 - 0.5 * (std::f64::consts::TAU * k as f64 / 4.0).cos())
            .collect();
        let m = at.len();
        if m == 0 {
            0.0
        } else {
            // np.convolve(at, w)[2 : len(local) + 2]: m + 2 values (the slice keeps the
            // two trailing partial overlaps), as librosa's same-mode emulation does.
            let end = (m + 4).min(local.len() + 2);
            let count = end.saturating_sub(2);
            let sq: f64 = (2..end)
                .map(|c| {
                    let s: f64 = (0..5)
                        .filter(|&k| c >= k && c - k < m)
                        .map(|k| w[k] * at[c - k])
                        .sum();
                    s * s
                })
                .sum();
            0.5 * (sq / count.max(1) as f64).sqrt()
        }
    } else {
        0.0
    };
    let n = local.len();
    let mut i = 0;
    while i < n && local[i] as f64 <= threshold {
        beats[i] = false;
        i += 1;
    }
    let mut i = n;
    while i > 0 && local[i - 1] as f64 <= threshold {
        beats[i - 1] = false;
        i -= 1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn regular_clicks_give_regular_beats() {
        let mut env = vec![0.01f32; 600];
        for t in (10..600).step_by(15) {
            env[t] = 1.0;
        }
        let (bpm, beats) = beat_track(&env, 15360.0, 512, &BeatOptions::default());
        assert!((bpm - 120.0).abs() < 1e-9);
        assert!(beats.len() >= 35, "{beats:?}");
        assert!(beats.iter().all(|b| (b - 10) % 15 == 0), "{beats:?}");
    }

    #[test]
    fn silence_has_no_beats() {
        let (bpm, beats) = beat_track(&[0.0; 100], 15360.0, 512, &BeatOptions::default());
        assert_eq!(bpm, 0.0);
        assert!(beats.is_empty());
    }

    #[test]
    fn localmax_matches_librosa_edges() {
        assert_eq!(
            localmax(&[1.0, 0.0, 2.0, 2.0, 1.0, 3.0]),
            vec![false, false, true, false, false, true]
        );
    }
}
