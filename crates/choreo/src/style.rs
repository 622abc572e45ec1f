//! Per-genre style: which moves a genre draws from (its mix) and how it dances them.

use dancebot_motion::genre::Genre;

/// How a genre dances: sizes, timing feel and stance.
#[derive(Debug, Clone, PartialEq)]
pub struct Style {
    /// `(move name, weight)`: the genre's move mix.
    pub mix: &'static [(&'static str, f64)],
    /// Upper-body size multiplier about neutral.
    pub size: f64,
    /// Baseline knee bend: pelvis lowered this much (m).
    pub stance_drop: f64,
    /// Per-beat bounce depth of the pelvis (m).
    pub bounce: f64,
    /// Bounce down on the beat (street "down" feel) rather than up on it.
    pub bounce_down_on_beat: bool,
    /// 0 = smooth flowing transitions, 1 = sharp hits that dwell on each key.
    pub sharpness: f64,
    /// Swing-foot clearance for a step (m).
    pub step_height: f64,
    /// Finger curl (rad per finger joint).
    pub finger_curl: f64,
    /// Above this tempo a move beat lasts two music beats (half-time feel).
    pub half_time_above_bpm: f64,
    /// The genre's carriage, added to every pose: torso [bend forward, twist, lean]
    /// and arm elevation (rad). Street dancers sit forward into the groove, classical
    /// dancers lift the chest and carry the arms higher.
    pub posture: [f64; 3],
    pub arm_lift: f64,
}

const STREET_HALF: f64 = 165.0;
const CLASSICAL_HALF: f64 = 115.0;
const FOLK_HALF: f64 = 140.0;

/// The style of a genre. Every genre has its own mix (checked by a test).
pub fn style(g: Genre) -> Style {
    match g {
        Genre::Popping => Style {
            mix: &[
                ("pop_hits", 3.0),
                ("arm_wave", 2.0),
                ("groove_bounce", 1.0),
                ("body_roll", 1.0),
            ],
            size: 1.0,
            stance_drop: 0.04,
            bounce: 0.02,
            bounce_down_on_beat: true,
            sharpness: 1.0,
            step_height: 0.08,
            finger_curl: 0.3,
            half_time_above_bpm: STREET_HALF,
            posture: [0.06, 0.0, 0.0],
            arm_lift: -0.05,
        },
        Genre::Locking => Style {
            mix: &[
                ("lock_point", 3.0),
                ("kick_ball_change", 1.5),
                ("side_tap", 1.0),
                ("groove_bounce", 1.0),
            ],
            size: 1.05,
            stance_drop: 0.05,
            bounce: 0.035,
            bounce_down_on_beat: true,
            sharpness: 0.9,
            step_height: 0.1,
            finger_curl: 0.6,
            half_time_above_bpm: STREET_HALF,
            posture: [0.1, 0.0, 0.0],
            arm_lift: 0.0,
        },
        Genre::Breaking => Style {
            mix: &[
                ("toprock", 3.0),
                ("running_man", 1.5),
                ("kick_ball_change", 1.0),
                ("groove_bounce", 0.7),
            ],
            size: 1.0,
            stance_drop: 0.07,
            bounce: 0.03,
            bounce_down_on_beat: true,
            sharpness: 0.7,
            step_height: 0.12,
            finger_curl: 0.5,
            half_time_above_bpm: STREET_HALF,
            posture: [0.14, 0.0, 0.0],
            arm_lift: -0.1,
        },
        Genre::Hiphop => Style {
            mix: &[
                ("groove_bounce", 2.5),
                ("side_tap", 1.5),
                ("running_man", 1.0),
                ("body_roll", 1.0),
            ],
            size: 1.0,
            stance_drop: 0.06,
            bounce: 0.05,
            bounce_down_on_beat: true,
            sharpness: 0.6,
            step_height: 0.09,
            finger_curl: 0.5,
            half_time_above_bpm: STREET_HALF,
            posture: [0.12, 0.0, 0.0],
            arm_lift: -0.1,
        },
        Genre::Urban => Style {
            mix: &[
                ("side_tap", 2.0),
                ("body_roll", 1.5),
                ("arm_wave", 1.0),
                ("jazz_kick", 0.5),
                ("pop_hits", 0.5),
            ],
            size: 1.0,
            stance_drop: 0.05,
            bounce: 0.03,
            bounce_down_on_beat: true,
            sharpness: 0.6,
            step_height: 0.09,
            finger_curl: 0.4,
            half_time_above_bpm: STREET_HALF,
            posture: [0.08, 0.0, 0.0],
            arm_lift: 0.0,
        },
        Genre::Korean => Style {
            mix: &[
                ("kpop_arms", 3.0),
                ("side_tap", 1.5),
                ("jazz_kick", 1.0),
                ("groove_bounce", 1.0),
            ],
            size: 1.0,
            stance_drop: 0.03,
            bounce: 0.025,
            bounce_down_on_beat: false,
            sharpness: 0.85,
            step_height: 0.08,
            finger_curl: 0.2,
            half_time_above_bpm: STREET_HALF,
            posture: [0.03, 0.0, 0.0],
            arm_lift: 0.05,
        },
        Genre::Choreography => Style {
            mix: &[
                ("body_roll", 2.0),
                ("arm_wave", 1.5),
                ("jazz_kick", 1.0),
                ("kpop_arms", 1.0),
                ("bow_lunge", 0.5),
            ],
            size: 1.1,
            stance_drop: 0.04,
            bounce: 0.01,
            bounce_down_on_beat: false,
            sharpness: 0.3,
            step_height: 0.1,
            finger_curl: 0.15,
            half_time_above_bpm: 140.0,
            posture: [0.0, 0.0, 0.0],
            arm_lift: 0.1,
        },
        Genre::Jazz => Style {
            mix: &[
                ("jazz_kick", 3.0),
                ("kick_ball_change", 1.5),
                ("side_tap", 1.0),
                ("body_roll", 1.0),
            ],
            size: 1.15,
            stance_drop: 0.03,
            bounce: 0.015,
            bounce_down_on_beat: false,
            sharpness: 0.75,
            step_height: 0.1,
            finger_curl: 0.0,
            half_time_above_bpm: STREET_HALF,
            posture: [-0.03, 0.0, 0.0],
            arm_lift: 0.12,
        },
        Genre::ShenYun => Style {
            mix: &[
                ("cloud_hands", 2.0),
                ("sleeve_toss", 1.5),
                ("bow_lunge", 1.5),
                ("tiptoe_run", 1.0),
                ("fan_open", 1.0),
            ],
            size: 1.05,
            stance_drop: 0.03,
            bounce: 0.0,
            bounce_down_on_beat: false,
            sharpness: 0.0,
            step_height: 0.07,
            finger_curl: 0.25,
            half_time_above_bpm: CLASSICAL_HALF,
            posture: [-0.06, 0.0, 0.0],
            arm_lift: 0.15,
        },
        Genre::HanTang => Style {
            mix: &[
                ("sleeve_toss", 3.0),
                ("cloud_hands", 1.5),
                ("orchid_twist", 1.5),
                ("tiptoe_run", 1.0),
            ],
            size: 1.0,
            stance_drop: 0.03,
            bounce: 0.0,
            bounce_down_on_beat: false,
            sharpness: 0.1,
            step_height: 0.06,
            finger_curl: 0.3,
            half_time_above_bpm: CLASSICAL_HALF,
            posture: [-0.04, 0.0, 0.0],
            arm_lift: 0.2,
        },
        Genre::Kun => Style {
            mix: &[
                ("orchid_twist", 3.0),
                ("cloud_hands", 2.0),
                ("tiptoe_run", 1.0),
            ],
            size: 0.75,
            stance_drop: 0.05,
            bounce: 0.0,
            bounce_down_on_beat: false,
            sharpness: 0.0,
            step_height: 0.05,
            finger_curl: 0.35,
            half_time_above_bpm: 100.0,
            posture: [0.02, 0.0, 0.0],
            arm_lift: 0.1,
        },
        Genre::Chinese => Style {
            mix: &[
                ("fan_open", 3.0),
                ("tiptoe_run", 1.5),
                ("bow_lunge", 1.0),
                ("lusheng_sway", 1.0),
            ],
            size: 1.0,
            stance_drop: 0.04,
            bounce: 0.01,
            bounce_down_on_beat: false,
            sharpness: 0.2,
            step_height: 0.07,
            finger_curl: 0.2,
            half_time_above_bpm: CLASSICAL_HALF,
            posture: [-0.05, 0.0, 0.0],
            arm_lift: 0.12,
        },
        Genre::DunHuang => Style {
            mix: &[
                ("flying_apsara", 3.0),
                ("orchid_twist", 1.5),
                ("bow_lunge", 1.0),
                ("cloud_hands", 1.0),
            ],
            size: 1.0,
            stance_drop: 0.04,
            bounce: 0.0,
            bounce_down_on_beat: false,
            sharpness: 0.0,
            step_height: 0.06,
            finger_curl: 0.4,
            half_time_above_bpm: CLASSICAL_HALF,
            posture: [0.0, 0.0, 0.08],
            arm_lift: 0.18,
        },
        Genre::Dai => Style {
            mix: &[("peacock", 3.0), ("dai_step", 2.0), ("lusheng_sway", 1.0)],
            size: 1.0,
            stance_drop: 0.06,
            bounce: 0.02,
            bounce_down_on_beat: true,
            sharpness: 0.3,
            step_height: 0.06,
            finger_curl: 0.1,
            half_time_above_bpm: FOLK_HALF,
            posture: [0.08, 0.0, 0.06],
            arm_lift: 0.05,
        },
        Genre::Miao => Style {
            mix: &[
                ("miao_stomp", 3.0),
                ("lusheng_sway", 2.0),
                ("heel_taps", 1.0),
                ("dai_step", 0.5),
            ],
            size: 1.05,
            stance_drop: 0.05,
            bounce: 0.04,
            bounce_down_on_beat: true,
            sharpness: 0.5,
            step_height: 0.1,
            finger_curl: 0.4,
            half_time_above_bpm: FOLK_HALF,
            posture: [0.1, 0.0, 0.0],
            arm_lift: -0.05,
        },
        Genre::Wei => Style {
            mix: &[
                ("wei_wrist", 3.0),
                ("wei_turn_steps", 2.0),
                ("heel_taps", 1.5),
            ],
            size: 1.0,
            stance_drop: 0.02,
            bounce: 0.015,
            bounce_down_on_beat: false,
            sharpness: 0.5,
            step_height: 0.08,
            finger_curl: 0.2,
            half_time_above_bpm: FOLK_HALF,
            posture: [-0.08, 0.0, 0.0],
            arm_lift: 0.2,
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vocab::{move_id, vocabulary};

    #[test]
    fn every_mix_names_real_moves_and_mixes_are_distinct() {
        let vocab = vocabulary();
        let mut mixes: Vec<Vec<(usize, i64)>> = Vec::new();
        for g in Genre::ALL {
            let s = style(g);
            assert!(s.mix.len() >= 3, "{g} mixes only {} moves", s.mix.len());
            let mut m: Vec<(usize, i64)> = s
                .mix
                .iter()
                .map(|(name, w)| {
                    let id = move_id(&vocab, name).unwrap_or_else(|| panic!("{g}: no move {name}"));
                    assert!(*w > 0.0);
                    (id, (w * 1000.0) as i64)
                })
                .collect();
            m.sort();
            assert!(!mixes.contains(&m), "{g} has the same mix as another genre");
            mixes.push(m);
            // The genre's main move belongs to its own family.
            let main = move_id(&vocab, s.mix[0].0).unwrap();
            assert_eq!(vocab[main].family, g.family(), "{g}");
        }
        // Every move is danced by some genre.
        for (id, m) in vocab.iter().enumerate() {
            assert!(
                mixes.iter().any(|mix| mix.iter().any(|(i, _)| *i == id)),
                "move {} is unused",
                m.name
            );
        }
    }
}
