//! Global tempo candidates from a comb-filter bank over the autocorrelation of an onset
//! feature, weighted by a log-normal tempo prior.
//!
//! For a tempo with beat period τ frames, the comb sums the (normalised) autocorrelation at
//! τ, 2τ, 3τ and 4τ, each read as the maximum within ±k/2 frames of kτ (tempo drift and frame
//! quantisation). Music whose every beat is an onset supports τ and 2τ alike; music with
//! strong off-beats supports τ/2 partly; a 3:2 confusion (the classic failure of a single
//! autocorrelation peak) is penalised because only every other comb tooth of the wrong
//! tempo lands on a peak. The prior, `exp(-½ (log2(bpm / centre) / σ)²)` (centre 120 BPM,
//! σ half an octave: dance music, whose beat is rarely below 80 or above 170 BPM), settles what the evidence leaves tied. Every local maximum
//! of the weighted score is a candidate; candidates' weights are their share of the
//! total, so a listener (or the user, with `--bpm`) sees how close the alternatives were.

use realfft::num_complex::Complex;
use realfft::RealFftPlanner;
use serde::{Deserialize, Serialize};

/// One tempo hypothesis.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TempoCandidate {
    /// Beats per minute.
    pub bpm: f64,
    /// Share of the evidence × prior among all candidates, 0..=1 (candidates sum to 1).
    pub weight: f64,
}

/// The tempo prior and search range.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TempoPrior {
    /// Centre of the log-normal prior, BPM.
    pub centre_bpm: f64,
    /// Width, octaves.
    pub sigma_octaves: f64,
    /// Slowest tempo considered, BPM.
    pub min_bpm: f64,
    /// Fastest tempo considered, BPM.
    pub max_bpm: f64,
}

impl Default for TempoPrior {
    /// Dance music: centred at 120 BPM, half an octave wide, 50–220 BPM.
    fn default() -> Self {
        TempoPrior {
            centre_bpm: 120.0,
            sigma_octaves: 0.5,
            min_bpm: 50.0,
            max_bpm: 220.0,
        }
    }
}

impl TempoPrior {
    /// A prior for a known tempo range (e.g. a genre's): centred on its geometric mean,
    /// half an octave wide, searching a little beyond it.
    pub fn for_range(lo_bpm: f64, hi_bpm: f64) -> TempoPrior {
        let (lo, hi) = (lo_bpm.min(hi_bpm), lo_bpm.max(hi_bpm));
        TempoPrior {
            centre_bpm: (lo * hi).sqrt(),
            sigma_octaves: (0.5 * (hi / lo).log2()).max(0.25),
            min_bpm: (lo / 1.2).max(30.0),
            max_bpm: (hi * 1.2).min(300.0),
        }
    }
}

/// Weights of the comb's teeth at τ, 2τ, 3τ, 4τ.
const TOOTH_WEIGHTS: [f64; 4] = [1.0, 0.5, 0.33, 0.25];

/// Exponent on the comb evidence: how much it outweighs the prior.
const EVIDENCE_POWER: f64 = 2.0;

/// Normalised autocorrelation `r[l] = Σ x[t] x[t+l] / (n - l)`, divided by `r[0]`, of the
/// mean-removed `x`, lags `0..max_lag`.
pub(crate) fn autocorrelation(x: &[f32], max_lag: usize) -> Vec<f64> {
    let n = x.len();
    let mean = x.iter().map(|&v| v as f64).sum::<f64>() / n.max(1) as f64;
    let n_fft = (2 * n).next_power_of_two().max(2);
    let mut planner = RealFftPlanner::<f64>::new();
    let fwd = planner.plan_fft_forward(n_fft);
    let inv = planner.plan_fft_inverse(n_fft);
    let mut buf = vec![0f64; n_fft];
    for (b, &v) in buf.iter_mut().zip(x) {
        *b = v as f64 - mean;
    }
    let mut spec: Vec<Complex<f64>> = fwd.make_output_vec();
    fwd.process(&mut buf, &mut spec)
        .expect("sizes from the plan");
    for c in spec.iter_mut() {
        *c = Complex::new(c.norm_sqr(), 0.0);
    }
    inv.process(&mut spec, &mut buf)
        .expect("sizes from the plan");
    let lags = max_lag.min(n);
    let r0 = buf[0] / n as f64;
    (0..lags)
        .map(|l| {
            let v = buf[l] / (n - l) as f64;
            if r0 > 0.0 {
                v / r0
            } else {
                0.0
            }
        })
        .collect()
}

/// `r` smoothed by a Gaussian of σ = 1 lag (tempo drift and frame quantisation spread the
/// peaks at the higher comb teeth).
fn smooth(r: &[f64]) -> Vec<f64> {
    let w: Vec<f64> = (-3i32..=3).map(|k| (-0.5 * (k * k) as f64).exp()).collect();
    (0..r.len())
        .map(|l| {
            let (mut s, mut n) = (0.0, 0.0);
            for (i, &wk) in w.iter().enumerate() {
                let m = l as isize + i as isize - 3;
                if m >= 0 && (m as usize) < r.len() {
                    s += wk * r[m as usize];
                    n += wk;
                }
            }
            s / n
        })
        .collect()
}

/// Comb score of a beat period `tau` (frames) on the smoothed autocorrelation `r` of a
/// feature of `n_frames`: the mean of `r` (linearly interpolated, negative parts as 0) at
/// τ, 2τ, 3τ, 4τ; teeth at lags beyond half the feature are left out (too few products to
/// mean anything in a short clip), except the first.
fn comb(r: &[f64], tau: f64, n_frames: usize) -> f64 {
    let mut s = 0.0;
    let mut n = 0.0;
    for k in 1..=4 {
        let c = k as f64 * tau;
        if k > 1 && c > 0.5 * n_frames as f64 {
            break;
        }
        let i = c.floor() as usize;
        if i + 1 >= r.len() {
            break;
        }
        let f = c - i as f64;
        let w = TOOTH_WEIGHTS[k - 1];
        s += w * (r[i] * (1.0 - f) + r[i + 1] * f).max(0.0);
        n += w;
    }
    if n > 0.0 {
        s / n
    } else {
        0.0
    }
}

/// Tempo candidates of an onset feature at `fps` frames/s, best first. Empty for a
/// feature with no periodicity at all (silence).
pub fn tempo_candidates(odf: &[f32], fps: f64, prior: &TempoPrior) -> Vec<TempoCandidate> {
    if odf.len() < 4 {
        return Vec::new();
    }
    let max_tau = 60.0 * fps / prior.min_bpm;
    let r = smooth(&autocorrelation(odf, (4.0 * max_tau).ceil() as usize + 3));
    // Log-spaced grid, 0.25 % steps.
    let step = 1.0025f64;
    let mut grid = Vec::new();
    let mut b = prior.min_bpm;
    while b <= prior.max_bpm {
        grid.push(b);
        b *= step;
    }
    let score: Vec<f64> = grid
        .iter()
        .map(|&bpm| {
            let ev = comb(&r, 60.0 * fps / bpm, odf.len());
            let z = (bpm / prior.centre_bpm).log2() / prior.sigma_octaves;
            ev.powf(EVIDENCE_POWER) * (-0.5 * z * z).exp()
        })
        .collect();
    let mut peaks: Vec<(f64, f64)> = (0..grid.len())
        .filter(|&i| {
            let l = if i > 0 {
                score[i - 1]
            } else {
                f64::NEG_INFINITY
            };
            let rr = score.get(i + 1).copied().unwrap_or(f64::NEG_INFINITY);
            score[i] > 0.0 && score[i] > l && score[i] >= rr
        })
        .map(|i| (grid[i], score[i]))
        .collect();
    peaks.sort_by(|a, b| b.1.total_cmp(&a.1));
    // One candidate per tempo: a peak within 4 % of a stronger one is its shoulder.
    let mut kept: Vec<(f64, f64)> = Vec::new();
    for p in peaks {
        if kept
            .iter()
            .all(|k| (p.0 / k.0).ln().abs() > 0.04f64.ln_1p())
        {
            kept.push(p);
        }
    }
    let peaks = kept;
    let total: f64 = peaks.iter().map(|p| p.1).sum();
    if total <= 0.0 {
        return Vec::new();
    }
    peaks
        .into_iter()
        .map(|(bpm, s)| TempoCandidate {
            bpm,
            weight: s / total,
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn clicks(n: usize, period: f64, amp: impl Fn(usize) -> f32) -> Vec<f32> {
        let mut x = vec![0f32; n];
        let mut k = 0;
        loop {
            let t = (5.0 + k as f64 * period).round() as usize;
            if t >= n {
                break;
            }
            x[t] = amp(k);
            k += 1;
        }
        x
    }

    #[test]
    fn steady_clicks_give_their_tempo_first() {
        // 60 fps, one click every 30 frames: 120 BPM.
        let c = tempo_candidates(&clicks(1800, 30.0, |_| 1.0), 60.0, &TempoPrior::default());
        assert!((c[0].bpm - 120.0).abs() < 1.0, "{c:?}");
        let total: f64 = c.iter().map(|c| c.weight).sum();
        assert!((total - 1.0).abs() < 1e-9);
    }

    #[test]
    fn loud_beats_with_soft_offbeats_are_not_taken_at_double_tempo() {
        // 100 BPM quarter notes (36 frames) with quieter eighths between them.
        let x = clicks(2400, 18.0, |k| if k % 2 == 0 { 1.0 } else { 0.3 });
        let c = tempo_candidates(&x, 60.0, &TempoPrior::default());
        assert!((c[0].bpm - 100.0).abs() < 1.5, "{c:?}");
        // The double tempo is an alternative with less weight.
        let dbl = c.iter().find(|c| (c.bpm - 200.0).abs() < 3.0).unwrap();
        assert!(dbl.weight < c[0].weight);
    }

    #[test]
    fn a_three_two_confusion_loses_to_the_true_tempo() {
        // 126 BPM, every beat alike: 84 BPM (3:2) must not win.
        let x = clicks(3000, 60.0 * 60.0 / 126.0, |_| 1.0);
        let c = tempo_candidates(&x, 60.0, &TempoPrior::default());
        assert!((c[0].bpm - 126.0).abs() < 1.5, "{c:?}");
    }

    #[test]
    fn a_genre_range_moves_the_prior() {
        let p = TempoPrior::for_range(160.0, 180.0);
        assert!((p.centre_bpm - (160.0f64 * 180.0).sqrt()).abs() < 1e-9);
        // Every beat alike at 85 BPM: a fast genre's prior picks the double tempo.
        let x = clicks(3000, 60.0 * 60.0 / 85.0, |_| 1.0);
        let slow = tempo_candidates(&x, 60.0, &TempoPrior::default());
        assert!((slow[0].bpm - 85.0).abs() < 1.5, "{slow:?}");
        let fast = tempo_candidates(&x, 60.0, &p);
        assert!((fast[0].bpm - 170.0).abs() < 3.0, "{fast:?}");
    }
}
