//! The rhythm the choreographer dances to: a continuous beat clock, the 8-count
//! segments moves are chosen for, and each segment's relative loudness.
//!
//! Built from a [`Song`]; everything downstream works in *beats*, so moves keyframed in
//! beats land on the tracked beats even when the tempo drifts.

use crate::ChoreoError;
use dancebot_music::{Song, BEATS_PER_PHRASE};

/// Tempo used when a song has too few beats to define one (silence, a lone note).
const FALLBACK_BPM: f64 = 100.0;
/// Segments shorter than this many beats are merged into their neighbour.
const MIN_SEGMENT_BEATS: f64 = 2.0;
/// Beats the tracker is less sure of than this (see `Song::beat_confidence`) are not
/// danced as tracked: the clock keeps a steady groove through them.
pub const DOUBTFUL_BEAT_CONFIDENCE: f64 = 0.2;

/// A stretch of beats danced with one move (an 8-count phrase, or the intro/outro).
#[derive(Debug, Clone, PartialEq)]
pub struct Segment {
    /// First beat (beat-clock units; integer-valued).
    pub start_beat: f64,
    /// Length in beats.
    pub n_beats: f64,
    /// Loudness relative to the rest of the song, 0 (quietest) ..= 1 (loudest).
    pub energy: f64,
}

/// Beat clock plus segments.
#[derive(Debug, Clone, PartialEq)]
pub struct Rhythm {
    pub duration_s: f64,
    /// Beat times (s), strictly increasing, at least two.
    beats_s: Vec<f64>,
    /// Median beat period (s), used to extrapolate the clock outside the tracked beats.
    period_s: f64,
    pub segments: Vec<Segment>,
}

impl Rhythm {
    /// Reads beats, phrases and energy from a song, checking them.
    pub fn from_song(song: &Song) -> Result<Rhythm, ChoreoError> {
        let name = || song.name.clone();
        if !(song.duration_s.is_finite() && song.duration_s > 0.0) {
            return Err(ChoreoError::Duration {
                song: name(),
                duration_s: song.duration_s,
            });
        }
        if let Some(i) = song.beat_times_s.iter().position(|t| !t.is_finite()) {
            return Err(ChoreoError::BeatTime {
                song: name(),
                beat: i,
            });
        }
        if let Some(i) = song.beat_times_s.windows(2).position(|w| w[1] <= w[0]) {
            return Err(ChoreoError::BeatOrder {
                song: name(),
                beat: i + 1,
                prev_s: song.beat_times_s[i],
                next_s: song.beat_times_s[i + 1],
            });
        }
        let phrase_starts: Vec<usize> = song.phrases.iter().map(|p| p.first_beat).collect();
        let energy: Vec<f64> = song.energy.iter().map(|&e| f64::from(e)).collect();
        if energy.iter().any(|e| !e.is_finite()) {
            return Err(ChoreoError::Energy { song: name() });
        }
        let beats = steady_through_doubt(&song.beat_times_s, &song.beat_confidence);
        Ok(Rhythm::new(
            song.duration_s,
            &beats,
            song.tempo_bpm,
            &phrase_starts,
            &energy,
        ))
    }

    /// From checked parts: beat times (s, increasing), a tempo to fall back on, the beat
    /// indices where phrases start, and a 30-fps loudness envelope.
    pub fn new(
        duration_s: f64,
        beat_times_s: &[f64],
        tempo_bpm: f64,
        phrase_starts: &[usize],
        energy_30fps: &[f64],
    ) -> Rhythm {
        let beats_s: Vec<f64> = if beat_times_s.len() >= 2 {
            beat_times_s.to_vec()
        } else {
            // Too few beats to dance to: lay a steady grid at the song's tempo.
            let bpm = if (40.0..=240.0).contains(&tempo_bpm) {
                tempo_bpm
            } else {
                FALLBACK_BPM
            };
            let p = 60.0 / bpm;
            let first = beat_times_s.first().copied().unwrap_or(0.0);
            let n = ((duration_s - first) / p).ceil().max(2.0) as usize;
            (0..n).map(|i| first + i as f64 * p).collect()
        };
        let mut periods: Vec<f64> = beats_s.windows(2).map(|w| w[1] - w[0]).collect();
        periods.sort_by(f64::total_cmp);
        let period_s = periods[periods.len() / 2];

        let mut r = Rhythm {
            duration_s,
            beats_s,
            period_s,
            segments: Vec::new(),
        };
        r.segments = r.make_segments(phrase_starts, energy_30fps);
        r
    }

    /// Median beat period, seconds.
    pub fn period_s(&self) -> f64 {
        self.period_s
    }

    /// Beat clock: time (s) → beats (0 at the first tracked beat), linear between tracked
    /// beats and extrapolated at the median period outside them.
    pub fn beat_at(&self, t_s: f64) -> f64 {
        let b = &self.beats_s;
        let n = b.len();
        if t_s <= b[0] {
            return (t_s - b[0]) / self.period_s;
        }
        if t_s >= b[n - 1] {
            return (n - 1) as f64 + (t_s - b[n - 1]) / self.period_s;
        }
        let i = b.partition_point(|&x| x <= t_s) - 1;
        i as f64 + (t_s - b[i]) / (b[i + 1] - b[i])
    }

    /// Inverse of [`Rhythm::beat_at`].
    pub fn time_at(&self, beat: f64) -> f64 {
        let b = &self.beats_s;
        let n = b.len();
        if beat <= 0.0 {
            return b[0] + beat * self.period_s;
        }
        if beat >= (n - 1) as f64 {
            return b[n - 1] + (beat - (n - 1) as f64) * self.period_s;
        }
        let i = beat.floor() as usize;
        b[i] + (beat - i as f64) * (b[i + 1] - b[i])
    }

    /// First and last beat-clock values of the song.
    pub fn beat_span(&self) -> (f64, f64) {
        (self.beat_at(0.0), self.beat_at(self.duration_s))
    }

    fn make_segments(&self, phrase_starts: &[usize], energy: &[f64]) -> Vec<Segment> {
        let (_, end) = self.beat_span();
        let n_tracked = self.beats_s.len();
        let mut starts: Vec<f64> = vec![0.0];
        starts.extend(
            phrase_starts
                .iter()
                .filter(|&&s| s < n_tracked)
                .map(|&s| s as f64),
        );
        starts.sort_by(f64::total_cmp);
        starts.dedup();
        // Between given starts, and after the last one, keep counting eights.
        let step = BEATS_PER_PHRASE as f64;
        let mut filled = Vec::with_capacity(starts.len());
        for (i, &s) in starts.iter().enumerate() {
            filled.push(s);
            let next = starts.get(i + 1).copied().unwrap_or(end);
            let mut x = s + step;
            while x + MIN_SEGMENT_BEATS <= next {
                filled.push(x);
                x += step;
            }
        }
        filled.dedup();
        let mut bounds: Vec<(f64, f64)> = Vec::new();
        for (i, &s) in filled.iter().enumerate() {
            let e = filled
                .get(i + 1)
                .copied()
                .unwrap_or(end.floor().max(s + 1.0));
            if e <= s {
                continue;
            }
            match bounds.last_mut() {
                // A short stretch joins the previous one...
                Some(prev) if e - s < MIN_SEGMENT_BEATS => prev.1 = e,
                _ => bounds.push((s, e)),
            }
        }
        // ...except a short pickup before the first phrase: the dancer waits in the
        // ready pose and starts on the phrase.
        if bounds.len() > 1 && bounds[0].1 - bounds[0].0 < MIN_SEGMENT_BEATS {
            bounds.remove(0);
        }
        let raw: Vec<f64> = bounds
            .iter()
            .map(|&(s, e)| self.mean_energy(energy, s, e))
            .collect();
        let lo = raw.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = raw.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        bounds
            .iter()
            .zip(&raw)
            .map(|(&(s, e), &r)| Segment {
                start_beat: s,
                n_beats: e - s,
                // A song of even loudness is danced at medium size throughout.
                energy: if hi - lo > 0.05 {
                    (r - lo) / (hi - lo)
                } else {
                    0.5
                },
            })
            .collect()
    }

    fn mean_energy(&self, energy: &[f64], start_beat: f64, end_beat: f64) -> f64 {
        let fps = dancebot_music::FPS;
        let a = (self.time_at(start_beat).max(0.0) * fps) as usize;
        let b = ((self.time_at(end_beat) * fps).ceil() as usize).min(energy.len());
        if a >= b {
            return 0.0;
        }
        energy[a..b].iter().sum::<f64>() / (b - a) as f64
    }
}

/// Beat times with every run of doubtful beats (confidence below
/// [`DOUBTFUL_BEAT_CONFIDENCE`]) between two confident ones moved onto the even grid
/// between those two: a steady groove instead of hits on beats that may not be there. The
/// number of beats (and so the phrases) stays; leading and trailing runs, with no confident
/// beat on one side, stay as tracked. Without confidences (or a mismatched count) the beats
/// are returned as they are.
pub fn steady_through_doubt(beats_s: &[f64], confidence: &[f64]) -> Vec<f64> {
    let mut out = beats_s.to_vec();
    if confidence.len() != beats_s.len() {
        return out;
    }
    let sure: Vec<usize> = (0..beats_s.len())
        .filter(|&i| confidence[i] >= DOUBTFUL_BEAT_CONFIDENCE)
        .collect();
    for w in sure.windows(2) {
        let (a, b) = (w[0], w[1]);
        for (i, t) in out.iter_mut().enumerate().take(b).skip(a + 1) {
            *t = beats_s[a] + (i - a) as f64 / (b - a) as f64 * (beats_s[b] - beats_s[a]);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn doubtful_beats_are_danced_on_a_steady_grid() {
        let mut beats = grid(120.0, 12, 0.5);
        // Beats 4 and 5 pulled off the grid; beat 9 too, but confidently.
        beats[4] += 0.12;
        beats[5] -= 0.1;
        beats[9] += 0.08;
        let mut conf = vec![0.9; 12];
        conf[4] = 0.1;
        conf[5] = 0.0;
        conf[0] = 0.05; // a doubtful first beat has no confident one before it
        let steady = steady_through_doubt(&beats, &conf);
        let want = grid(120.0, 12, 0.5);
        assert!((steady[4] - want[4]).abs() < 1e-12 && (steady[5] - want[5]).abs() < 1e-12);
        assert_eq!(steady[9], beats[9]);
        assert_eq!(steady[0], beats[0]);
        assert_eq!(steady.len(), beats.len());
        // No confidences: as tracked.
        assert_eq!(steady_through_doubt(&beats, &[]), beats);
        // The clock then puts beat 4 on the grid, not on the doubtful onset.
        let r = Rhythm::new(7.0, &steady, 120.0, &[0, 8], &[0.5; 210]);
        assert!((r.time_at(4.0) - want[4]).abs() < 1e-12);
    }

    #[test]
    fn a_song_with_a_doubtful_beat_keeps_the_groove() {
        let d = dancebot_music::demo::demo_song(120.0, 4);
        let mut song = Song::from_samples(&d.samples, d.sample_rate, "demo").unwrap();
        let (t9, t10, t11) = (
            song.beat_times_s[9],
            song.beat_times_s[10],
            song.beat_times_s[11],
        );
        song.beat_times_s[10] = t10 + 0.1;
        song.beat_confidence[10] = 0.9;
        let sure = Rhythm::from_song(&song).unwrap();
        assert!((sure.time_at(10.0) - (t10 + 0.1)).abs() < 1e-12);
        song.beat_confidence.fill(1.0);
        song.beat_confidence[10] = 0.0;
        let doubt = Rhythm::from_song(&song).unwrap();
        assert!((doubt.time_at(10.0) - 0.5 * (t9 + t11)).abs() < 1e-12);
    }

    fn grid(bpm: f64, n: usize, offset: f64) -> Vec<f64> {
        (0..n).map(|i| offset + i as f64 * 60.0 / bpm).collect()
    }

    #[test]
    fn beat_clock_round_trips_and_extrapolates() {
        let mut beats = grid(120.0, 20, 0.3);
        beats[10] += 0.05; // a little drift
        let r = Rhythm::new(12.0, &beats, 120.0, &[0, 8, 16], &[0.5; 360]);
        for &t in &[0.0, 0.2, 0.3, 1.7, 5.35, 9.99, 11.9] {
            assert!((r.time_at(r.beat_at(t)) - t).abs() < 1e-9, "t = {t}");
        }
        assert!((r.beat_at(0.3)).abs() < 1e-12);
        assert!((r.beat_at(beats[10]) - 10.0).abs() < 1e-12);
        assert!((r.beat_at(0.05) + 0.5).abs() < 1e-9);
    }

    #[test]
    fn segments_follow_phrases_and_cover_the_song() {
        let beats = grid(120.0, 40, 0.5);
        // Pickup of 2 beats, phrases from beat 2.
        let starts: Vec<usize> = (0..5).map(|i| 2 + 8 * i).collect();
        let mut energy = vec![0.2; 700];
        energy[400..].iter_mut().for_each(|e| *e = 0.9);
        let r = Rhythm::new(23.0, &beats, 120.0, &starts, &energy);
        let segs = &r.segments;
        assert_eq!(segs[0].start_beat, 0.0);
        assert_eq!(segs[0].n_beats, 2.0);
        assert_eq!(segs[1].start_beat, 2.0);
        assert_eq!(segs[2].start_beat, 10.0);
        // A one-beat pickup is not danced: the first move starts on the phrase.
        let r = Rhythm::new(23.0, &beats, 120.0, &[1, 9, 17], &energy);
        assert_eq!(r.segments[0].start_beat, 1.0);
        for w in segs.windows(2) {
            assert_eq!(w[0].start_beat + w[0].n_beats, w[1].start_beat);
        }
        let last = segs.last().unwrap();
        let (_, end) = r.beat_span();
        assert!(last.start_beat + last.n_beats >= end - 1.0);
        assert!(segs.iter().all(|s| s.n_beats >= MIN_SEGMENT_BEATS));
        // Louder second half gets the higher energy.
        assert!(segs.last().unwrap().energy > 0.9);
        assert!(segs[1].energy < 0.1);
    }

    #[test]
    fn too_few_beats_falls_back_to_a_grid() {
        let r = Rhythm::new(5.0, &[], 0.0, &[], &[]);
        assert!((r.period_s() - 0.6).abs() < 1e-12);
        assert!(!r.segments.is_empty());
        assert!(r.segments.iter().all(|s| s.energy == 0.5));
    }
}
