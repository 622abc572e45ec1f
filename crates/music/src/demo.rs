//! A short song the program synthesizes itself, so `dancebot dance --demo` needs no file.
//!
//! Drums (kick on 1 and 3, snare on 2 and 4, closed hi-hat on eighths), a bass line on the
//! chord roots and sustained chords, at a known tempo with a known beat grid: the beat
//! tracker can be checked against the grid it was built from.

use std::f32::consts::TAU;

/// The synthesized song and the grid it was built on.
#[derive(Debug, Clone)]
pub struct DemoSong {
    /// Mono samples in [-1, 1].
    pub samples: Vec<f32>,
    pub sample_rate: u32,
    pub tempo_bpm: f64,
    /// Time of every beat (s), the first at 0.
    pub beat_times: Vec<f64>,
    /// Time of every bar's first beat (s); 4 beats per bar.
    pub downbeat_times: Vec<f64>,
}

/// Chord progression, one chord per bar: root MIDI note and minor/major third.
const PROGRESSION: [(u8, bool); 4] = [(57, false), (53, true), (48, true), (55, true)]; // Am F C G

fn midi_hz(note: u8) -> f32 {
    440.0 * 2f32.powf((note as f32 - 69.0) / 12.0)
}

/// Deterministic white noise in [-1, 1] (xorshift), so the demo is identical on every
/// machine; the seed must not be 0.
pub struct Noise(pub u32);
impl Noise {
    pub fn sample(&mut self) -> f32 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 17;
        self.0 ^= self.0 << 5;
        (self.0 as f32 / u32::MAX as f32) * 2.0 - 1.0
    }
}

/// Synthesizes `bars` bars of 4/4 at `tempo_bpm` (sample rate 22 050 Hz).
pub fn demo_song(tempo_bpm: f64, bars: usize) -> DemoSong {
    let sr = 22_050u32;
    let beat = 60.0 / tempo_bpm;
    let n_beats = bars * 4;
    let len = ((n_beats as f64 * beat + 1.0) * sr as f64) as usize;
    let mut out = vec![0f32; len];
    let mut noise = Noise(0x9E37_79B9);
    let at = |t: f64| (t * sr as f64).round() as usize;

    for b in 0..n_beats {
        let t0 = b as f64 * beat;
        let start = at(t0);
        let beat_in_bar = b % 4;
        // Kick: a decaying sine sweeping 120 → 45 Hz.
        if beat_in_bar == 0 || beat_in_bar == 2 {
            let mut phase = 0f32;
            for i in 0..at(0.25).min(len - start) {
                let t = i as f32 / sr as f32;
                let f = 45.0 + 75.0 * (-t * 30.0).exp();
                phase += TAU * f / sr as f32;
                out[start + i] += 0.9 * phase.sin() * (-t * 12.0).exp();
            }
        }
        // Snare: noise burst plus a 190 Hz body.
        if beat_in_bar == 1 || beat_in_bar == 3 {
            for i in 0..at(0.18).min(len - start) {
                let t = i as f32 / sr as f32;
                let body = (TAU * 190.0 * t).sin() * (-t * 25.0).exp();
                out[start + i] += 0.5 * noise.sample() * (-t * 18.0).exp() + 0.3 * body;
            }
        }
        // Hi-hat on every eighth: short high-passed noise (first difference of noise).
        for half in 0..2 {
            let s = at(t0 + half as f64 * beat / 2.0);
            let mut prev = 0f32;
            for i in 0..at(0.04).min(len.saturating_sub(s)) {
                let t = i as f32 / sr as f32;
                let n = noise.sample();
                out[s + i] += 0.15 * (n - prev) * (-t * 90.0).exp();
                prev = n;
            }
        }
        // Bass: chord root an octave down, one note per beat, plucked envelope.
        let (root, major) = PROGRESSION[(b / 4) % PROGRESSION.len()];
        let f_bass = midi_hz(root - 12);
        for i in 0..at(beat * 0.9).min(len - start) {
            let t = i as f32 / sr as f32;
            let w = (TAU * f_bass * t).sin() + 0.3 * (TAU * 2.0 * f_bass * t).sin();
            out[start + i] += 0.25 * w * (-t * 4.0).exp();
        }
        // Chords: a sustained triad per bar, started on the downbeat.
        if beat_in_bar == 0 {
            let third = if major { 4 } else { 3 };
            let notes = [root, root + third, root + 7];
            for i in 0..at(beat * 4.0).min(len - start) {
                let t = i as f32 / sr as f32;
                let env = (t * 20.0).min(1.0) * (-t * 0.6).exp();
                let s: f32 = notes
                    .iter()
                    .map(|&n| (TAU * midi_hz(n + 12) * t).sin())
                    .sum();
                out[start + i] += 0.06 * s * env;
            }
        }
    }
    let peak = out.iter().fold(0f32, |m, v| m.max(v.abs())).max(1e-6);
    out.iter_mut().for_each(|v| *v *= 0.9 / peak);
    DemoSong {
        samples: out,
        sample_rate: sr,
        tempo_bpm,
        beat_times: (0..n_beats).map(|b| b as f64 * beat).collect(),
        downbeat_times: (0..bars).map(|b| (b * 4) as f64 * beat).collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grid_matches_tempo_and_length() {
        let s = demo_song(120.0, 8);
        assert_eq!(s.beat_times.len(), 32);
        assert_eq!(s.downbeat_times.len(), 8);
        assert!((s.beat_times[1] - 0.5).abs() < 1e-12);
        let dur = s.samples.len() as f64 / s.sample_rate as f64;
        assert!((dur - 17.0).abs() < 0.01, "duration {dur}");
        assert!(s
            .samples
            .iter()
            .all(|v| v.is_finite() && v.abs() <= 0.9 + 1e-6));
    }

    #[test]
    fn energy_peaks_on_the_beats() {
        // RMS in the 50 ms after each beat must exceed the RMS just before it: the drums hit
        // on the grid the function reports.
        let s = demo_song(100.0, 4);
        let sr = s.sample_rate as f64;
        let rms = |a: f64, b: f64| {
            let (i, j) = ((a * sr) as usize, (b * sr) as usize);
            (s.samples[i..j].iter().map(|v| v * v).sum::<f32>() / (j - i) as f32).sqrt()
        };
        for &t in &s.beat_times[1..] {
            assert!(
                rms(t, t + 0.05) > 1.5 * rms(t - 0.06, t - 0.01),
                "beat at {t}"
            );
        }
    }

    #[test]
    fn deterministic() {
        assert_eq!(demo_song(128.0, 2).samples, demo_song(128.0, 2).samples);
    }
}
