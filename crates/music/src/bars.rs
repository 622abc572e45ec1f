//! Downbeats and 8-count phrases from the beat grid.
//!
//! Method (4/4 assumed, as in nearly all dance music):
//! 1. Two accent cues per beat, each z-scored over the song: *bass onset* (half-wave
//!    rectified log-mel rise in the lowest 8 mel bands, ≲ 200 Hz, max over ±1 frame: the
//!    kick drum) and *harmonic change* (cosine distance between the mean log-mel spectrum of
//!    the two beats before and the two beats after: chords and bass notes change on the
//!    bar line).
//! 2. The downbeat phase `p ∈ {0,1,2,3}` is the one whose beats (`i ≡ p mod 4`) have the
//!    largest mean summed cue; downbeats are beats `p, p+4, p+8, …`.
//! 3. Phrases are two bars. Of the two possible bar parities, the one whose downbeats have
//!    the larger harmonic change over ±4 beats starts the phrases; beats before the first
//!    phrase start form a shorter leading "pickup" phrase, and the last phrase may be short.

use crate::song::{Phrase, BEATS_PER_BAR, BEATS_PER_PHRASE, FPS};

/// Mel bands counted as "bass" for the kick cue.
const LOW_BANDS: usize = 8;

/// Downbeats (indices into `beats`) and phrases, from the beat frames and the frame-major
/// log-mel spectrogram (`n_frames × n_mels`, dB).
pub fn bars_and_phrases(
    beats: &[usize],
    log_mel: &[f64],
    n_mels: usize,
    n_frames: usize,
) -> (Vec<usize>, Vec<Phrase>) {
    let nb = beats.len();
    if nb == 0 {
        return (Vec::new(), Vec::new());
    }
    let bass = bass_cue(beats, log_mel, n_mels, n_frames);
    let cum = cumulative(log_mel, n_mels, n_frames);
    let change2 = change_cue(beats, &cum, n_mels, n_frames, 2);
    let zb = zscore(&bass);
    let zc = zscore(&change2);
    let phase = best_phase(nb, BEATS_PER_BAR, |i| match (zb[i], zc[i]) {
        (Some(a), Some(b)) => Some(a + b),
        (Some(a), None) | (None, Some(a)) => Some(a),
        (None, None) => None,
    });
    let downbeats: Vec<usize> = (phase..nb).step_by(BEATS_PER_BAR).collect();
    let phrases = phrases_with_cum(beats, &downbeats, BEATS_PER_BAR, &cum, n_mels, n_frames);
    (downbeats, phrases)
}

/// 8-count phrases (two bars each) from known downbeats (indices into `beats`) of a
/// `meter`-beat bar: of the two bar parities, the one whose downbeats have the larger
/// harmonic change over ±`meter` beats starts the phrases; a leading pickup and a short
/// last phrase as in [`bars_and_phrases`]. Each phrase's confidence is left 0.
pub fn phrases_from_downbeats(
    beats: &[usize],
    downbeats: &[usize],
    meter: usize,
    log_mel: &[f64],
    n_mels: usize,
    n_frames: usize,
) -> Vec<Phrase> {
    if beats.is_empty() {
        return Vec::new();
    }
    let cum = cumulative(log_mel, n_mels, n_frames);
    phrases_with_cum(beats, downbeats, meter, &cum, n_mels, n_frames)
}

fn phrases_with_cum(
    beats: &[usize],
    downbeats: &[usize],
    meter: usize,
    cum: &[f64],
    n_mels: usize,
    n_frames: usize,
) -> Vec<Phrase> {
    let nb = beats.len();
    // Phrase parity: which alternate downbeats start 8-counts.
    let change = change_cue(beats, cum, n_mels, n_frames, meter.max(1));
    let bars_per_phrase = BEATS_PER_PHRASE / BEATS_PER_BAR;
    let parity = best_phase(downbeats.len(), bars_per_phrase, |j| change[downbeats[j]]);
    let first_start = downbeats
        .get(parity)
        .or(downbeats.first())
        .copied()
        .unwrap_or(0)
        .min(nb - 1);

    let mut starts = Vec::new();
    if first_start > 0 {
        starts.push(0);
    }
    starts.extend(
        downbeats
            .iter()
            .copied()
            .filter(|&d| d >= first_start)
            .step_by(bars_per_phrase),
    );
    starts
        .iter()
        .enumerate()
        .map(|(k, &s)| {
            let next = starts.get(k + 1).copied();
            let end_beat = next.unwrap_or(nb);
            let start_frame = beats[s];
            let end_frame = next.map_or(n_frames, |e| beats[e]);
            Phrase {
                first_beat: s,
                n_beats: end_beat - s,
                start_frame,
                end_frame,
                start_s: start_frame as f64 / FPS,
                end_s: end_frame as f64 / FPS,
                confidence: 0.0,
            }
        })
        .collect()
}

/// Phase in `0..period` with the largest mean of `score(i)` over `i ≡ phase (mod period)`.
fn best_phase(n: usize, period: usize, score: impl Fn(usize) -> Option<f64>) -> usize {
    let mut best = (0, f64::NEG_INFINITY);
    for p in 0..period.min(n) {
        let vals: Vec<f64> = (p..n).step_by(period).filter_map(&score).collect();
        if vals.is_empty() {
            continue;
        }
        let m = vals.iter().sum::<f64>() / vals.len() as f64;
        if m > best.1 {
            best = (p, m);
        }
    }
    best.0
}

fn zscore(v: &[Option<f64>]) -> Vec<Option<f64>> {
    let vals: Vec<f64> = v.iter().flatten().copied().collect();
    if vals.len() < 2 {
        return v.to_vec();
    }
    let mean = vals.iter().sum::<f64>() / vals.len() as f64;
    let sd = (vals.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / vals.len() as f64).sqrt();
    v.iter()
        .map(|x| x.map(|x| if sd > 0.0 { (x - mean) / sd } else { 0.0 }))
        .collect()
}

/// Bass onset at each beat: max over frames b-1..=b+1 of the mean rise of the low bands.
/// Uses the same 3-frame shift as the onset envelope, so it lines up with beat frames.
fn bass_cue(beats: &[usize], s: &[f64], n_mels: usize, n_frames: usize) -> Vec<Option<f64>> {
    let low = LOW_BANDS.min(n_mels);
    let rise = |t: usize| -> f64 {
        // onset frame t compares spectrogram frames t-2 and t-3.
        if t < 3 || t - 2 >= n_frames {
            return 0.0;
        }
        let (c, p) = (t - 2, t - 3);
        (0..low)
            .map(|f| (s[c * n_mels + f] - s[p * n_mels + f]).max(0.0))
            .sum::<f64>()
            / low as f64
    };
    beats
        .iter()
        .map(|&b| {
            let lo = b.saturating_sub(1);
            let hi = (b + 1).min(n_frames.saturating_sub(1));
            Some((lo..=hi).map(rise).fold(0.0, f64::max))
        })
        .collect()
}

/// Per-band running sums of the (floor-shifted) log-mel spectrogram, so that any
/// frame range's mean spectrum costs O(n_mels): `cum[t * n_mels + f] = Σ_{u<t} s[u, f]`.
fn cumulative(s: &[f64], n_mels: usize, n_frames: usize) -> Vec<f64> {
    let floor = s.iter().cloned().fold(f64::INFINITY, f64::min);
    let mut cum = vec![0f64; (n_frames + 1) * n_mels];
    for t in 0..n_frames {
        for f in 0..n_mels {
            cum[(t + 1) * n_mels + f] = cum[t * n_mels + f] + (s[t * n_mels + f] - floor);
        }
    }
    cum
}

/// Cosine distance between the mean spectra of the `w` beats before and after each beat;
/// `None` where the window runs off the beat grid.
fn change_cue(
    beats: &[usize],
    cum: &[f64],
    n_mels: usize,
    n_frames: usize,
    w: usize,
) -> Vec<Option<f64>> {
    let mean_spec = |a: usize, b: usize| -> Vec<f64> {
        let a = a.min(n_frames.saturating_sub(1));
        let b = b.min(n_frames).max(a + 1);
        (0..n_mels)
            .map(|f| (cum[b * n_mels + f] - cum[a * n_mels + f]) / (b - a) as f64)
            .collect()
    };
    (0..beats.len())
        .map(|i| {
            if i < w || i + w >= beats.len() {
                return None;
            }
            let before = mean_spec(beats[i - w], beats[i]);
            let after = mean_spec(beats[i], beats[i + w]);
            let dot: f64 = before.iter().zip(&after).map(|(a, b)| a * b).sum();
            let na = before.iter().map(|a| a * a).sum::<f64>().sqrt();
            let nb = after.iter().map(|a| a * a).sum::<f64>().sqrt();
            Some(if na > 0.0 && nb > 0.0 {
                1.0 - dot / (na * nb)
            } else {
                0.0
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn phrases_cover_the_beats_in_order() {
        let beats: Vec<usize> = (0..40).map(|i| 5 + 15 * i).collect();
        let n_frames = 620;
        let s = vec![-40.0; n_frames * 16];
        let (down, phrases) = bars_and_phrases(&beats, &s, 16, n_frames);
        assert!(!down.is_empty());
        assert!(down.windows(2).all(|w| w[1] - w[0] == 4));
        let total: usize = phrases.iter().map(|p| p.n_beats).sum();
        assert_eq!(total, beats.len());
        for w in phrases.windows(2) {
            assert_eq!(w[0].first_beat + w[0].n_beats, w[1].first_beat);
            assert_eq!(w[0].end_frame, w[1].start_frame);
        }
        assert_eq!(phrases.last().unwrap().end_frame, n_frames);
    }
}
