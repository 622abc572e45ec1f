//! The robot's contact plan inputs: the human's foot lifts re-detected with hysteresis
//! (kept only where [`RetargetOptions::steps`] is on), the human's feet heading and pelvis
//! height over the ground, low-passed.

use super::Clip;
use crate::options::RetargetOptions;
use crate::plan::{self, PlanKnobs, Swing};
use nalgebra::Vector2;

/// What the lower body plans its feet and base from.
pub(crate) struct ContactPlan {
    pub knobs: PlanKnobs,
    /// The lifts the robot copies (none unless steps are on).
    pub swings: Vec<Swing>,
    /// Lifts found in the human contacts.
    pub detected_steps: usize,
    /// The human's feet heading per frame (rad).
    pub psi_h: Vec<f64>,
    /// The human's pelvis height over the ground per frame (m).
    pub pelvis_h: Vec<f64>,
}

fn unit2(a: f64) -> Vector2<f64> {
    Vector2::new(a.cos(), a.sin())
}

pub(crate) fn plan(clip: &Clip, o: &RetargetOptions) -> ContactPlan {
    let (h, fps) = (&clip.h, clip.fps);
    let knobs = PlanKnobs {
        min_swing: clip.frames(o.min_swing_s).max(1),
        min_stance: clip.frames(o.min_stance_s),
        lead: clip.frames(o.weight_shift_s + o.dwell_s).max(1),
        lag: clip.frames(o.weight_shift_s + o.dwell_s).max(1),
        dwell: clip.frames(o.dwell_s),
    };
    let mut swings: Vec<Swing> = plan::detect_swings(h, &knobs);
    let detected_steps = swings.len();
    if !o.steps {
        swings.clear();
    }
    let psi_h: Vec<f64> = {
        let c: Vec<f64> = h
            .iter()
            .map(|f| (unit2(f.foot_yaw[0]) + unit2(f.foot_yaw[1])).x)
            .collect();
        let s: Vec<f64> = h
            .iter()
            .map(|f| (unit2(f.foot_yaw[0]) + unit2(f.foot_yaw[1])).y)
            .collect();
        let (c, s) = (plan::smooth(&c, 0.3 * fps), plan::smooth(&s, 0.3 * fps));
        c.iter().zip(&s).map(|(c, s)| s.atan2(*c)).collect()
    };
    let pelvis_h: Vec<f64> = plan::smooth(
        &h.iter()
            .map(|f| f.pelvis.z - clip.hm.ground_z)
            .collect::<Vec<_>>(),
        0.05 * fps,
    );
    ContactPlan {
        knobs,
        swings,
        detected_steps,
        psi_h,
        pelvis_h,
    }
}
