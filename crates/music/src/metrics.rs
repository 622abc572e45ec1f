//! Beat metrics: mir_eval's beat F-measure and GCDance's beat alignment score (BAS).

/// mir_eval's default: beats before 5 s are ignored by `mir_eval.beat.evaluate`.
pub const MIR_EVAL_MIN_BEAT_TIME_S: f64 = 5.0;
/// mir_eval's F-measure tolerance window, seconds.
pub const F_MEASURE_WINDOW_S: f64 = 0.07;

/// `mir_eval.beat.trim_beats`: keep beats at or after `min_beat_time_s`.
pub fn trim_beats(beats: &[f64], min_beat_time_s: f64) -> Vec<f64> {
    beats
        .iter()
        .copied()
        .filter(|&b| b >= min_beat_time_s)
        .collect()
}

/// Size of a maximum one-to-one matching of reference and estimated events within
/// `window` seconds (`mir_eval.util.match_events`; same hit test as its fast path:
/// `est - window <= ref <= est + window`).
pub fn match_events(reference: &[f64], estimated: &[f64], window: f64) -> usize {
    let mut ref_sorted: Vec<(f64, usize)> =
        reference.iter().enumerate().map(|(i, &r)| (r, i)).collect();
    ref_sorted.sort_by(|a, b| a.0.total_cmp(&b.0));
    // Adjacency: est j -> reference indices in its window.
    let adj: Vec<Vec<usize>> = estimated
        .iter()
        .map(|&e| {
            let lo = e - window;
            let hi = e + window;
            let start = ref_sorted.partition_point(|r| r.0 < lo);
            let end = ref_sorted.partition_point(|r| r.0 <= hi);
            ref_sorted[start..end].iter().map(|r| r.1).collect()
        })
        .collect();
    // Kuhn's augmenting paths; any maximum matching has the same size.
    let mut owner: Vec<Option<usize>> = vec![None; reference.len()];
    fn augment(
        j: usize,
        adj: &[Vec<usize>],
        seen: &mut [bool],
        owner: &mut [Option<usize>],
    ) -> bool {
        for &r in &adj[j] {
            if seen[r] {
                continue;
            }
            seen[r] = true;
            if owner[r].is_none_or(|o| augment(o, adj, seen, owner)) {
                owner[r] = Some(j);
                return true;
            }
        }
        false
    }
    let mut matched = 0;
    let mut seen = vec![false; reference.len()];
    for j in 0..estimated.len() {
        seen.fill(false);
        if augment(j, &adj, &mut seen, &mut owner) {
            matched += 1;
        }
    }
    matched
}

/// `mir_eval.beat.f_measure(reference, estimated, 0.07)` on beats as given (no trimming;
/// call [`trim_beats`] first to reproduce `mir_eval.beat.evaluate`). 0 when either is empty.
pub fn beat_f_measure(reference: &[f64], estimated: &[f64], window_s: f64) -> f64 {
    if reference.is_empty() || estimated.is_empty() {
        return 0.0;
    }
    let m = match_events(reference, estimated, window_s) as f64;
    let precision = m / estimated.len() as f64;
    let recall = m / reference.len() as f64;
    if precision + recall == 0.0 {
        0.0
    } else {
        2.0 * precision * recall / (precision + recall)
    }
}

/// What `mir_eval.beat.evaluate` reports as "F-measure": both lists trimmed at 5 s, window
/// 70 ms.
pub fn mir_eval_f_measure(reference: &[f64], estimated: &[f64]) -> f64 {
    beat_f_measure(
        &trim_beats(reference, MIR_EVAL_MIN_BEAT_TIME_S),
        &trim_beats(estimated, MIR_EVAL_MIN_BEAT_TIME_S),
        F_MEASURE_WINDOW_S,
    )
}

/// mir_eval's continuity thresholds (phase and period), fractions of the annotated interval.
pub const CONTINUITY_THRESHOLD: f64 = 0.175;

/// mir_eval's continuity-based scores (Hainsworth; Klapuri et al.): `(CMLc, CMLt, AMLc,
/// AMLt)`. CML: correct metrical level; AML: any of the annotated, off-beat, double and
/// both half-tempo variations of the reference. "c" is the longest run of correct beats,
/// "t" all correct beats, both over `max(#ref, #est)`.
///
/// Port of `mir_eval.beat.continuity` (mir_eval 0.8, same loop, same tie-breaks: the
/// nearest reference is numpy's first argmin) on beats as given; trim both at 5 s first
/// (see [`trim_beats`]) to reproduce `mir_eval.beat.evaluate`. All zero when either list
/// has fewer than two beats.
pub fn continuity(reference: &[f64], estimated: &[f64]) -> (f64, f64, f64, f64) {
    if reference.len() < 2 || estimated.len() < 2 {
        return (0.0, 0.0, 0.0, 0.0);
    }
    let mut cont = Vec::with_capacity(5);
    let mut tot = Vec::with_capacity(5);
    for r in reference_variations(reference) {
        let (c, t) = continuity_one(&r, estimated, CONTINUITY_THRESHOLD, CONTINUITY_THRESHOLD);
        cont.push(c);
        tot.push(t);
    }
    let max = |v: &[f64]| v.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    (cont[0], tot[0], max(&cont), max(&tot))
}

/// `_get_reference_beat_variations`: as annotated, off-beat, double, half (odd), half (even).
fn reference_variations(r: &[f64]) -> Vec<Vec<f64>> {
    let n = r.len();
    // np.interp(arange(0, n - 0.5, 0.5), arange(n), r): 2n - 1 points.
    let double: Vec<f64> = (0..2 * n - 1)
        .map(|i| {
            if i % 2 == 0 {
                r[i / 2]
            } else {
                let a = r[i / 2];
                let b = r[i / 2 + 1];
                a + 0.5 * (b - a)
            }
        })
        .collect();
    vec![
        r.to_vec(),
        double.iter().skip(1).step_by(2).copied().collect(),
        double,
        r.iter().step_by(2).copied().collect(),
        r.iter().skip(1).step_by(2).copied().collect(),
    ]
}

/// num / den, with mir_eval's special cases for a zero reference interval: 0/0 gives
/// `zero_by_zero`, x/0 infinity.
fn ratio_or(num: f64, den: f64, zero_by_zero: f64) -> f64 {
    if den != 0.0 {
        num / den
    } else if num == 0.0 {
        zero_by_zero
    } else {
        f64::INFINITY
    }
}

fn continuity_one(r: &[f64], e: &[f64], phase_thr: f64, period_thr: f64) -> (f64, f64) {
    let n_ann = r.len().max(e.len());
    let mut used = vec![false; r.len()];
    let mut success = vec![false; n_ann];
    for m in 0..e.len() {
        // First index of the minimum |e[m] - r| (np.argmin).
        let (nearest, min_diff) =
            r.iter()
                .enumerate()
                .fold((0usize, f64::INFINITY), |a, (i, &v)| {
                    let d = (e[m] - v).abs();
                    if d < a.1 {
                        (i, d)
                    } else {
                        a
                    }
                });
        if used[nearest] {
            continue;
        }
        let ok = if m == 0 || nearest == 0 {
            let ref_iv = if nearest + 1 < r.len() {
                r[nearest + 1] - r[nearest]
            } else {
                r[nearest] - r[nearest - 1]
            };
            let phase = ratio_or(min_diff, ref_iv, 1.0).abs();
            let est_iv = if m + 1 < e.len() {
                e[m + 1] - e[m]
            } else {
                e[m] - e[m - 1]
            };
            let period = (1.0 - ratio_or(est_iv, ref_iv, 1.0)).abs();
            phase < phase_thr && period < period_thr
        } else {
            let ref_iv = r[nearest] - r[nearest - 1];
            let phase = (min_diff / ref_iv).abs();
            let est_iv = e[m] - e[m - 1];
            let period = (1.0 - est_iv / ref_iv).abs();
            phase < phase_thr && period < period_thr
        };
        if ok {
            used[nearest] = true;
            success[m] = true;
        }
    }
    // Longest run of successes, and their total, over n_ann.
    let mut longest = 0usize;
    let mut run = 0usize;
    for &s in &success {
        if s {
            run += 1;
            longest = longest.max(run);
        } else {
            run = 0;
        }
    }
    let total = success.iter().filter(|&&s| s).count();
    (longest as f64 / n_ann as f64, total as f64 / n_ann as f64)
}

/// GCDance/Bailando beat alignment score (spec §7): for every music beat, the Gaussian
/// (σ = 3 frames) of its distance to the nearest motion beat, averaged over music beats.
/// Both are frame indices at 30 fps. `None` when either list is empty (the official code
/// divides by zero / takes the min of an empty array there).
pub fn beat_alignment_score(music_beats: &[usize], motion_beats: &[usize]) -> Option<f64> {
    if music_beats.is_empty() || motion_beats.is_empty() {
        return None;
    }
    let total: f64 = music_beats
        .iter()
        .map(|&b| {
            let d2 = motion_beats
                .iter()
                .map(|&m| (m as f64 - b as f64).powi(2))
                .fold(f64::INFINITY, f64::min);
            (-d2 / 2.0 / 9.0).exp()
        })
        .sum();
    Some(total / music_beats.len() as f64)
}

/// Fraction of `reference` frames that have an `estimated` frame within ±`tol` frames.
pub fn fraction_within(reference: &[usize], estimated: &[usize], tol: usize) -> f64 {
    if reference.is_empty() {
        return if estimated.is_empty() { 1.0 } else { 0.0 };
    }
    let hits = reference
        .iter()
        .filter(|&&r| estimated.iter().any(|&e| e.abs_diff(r) <= tol))
        .count();
    hits as f64 / reference.len() as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn f_measure_counts_one_to_one_matches() {
        let r = [1.0, 2.0, 3.0];
        assert_eq!(beat_f_measure(&r, &r, 0.07), 1.0);
        // Two estimates near one reference beat match only once.
        let e = [1.0, 1.01];
        let f = beat_f_measure(&[1.0], &e, 0.07);
        assert!((f - 2.0 * 0.5 / 1.5).abs() < 1e-12);
        assert_eq!(beat_f_measure(&r, &[], 0.07), 0.0);
        assert_eq!(beat_f_measure(&r, &[1.2, 2.2], 0.07), 0.0);
    }

    #[test]
    fn bas_is_one_for_aligned_beats_and_decays_with_distance() {
        assert_eq!(beat_alignment_score(&[10, 20], &[10, 20, 30]), Some(1.0));
        let b = beat_alignment_score(&[10], &[13]).unwrap();
        assert!((b - (-0.5f64).exp()).abs() < 1e-15);
        assert_eq!(beat_alignment_score(&[], &[1]), None);
    }
}
