//! Stance-foot slip: how far a planted foot has moved since it touched down, or over the
//! last window of a long stance, and how fast it crept over the whole stance.

use std::collections::VecDeque;

/// Spacing of the positions kept for the window (s): a reference at most this much older
/// than the window.
const SAMPLE_S: f64 = 1.0;

/// A stance shorter than this tells no creep rate (min).
const CREEP_MIN_STANCE_MIN: f64 = 1.0;

/// One foot's stance, tick by tick.
#[derive(Debug, Clone)]
pub(crate) struct StanceSlip {
    window_s: f64,
    /// The sole centre over the last `window_s` of the stance, from its first floor contact
    /// on (time, x, y): the touch-down, then a sample a second.
    path: VecDeque<(f64, [f64; 2])>,
    /// The touch-down once it has left `path`, and the latest position.
    touch_down: Option<(f64, [f64; 2])>,
    last: Option<(f64, [f64; 2])>,
}

impl Default for StanceSlip {
    /// Slip over the whole stance.
    fn default() -> Self {
        StanceSlip::new(f64::INFINITY)
    }
}

impl StanceSlip {
    pub(crate) fn new(window_s: f64) -> StanceSlip {
        StanceSlip {
            window_s,
            path: VecDeque::new(),
            touch_down: None,
            last: None,
        }
    }

    /// A tick of the stance with the sole centre at `p` (world x, y; m): the slip vector
    /// from where the foot was `window_s` ago, or from its touch-down if that is later.
    /// Nothing counts before the foot's first floor contact (a foot that lands a little
    /// after its planned touch-down has not slipped on its way down).
    pub(crate) fn update(&mut self, t_s: f64, p: [f64; 2], on_floor: bool) -> [f64; 2] {
        if self.path.is_empty() {
            if on_floor {
                self.path.push_back((t_s, p));
                self.last = Some((t_s, p));
            }
            return [0.0; 2];
        }
        if self.path.back().is_some_and(|b| t_s - b.0 >= SAMPLE_S) {
            self.path.push_back((t_s, p));
        }
        // Keep as the reference the latest sample at least a window old.
        while self.path.len() > 1 && self.path[1].0 <= t_s - self.window_s {
            let dropped = self.path.pop_front();
            self.touch_down = self.touch_down.or(dropped);
        }
        self.last = Some((t_s, p));
        let from = self.path[0].1;
        [p[0] - from[0], p[1] - from[1]]
    }

    /// The stance ends: its creep rate (slip from touch-down per minute of stance, mm/min)
    /// when it lasted a minute or more.
    pub(crate) fn end(&mut self) -> Option<f64> {
        let first = self.touch_down.take().or(self.path.front().copied());
        self.path.clear();
        let ((t0, p0), (t1, p1)) = (first?, self.last.take()?);
        let minutes = (t1 - t0) / 60.0;
        (minutes >= CREEP_MIN_STANCE_MIN)
            .then(|| (p1[0] - p0[0]).hypot(p1[1] - p0[1]) * 1000.0 / minutes)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const TICK: f64 = 0.008;

    /// Runs a stance of `seconds` with the foot at `x(t)`; returns the worst slip (mm) and
    /// the creep rate.
    fn stance(window_s: f64, seconds: f64, x: impl Fn(f64) -> f64) -> (f64, Option<f64>) {
        let mut s = StanceSlip::new(window_s);
        let mut worst: f64 = 0.0;
        let n = (seconds / TICK) as usize;
        for k in 0..=n {
            let t = k as f64 * TICK;
            let v = s.update(t, [x(t), 0.0], true);
            worst = worst.max(v[0].hypot(v[1]) * 1000.0);
        }
        (worst, s.end())
    }

    #[test]
    fn a_short_stance_counts_from_its_touch_down() {
        // 3 mm out and back within 20 s: the worst is the far point, whatever the window.
        let x = |t: f64| 0.003 * (std::f64::consts::PI * t / 20.0).sin();
        for w in [300.0, f64::INFINITY] {
            let (worst, creep) = stance(w, 20.0, x);
            assert!((worst - 3.0).abs() < 0.01, "{worst}");
            assert_eq!(creep, None, "a 20-s stance tells no creep rate");
        }
    }

    #[test]
    fn a_long_creep_counts_over_the_window_and_its_rate_over_the_stance() {
        // 0.8 mm a minute for 10 minutes: 8 mm in all, 4 mm (+ at most a sample) per window.
        let x = |t: f64| 0.0008 * t / 60.0;
        let (worst, creep) = stance(300.0, 600.0, x);
        assert!((4.0..4.02).contains(&worst), "{worst}");
        assert!((creep.unwrap() - 0.8).abs() < 1e-6, "{creep:?}");
        let (whole, _) = stance(f64::INFINITY, 600.0, x);
        assert!((whole - 8.0).abs() < 0.01, "{whole}");
    }

    #[test]
    fn a_slide_late_in_a_long_stance_still_counts_in_full() {
        // Still for 8 minutes, then 6 mm in one second: the window does not hide it.
        let x = |t: f64| 0.006 * ((t - 480.0).clamp(0.0, 1.0));
        let (worst, creep) = stance(300.0, 600.0, x);
        assert!((worst - 6.0).abs() < 0.01, "{worst}");
        assert!((creep.unwrap() - 0.6).abs() < 1e-6);
    }

    #[test]
    fn nothing_counts_before_the_first_floor_contact() {
        let mut s = StanceSlip::new(300.0);
        assert_eq!(s.update(0.0, [0.0, 0.0], false), [0.0; 2]);
        assert_eq!(s.update(0.1, [0.004, 0.0], false), [0.0; 2]);
        assert_eq!(s.update(0.2, [0.005, 0.0], true), [0.0; 2]);
        let v = s.update(0.3, [0.006, 0.0], true);
        assert!((v[0] - 0.001).abs() < 1e-12);
        assert_eq!(s.end(), None);
        // A new stance starts afresh.
        assert_eq!(s.update(1.0, [0.1, 0.0], true), [0.0; 2]);
    }
}
