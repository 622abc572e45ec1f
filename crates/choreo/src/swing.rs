//! The path of a foot that leaves its place between two keys: lift, travel, land.
//!
//! A foot on the floor (or low in the air) first rises straight up, then travels to its
//! new place at a steady speed, and comes straight down onto it, flat. It speeds up only
//! while it rises and slows down only while it comes down, so it never creeps
//! sideways near the floor: a foot that is low and slow is standing, to a contact
//! detector as to a robot, and it must not slide then. The step is taken late in the key
//! interval (the foot stays planted until it must go) and lands on the key's beat.

use crate::pose::Foot;

/// Lowest clearance of a step (m).
const MIN_CLEARANCE: f64 = 0.04;
/// A foot in the air this high (m) travels without rising first; lower, it rises
/// [`LIFT_FIRST`] before it travels and lands onto a target in the air from as high.
const CLEAR_HEIGHT: f64 = 0.12;
const LIFT_FIRST: f64 = 0.04;
/// Travel speed of a swing that has time to spare (m/s); faster where the keys are close.
const SWING_SPEED: f64 = 0.6;
/// Shortest swing (s) where the keys leave time for it: shorter lifts are not copied by
/// the retargeter (its `min_swing_s` is 0.25 s).
const MIN_SWING_S: f64 = 0.3;
/// Radius of the rounded corners between rising, travelling and landing (m).
const CORNER_RADIUS: f64 = 0.02;
/// Share of a vertical leg (less its corner) the foot speeds up or slows down over, at
/// most [`MAX_RAMP`] metres.
const RAMP_SHARE: f64 = 0.6;
const MAX_RAMP: f64 = 0.03;
/// Ankle-to-toe reach on the floor (m): a turn of the foot moves its toes this far per
/// radian, which counts as travel. A swing that mostly turns (its ankle travels less
/// than half as far as its toes) turns clear of the floor, at [`CLEAR_HEIGHT`]: with the
/// ankle still, only the height tells a turning foot from a pivot on the floor.
const TOE_REACH: f64 = 0.12;
/// Samples per rounded corner.
const CORNER_SAMPLES: usize = 8;

/// One swing: the foot's path in the vertical plane through its start and end (horizontal
/// metres along the travel, height of the ankle above standing), timed.
#[derive(Debug, Clone)]
pub struct Swing {
    /// Path points and the arc length at each.
    pts: Vec<(f64, f64)>,
    arc: Vec<f64>,
    /// Horizontal length of the travel (m; turns counted at the toes).
    travel: f64,
    /// Duration (s), cruise speed (m/s), and the distances of speeding up and slowing down.
    pub duration_s: f64,
    speed: f64,
    ramp_up: f64,
    ramp_down: f64,
}

impl Swing {
    /// The swing from `a` to `b` (different places) with step clearance `clearance`,
    /// fitting in `interval_s` seconds.
    pub fn new(a: &Foot, b: &Foot, clearance: f64, interval_s: f64) -> Swing {
        let dist = ((b.dx - a.dx).powi(2) + (b.dz - a.dz).powi(2)).sqrt();
        let travel = dist.max(TOE_REACH * (b.yaw - a.yaw).abs());
        let c = if dist < 0.5 * travel {
            clearance.max(CLEAR_HEIGHT)
        } else {
            clearance.max(MIN_CLEARANCE)
        };
        let top = |lift: f64| {
            if lift >= CLEAR_HEIGHT {
                lift
            } else {
                c.max(lift + LIFT_FIRST)
            }
        };
        // Between two low ends the foot travels level, at the higher of their tops (no
        // rise and fall within the travel, which at speed looks like standing still).
        let (y1, y2) = match (top(a.lift), top(b.lift)) {
            (y1, y2) if a.lift < CLEAR_HEIGHT && b.lift < CLEAR_HEIGHT => (y1.max(y2), y1.max(y2)),
            tops => tops,
        };
        let mut corners: Vec<(f64, f64)> = vec![(0.0, a.lift)];
        for p in [(0.0, y1), (travel, y2), (travel, b.lift)] {
            let last = corners[corners.len() - 1];
            if (p.0 - last.0).hypot(p.1 - last.1) > 1e-9 {
                corners.push(p);
            }
        }
        let pts = rounded(&corners);
        let mut arc = Vec::with_capacity(pts.len());
        let mut total = 0.0;
        for (i, p) in pts.iter().enumerate() {
            if i > 0 {
                let q = pts[i - 1];
                total += (p.0 - q.0).hypot(p.1 - q.1);
            }
            arc.push(total);
        }
        // Speed up over the rise (vertical) when there is one, else over a short stretch
        // of the travel (a foot that is clear of the floor).
        let leg = |from: usize, to: usize| {
            let (p, q) = (corners[from], corners[to]);
            let vertical = (p.0 - q.0).abs() < 1e-9;
            let len = (p.0 - q.0).hypot(p.1 - q.1);
            if vertical {
                (RAMP_SHARE * (len - corner_radius(&corners, to)).max(0.5 * len)).min(MAX_RAMP)
            } else {
                MAX_RAMP.min(total / 3.0)
            }
        };
        // `a` and `b` are different places, so the path has a travel leg.
        let n = corners.len();
        let (ramp_up, ramp_down) = {
            let (ramp_up, ramp_down) = (leg(0, 1), leg(n - 1, n - 2));
            let k = ((0.9 * total) / (ramp_up + ramp_down).max(1e-12)).min(1.0);
            (ramp_up * k, ramp_down * k)
        };
        let effort = total + ramp_up + ramp_down;
        let duration_s = (effort / SWING_SPEED)
            .max(MIN_SWING_S)
            .min(interval_s.max(1e-6));
        Swing {
            pts,
            arc,
            travel,
            duration_s,
            speed: effort / duration_s,
            ramp_up,
            ramp_down,
        }
    }

    /// Travel progress (0..=1, for the foot's place and heading) and ankle lift at `t`
    /// seconds into the swing.
    pub fn at(&self, t: f64) -> (f64, f64) {
        let total = *self.arc.last().expect("a path has points");
        let (v, t) = (self.speed, t.clamp(0.0, self.duration_s));
        let (t_up, t_down) = (2.0 * self.ramp_up / v, 2.0 * self.ramp_down / v);
        // ∫ smoothstep: the speed rises and falls as a smoothstep.
        let ramp = |x: f64| x.powi(3) - 0.5 * x.powi(4);
        let s = if t < t_up {
            v * t_up * ramp(t / t_up)
        } else if t > self.duration_s - t_down {
            total - v * t_down * ramp((self.duration_s - t) / t_down)
        } else {
            self.ramp_up + v * (t - t_up)
        }
        .clamp(0.0, total);
        let i = self
            .arc
            .partition_point(|&x| x <= s)
            .clamp(1, self.arc.len() - 1);
        let (a0, a1) = (self.arc[i - 1], self.arc[i]);
        let w = if a1 > a0 { (s - a0) / (a1 - a0) } else { 1.0 };
        let (p, q) = (self.pts[i - 1], self.pts[i]);
        let h = p.0 + (q.0 - p.0) * w;
        let y = p.1 + (q.1 - p.1) * w;
        let progress = if self.travel > 1e-12 {
            (h / self.travel).clamp(0.0, 1.0)
        } else {
            1.0
        };
        (progress, y)
    }
}

/// Radius of the rounding at interior corner `k`.
fn corner_radius(c: &[(f64, f64)], k: usize) -> f64 {
    if k == 0 || k + 1 >= c.len() {
        return 0.0;
    }
    let len = |p: (f64, f64), q: (f64, f64)| (p.0 - q.0).hypot(p.1 - q.1);
    CORNER_RADIUS
        .min(0.45 * len(c[k - 1], c[k]))
        .min(0.45 * len(c[k], c[k + 1]))
}

/// The polyline through `c` with its interior corners rounded (quadratic Bézier arcs),
/// as points.
fn rounded(c: &[(f64, f64)]) -> Vec<(f64, f64)> {
    let lerp =
        |p: (f64, f64), q: (f64, f64), w: f64| (p.0 + (q.0 - p.0) * w, p.1 + (q.1 - p.1) * w);
    let toward = |p: (f64, f64), q: (f64, f64), r: f64| {
        let len = (q.0 - p.0).hypot(q.1 - p.1);
        lerp(p, q, if len > 0.0 { r / len } else { 0.0 })
    };
    let mut out = vec![c[0]];
    for k in 1..c.len() {
        let r = corner_radius(c, k);
        if r <= 0.0 {
            out.push(c[k]);
            continue;
        }
        let (p, q) = (toward(c[k], c[k - 1], r), toward(c[k], c[k + 1], r));
        for j in 0..=CORNER_SAMPLES {
            let w = j as f64 / CORNER_SAMPLES as f64;
            out.push(lerp(lerp(p, c[k], w), lerp(c[k], q, w), w));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn path(sw: &Swing, fps: f64) -> Vec<(f64, f64)> {
        let n = (sw.duration_s * fps).ceil() as usize;
        (0..=n).map(|k| sw.at(k as f64 / fps)).collect()
    }

    #[test]
    fn a_step_lifts_travels_and_lands_at_its_target() {
        let a = Foot::at(0.0, 0.0);
        let b = Foot::at(0.05, 0.15).turned(0.3);
        let sw = Swing::new(&a, &b, 0.06, 0.5);
        assert!(sw.duration_s >= MIN_SWING_S && sw.duration_s <= 0.5);
        assert_eq!(sw.at(0.0), (0.0, 0.0));
        let (p, y) = sw.at(sw.duration_s);
        assert!((p - 1.0).abs() < 1e-12 && y.abs() < 1e-12);
        let pts = path(&sw, 300.0);
        let top = pts.iter().map(|p| p.1).fold(0.0, f64::max);
        assert!((top - 0.06).abs() < 1e-9, "{top}");
        // Travel only once the foot is clear of the floor: no progress below 2 cm.
        for &(p, y) in &pts {
            if y < 0.02 {
                assert!(
                    !(1e-3..=1.0 - 1e-3).contains(&p),
                    "progress {p} at lift {y}"
                );
            }
        }
        // Monotonic progress.
        assert!(pts.windows(2).all(|w| w[1].0 >= w[0].0 - 1e-12));
    }

    #[test]
    fn a_foot_near_the_floor_moves_sideways_only_fast() {
        // Every swing the vocabulary uses, and a few odd ones: wherever the foot is low
        // and slow (what a contact detector calls standing) it does not travel.
        let cases = [
            (Foot::at(0.0, 0.0), Foot::at(0.0, 0.15), 0.5),
            (Foot::at(0.0, 0.0), Foot::at(0.07, 0.0), 0.25),
            (Foot::at(0.0, 0.0), Foot::at(0.0, 0.03).lifted(0.06), 0.5),
            (Foot::at(0.0, 0.03).lifted(0.06), Foot::at(0.0, 0.0), 2.0),
            (Foot::at(0.0, 0.0), Foot::at(0.0, 0.42).lifted(0.38), 0.5),
            (Foot::at(0.0, 0.32).lifted(0.2), Foot::at(0.0, -0.14), 0.5),
            (Foot::at(0.0, 0.0), Foot::at(0.05, 0.05).turned(0.7), 1.0),
            (Foot::at(0.0, 0.0), Foot::at(0.0, 0.0).turned(0.5), 0.5),
        ];
        let fps = 30.0;
        for (a, b, interval) in cases {
            for clearance in [0.04, 0.08, 0.12] {
                let sw = Swing::new(&a, &b, clearance, interval);
                let dist = ((b.dx - a.dx).powi(2) + (b.dz - a.dz).powi(2)).sqrt();
                let pts = path(&sw, fps);
                for w in pts.windows(2) {
                    let dh = (w[1].0 - w[0].0) * dist;
                    let dy = w[1].1 - w[0].1;
                    let speed = dh.hypot(dy) * fps;
                    if speed < 0.3 && w[0].1.min(w[1].1) < 0.1 {
                        assert!(dh.abs() < 1e-3, "{a:?} -> {b:?}: {dh} m at {speed} m/s");
                        // Nor does it turn there (its toes would slide).
                        let turn = (w[1].0 - w[0].0) * (b.yaw - a.yaw);
                        assert!(turn.abs() < 1e-3, "{a:?} -> {b:?}: turns {turn} rad");
                    }
                }
            }
        }
    }
}
