//! Global tempo candidates from a comb-filter bank over the autocorrelation of an onset
//! feature, weighted by a log-normal tempo prior.
//!
//! For a tempo with beat period τ frames, the comb sums the (normalised) autocorrelation at
//! τ, 2τ, 3τ and 4τ, each read as the maximum within ±k/2 frames of kτ (tempo drift and frame
//! quantisation). Music whose every beat is an onset supports τ and 2τ alike; music with
//! strong off-beats supports τ/2 partly; a 3:2 confusion (the classic failure of a single
//! autocorrelation peak) is penalised because only every other comb tooth of the wrong
//! tempo lands on a peak. The prior, `exp(-½ (log2(bpm / centre) / σ)²)` (centre 120 BPM,
//! σ 0.35 octave: dance music, whose beat is mostly 90–160 BPM), settles what the evidence
//! leaves tied.
//!
//! On a short clip the autocorrelation has few products per lag, and a rhythm whose accents
//! fall every three eighths or sixteenths (tresillo, 3+3+2) gives its strongest lag at 1.5
//! or 0.75 beats: the comb alone then picks a 3:2 tempo. Each peak is therefore also
//! weighted by how well the grid of its *metrical family* (the tempo, its half and its
//! double) with half-beats covers the onsets at the best phase ([`grid_fit`]): the true
//! beat's binary subdivisions (eighths, sixteenths) land on onsets, a 3:2 tempo's do not.
//! The family's best fit is used, the same for T/2, T and 2T, so that this cue decides
//! between families and leaves the octave to the comb and the prior.
//!
//! Every local maximum of the weighted score is a candidate; candidates' weights are their
//! share of the total, so a listener (or the user, with `--bpm`) sees how close the
//! alternatives were.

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
    /// Dance music: centred at 120 BPM, 0.35 octave wide, 50–220 BPM.
    ///
    /// SIGMA: half an octave was the width before; on the 3-s excerpt benchmark
    /// (`examples/beat_eval.rs`) σ from 0.30 to 0.37 all raise the mean beat F (0.805 →
    /// 0.818 at 0.35 by the prior alone: fewer half-tempo country and rock windows) and
    /// leave the full files as they were; 0.35 is inside that range, not at its edge.
    fn default() -> Self {
        TempoPrior {
            centre_bpm: 120.0,
            sigma_octaves: 0.35,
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

/// Weight β of the metrical-family fit: a peak's score is multiplied by `exp(β · fit)`.
/// The fits of rival families differ by 0.1–0.3, so β = 16 lets a clearly better grid
/// (×5 per 0.1) overrule a comb peak up to a few times stronger; on the excerpt benchmark
/// β from 12 to 24 gives the same choices.
const FAMILY_FIT_WEIGHT: f64 = 16.0;

/// Two peaks whose ratio is within this many octaves of a power of two are one family.
const OCTAVE_TOL: f64 = 0.06;

/// Length and hop, seconds, of the segments [`grid_fit`] is averaged over: a fixed grid
/// drifts off a song whose tempo wanders, so it is fitted a few bars at a time.
const FIT_SEGMENT_S: f64 = 8.0;
const FIT_HOP_S: f64 = 4.0;

/// Tolerance, ± frames, of a grid point in [`grid_fit`] (a 60-fps frame is 17 ms).
const GRID_TOL: usize = 1;

/// How well a beat grid at `bpm` with its half-beats fits an onset feature `odf` at `fps`:
/// at the best phase, the share of the feature's mass within ±[`GRID_TOL`] frames of a grid
/// point, minus the share of frames that are (what a grid at a random phase would get).
/// 0 for a feature with no mass.
/// Averaged over segments of [`FIT_SEGMENT_S`] (a short clip is one segment).
pub(crate) fn grid_fit(odf: &[f32], fps: f64, bpm: f64) -> f64 {
    let seg = (FIT_SEGMENT_S * fps).round() as usize;
    let hop = (FIT_HOP_S * fps).round().max(1.0) as usize;
    if odf.len() <= seg + hop {
        return segment_fit(odf, fps, bpm);
    }
    let starts: Vec<usize> = (0..=odf.len() - seg).step_by(hop).collect();
    starts
        .iter()
        .map(|&a| segment_fit(&odf[a..a + seg], fps, bpm))
        .sum::<f64>()
        / starts.len() as f64
}

/// [`grid_fit`] of one stretch of the feature.
fn segment_fit(odf: &[f32], fps: f64, bpm: f64) -> f64 {
    let n = odf.len();
    let mut prefix = Vec::with_capacity(n + 1);
    prefix.push(0f64);
    for &v in odf {
        prefix.push(prefix.last().unwrap() + v.max(0.0) as f64);
    }
    let total = prefix[n];
    // NaN-aware: a NaN tempo has no grid either.
    if total <= 0.0 || n < 4 || bpm.is_nan() || bpm <= 0.0 {
        return 0.0;
    }
    let step = 0.5 * 60.0 * fps / bpm;
    let mut best = f64::NEG_INFINITY;
    // Phases every half frame over one half-beat (the grid repeats after it).
    let n_phases = (2.0 * step).ceil().max(1.0) as usize;
    for p in 0..n_phases {
        let (mut mass, mut covered, mut last_hi) = (0.0, 0usize, 0usize);
        let mut g = 0.5 * p as f64;
        while g < n as f64 + GRID_TOL as f64 {
            let c = g.round() as usize;
            let lo = c.saturating_sub(GRID_TOL).max(last_hi);
            let hi = (c + GRID_TOL + 1).min(n);
            if hi > lo {
                mass += prefix[hi] - prefix[lo];
                covered += hi - lo;
                last_hi = hi;
            }
            g += step;
        }
        best = best.max(mass / total - covered as f64 / n as f64);
    }
    best
}

// FAMILY_NOT_TEMPO: the fit of each tempo's own grid, not its family's, was tried first: a
// grid with half-beats covers more onsets the slower it is (T/2's half-beats are T's
// beats), so it halved country (164 → 82 BPM, F 1.00 → 0.67). Taken over the family it
// only separates families. A ternary subdivision (τ/3) was not added: T's ternary grid is
// (3/2)T's binary one, so it would tie the 3:2 families again (madmom's sample back to 117).

/// [`grid_fit`] of the metrical family of `bpm`: the best of `bpm / 2`, `bpm` and
/// `2 · bpm` within the prior's range.
fn family_fit(odf: &[f32], fps: f64, bpm: f64, prior: &TempoPrior) -> f64 {
    [0.5, 1.0, 2.0]
        .iter()
        .map(|&k| k * bpm)
        .filter(|&b| b >= prior.min_bpm && b <= prior.max_bpm)
        .map(|b| grid_fit(odf, fps, b))
        .fold(f64::NEG_INFINITY, f64::max)
}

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
    let mut peaks = kept;
    // The metrical-family fit: every peak gets the best fit among the peaks an octave (or
    // two) from it and its own family's, so that octave-related peaks are weighted alike;
    // relative to the best family's, so that the scores keep their scale.
    let own: Vec<f64> = peaks
        .iter()
        .map(|p| family_fit(odf, fps, p.0, prior))
        .collect();
    let fits: Vec<f64> = peaks
        .iter()
        .map(|p| {
            peaks
                .iter()
                .zip(&own)
                .filter(|(q, _)| {
                    let r = (q.0 / p.0).log2();
                    (r - r.round()).abs() < OCTAVE_TOL
                })
                .map(|(_, &f)| f)
                .fold(f64::NEG_INFINITY, f64::max)
        })
        .collect();
    let best_fit = fits.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    for (p, f) in peaks.iter_mut().zip(&fits) {
        p.1 *= (FAMILY_FIT_WEIGHT * (f - best_fit)).exp();
    }
    peaks.sort_by(|a, b| b.1.total_cmp(&a.1));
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

    /// Three seconds of a 3+3+3 accent pattern over a binary grid at 60 fps: sixteenths
    /// every 10 frames (beat 40 frames, 90 BPM), every sixteenth a soft onset, every
    /// eighth a medium one, and every third sixteenth a loud accent (the 3:2 lag, 30
    /// frames, 120 BPM, is the strongest periodicity of the clip).
    fn accents_every_three_sixteenths() -> Vec<f32> {
        let mut x = vec![0f32; 180];
        for k in 0..18 {
            let t = 5 + 10 * k;
            x[t] = if k % 3 == 0 {
                1.0
            } else if k % 2 == 0 {
                0.6
            } else {
                0.15
            };
        }
        x
    }

    #[test]
    fn a_grid_fits_its_own_clicks_better_than_a_three_two_grid() {
        let x = clicks(600, 30.0, |_| 1.0);
        let own = grid_fit(&x, 60.0, 120.0);
        let three_two = grid_fit(&x, 60.0, 80.0);
        // All the mass on the grid, a fifth of the frames covered (±1 frame every 15).
        assert!((own - 0.8).abs() < 0.01, "{own}");
        assert!(three_two < own - 0.3, "{three_two} vs {own}");
        // No onsets: no fit.
        assert_eq!(grid_fit(&[0.0; 100], 60.0, 120.0), 0.0);
    }

    #[test]
    fn accents_every_three_sixteenths_do_not_make_a_three_two_tempo() {
        let x = accents_every_three_sixteenths();
        // The comb's strongest lag is the accents' (the 3:2 tempo) ...
        let r = smooth(&autocorrelation(&x, 100));
        assert!(comb(&r, 30.0, x.len()) > comb(&r, 40.0, x.len()));
        // ... but the binary family of the beat (90 BPM, or its eighths at 180) is chosen.
        let c = tempo_candidates(&x, 60.0, &TempoPrior::default());
        let first = c[0].bpm;
        assert!(
            (first - 90.0).abs() < 2.0 || (first - 180.0).abs() < 4.0,
            "{c:?}"
        );
        let three_two = c.iter().find(|k| (k.bpm - 120.0).abs() < 3.0);
        assert!(three_two.is_none_or(|k| k.weight < c[0].weight), "{c:?}");
    }
}
