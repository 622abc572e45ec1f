//! The move vocabulary: keyframed poses timed in beats, grouped by genre family.
//!
//! Each move is a closed cycle (its pose at `beats` equals its pose at 0), so it loops
//! through an 8-count. Between two consecutive keys at most one foot leaves its place,
//! so the dancer always stands on a planted foot (checked by a test). Mirrored variants
//! come from [`Pose::mirrored`].

use crate::pose::{Arm, Foot, Pose};
use dancebot_motion::genre::GenreFamily;

/// One move of the vocabulary.
#[derive(Debug, Clone, PartialEq)]
pub struct Move {
    pub name: &'static str,
    pub family: GenreFamily,
    /// How big/energetic the move is, 0..=1; the sequencer matches it to the music.
    pub intensity: f64,
    /// Cycle length in beats.
    pub beats: f64,
    /// Keys `(beat, pose)`, beats increasing in `[0, beats)`, the first at 0.
    pub keys: Vec<(f64, Pose)>,
}

impl Move {
    /// The keys of the mirrored variant.
    pub fn mirrored_keys(&self) -> Vec<(f64, Pose)> {
        self.keys.iter().map(|(b, p)| (*b, p.mirrored())).collect()
    }
}

const N: Pose = Pose::NEUTRAL;
/// Feet a little wider than the hips.
const WL: Foot = Foot::at(0.07, 0.0);
const WR: Foot = Foot::at(-0.07, 0.0);
/// Hands loosely in front of the belly (a street "ready" position).
const READY: Arm = Arm::new(-1.0, 0.5, 1.2);
/// Rounded classical arm held low in front.
const ROUND_LOW: Arm = Arm {
    elev: -0.7,
    azim: 0.9,
    twist: 0.3,
    elbow: 0.8,
    wrist: 0.3,
};

fn wide(p: Pose) -> Pose {
    Pose {
        left: WL,
        right: WR,
        ..p
    }
}

fn mv(
    name: &'static str,
    family: GenreFamily,
    intensity: f64,
    beats: f64,
    keys: Vec<(f64, Pose)>,
) -> Move {
    Move {
        name,
        family,
        intensity,
        beats,
        keys,
    }
}

/// Every move, in a fixed order (the index is the move's id).
pub fn vocabulary() -> Vec<Move> {
    let mut v = street();
    v.extend(chinese_classical());
    v.extend(folk());
    v
}

/// Index of a move by name.
pub fn move_id(vocab: &[Move], name: &str) -> Option<usize> {
    vocab.iter().position(|m| m.name == name)
}

fn street() -> Vec<Move> {
    use GenreFamily::Street as S;
    vec![
        mv(
            "groove_bounce",
            S,
            0.25,
            2.0,
            vec![
                (
                    0.0,
                    wide(Pose {
                        drop: 0.04,
                        chest: [0.15, 0.05, 0.0],
                        head: [0.12, 0.0, 0.0],
                        l_arm: READY,
                        r_arm: Arm::new(-1.1, 0.4, 1.0),
                        ..N
                    }),
                ),
                (
                    1.0,
                    wide(Pose {
                        chest: [-0.03, -0.05, 0.0],
                        head: [-0.05, 0.1, 0.0],
                        l_arm: Arm::new(-1.1, 0.4, 1.0),
                        r_arm: READY,
                        ..N
                    }),
                ),
            ],
        ),
        mv(
            "side_tap",
            S,
            0.4,
            4.0,
            vec![
                (
                    0.0,
                    wide(Pose {
                        l_arm: READY,
                        r_arm: READY,
                        ..N
                    }),
                ),
                (
                    1.0,
                    Pose {
                        left: WL,
                        right: Foot::at(-0.22, 0.0),
                        sway: 0.02,
                        chest: [0.05, 0.1, 0.1],
                        l_arm: Arm::new(-0.4, 0.2, 1.4),
                        r_arm: Arm::new(-0.9, 0.3, 0.3),
                        head: [0.0, -0.3, 0.0],
                        ..N
                    },
                ),
                (
                    2.0,
                    wide(Pose {
                        drop: 0.04,
                        l_arm: READY,
                        r_arm: READY,
                        ..N
                    }),
                ),
                (
                    3.0,
                    Pose {
                        left: Foot::at(0.22, 0.0),
                        right: WR,
                        sway: -0.02,
                        chest: [0.05, -0.1, -0.1],
                        l_arm: Arm::new(-0.9, 0.3, 0.3),
                        r_arm: Arm::new(-0.4, 0.2, 1.4),
                        head: [0.0, 0.3, 0.0],
                        ..N
                    },
                ),
            ],
        ),
        mv(
            "kick_ball_change",
            S,
            0.7,
            4.0,
            vec![
                (
                    0.0,
                    wide(Pose {
                        drop: 0.03,
                        l_arm: READY,
                        r_arm: READY,
                        ..N
                    }),
                ),
                (
                    1.0,
                    Pose {
                        left: WL,
                        right: Foot::at(-0.07, 0.32).lifted(0.2),
                        chest: [-0.1, 0.1, 0.0],
                        l_arm: Arm::new(0.0, 1.3, 0.1),
                        r_arm: Arm::new(-0.6, -0.3, 0.8),
                        ..N
                    },
                ),
                (
                    2.0,
                    Pose {
                        left: WL,
                        right: Foot::at(-0.07, -0.14),
                        drop: 0.06,
                        chest: [0.2, 0.0, 0.0],
                        l_arm: Arm::new(-0.7, 0.6, 1.6),
                        r_arm: Arm::new(-0.7, 0.6, 1.6),
                        ..N
                    },
                ),
                (
                    3.0,
                    wide(Pose {
                        chest: [0.05, -0.15, 0.0],
                        head: [0.0, 0.2, 0.0],
                        l_arm: Arm::new(-0.9, 0.2, 0.5),
                        r_arm: Arm::new(-0.2, 0.9, 1.5),
                        ..N
                    }),
                ),
            ],
        ),
        mv(
            "running_man",
            S,
            0.85,
            2.0,
            vec![
                (
                    0.0,
                    wide(Pose {
                        left: Foot::at(0.05, 0.1).lifted(0.22),
                        chest: [0.15, 0.1, 0.0],
                        l_arm: Arm::new(-0.3, 1.2, 1.5),
                        r_arm: Arm::new(-0.9, -0.6, 1.0),
                        ..N
                    }),
                ),
                (
                    0.5,
                    wide(Pose {
                        drop: 0.07,
                        chest: [0.2, 0.0, 0.0],
                        l_arm: READY,
                        r_arm: READY,
                        ..N
                    }),
                ),
                (
                    1.0,
                    wide(Pose {
                        right: Foot::at(-0.05, 0.1).lifted(0.22),
                        chest: [0.15, -0.1, 0.0],
                        l_arm: Arm::new(-0.9, -0.6, 1.0),
                        r_arm: Arm::new(-0.3, 1.2, 1.5),
                        ..N
                    }),
                ),
                (
                    1.5,
                    wide(Pose {
                        drop: 0.07,
                        chest: [0.2, 0.0, 0.0],
                        l_arm: READY,
                        r_arm: READY,
                        ..N
                    }),
                ),
            ],
        ),
        mv(
            "pop_hits",
            S,
            0.6,
            4.0,
            vec![
                (
                    0.0,
                    wide(Pose {
                        drop: 0.03,
                        chest: [0.1, 0.0, 0.0],
                        // Robot arms: upper arms out, forearms up.
                        l_arm: Arm::new(-0.1, 0.2, 1.5).twist(-1.4),
                        r_arm: Arm::new(-0.1, 0.2, 1.5).twist(-1.4),
                        ..N
                    }),
                ),
                (
                    1.0,
                    wide(Pose {
                        sway: 0.03,
                        chest: [-0.05, 0.2, 0.15],
                        head: [0.0, 0.5, 0.0],
                        l_arm: Arm::new(0.0, 0.0, 0.0),
                        r_arm: Arm::new(-0.2, 1.2, 1.6),
                        ..N
                    }),
                ),
                (
                    2.0,
                    wide(Pose {
                        drop: 0.05,
                        chest: [0.25, 0.0, 0.0],
                        head: [0.2, 0.0, 0.0],
                        l_arm: Arm::new(-0.3, 1.3, 1.2),
                        r_arm: Arm::new(-0.3, 1.3, 1.2),
                        ..N
                    }),
                ),
                (
                    3.0,
                    wide(Pose {
                        sway: -0.03,
                        chest: [-0.05, -0.2, -0.15],
                        head: [0.0, -0.4, 0.1],
                        l_arm: Arm::new(-1.0, 0.6, 1.6),
                        r_arm: Arm::new(0.8, 0.5, 0.0),
                        ..N
                    }),
                ),
            ],
        ),
        mv(
            "lock_point",
            S,
            0.65,
            4.0,
            vec![
                (
                    0.0,
                    wide(Pose {
                        chest: [-0.05, -0.2, 0.0],
                        head: [-0.1, -0.4, 0.0],
                        l_arm: Arm::new(-0.9, -0.2, 1.9),
                        r_arm: Arm::new(0.7, 0.7, 0.0),
                        ..N
                    }),
                ),
                (
                    1.0,
                    wide(Pose {
                        drop: 0.09,
                        chest: [0.35, 0.0, 0.0],
                        head: [0.2, 0.0, 0.0],
                        l_arm: Arm::new(-0.8, 0.8, 1.9).twist(0.6),
                        r_arm: Arm::new(-0.8, 0.8, 1.9).twist(0.6),
                        ..N
                    }),
                ),
                (
                    2.0,
                    Pose {
                        left: WL,
                        right: Foot::at(-0.12, 0.12).turned(-0.3),
                        chest: [0.1, 0.0, 0.0],
                        l_arm: Arm::new(-0.2, 1.3, 1.8).wrist(0.6),
                        r_arm: Arm::new(-0.2, 1.3, 1.8).wrist(-0.6),
                        ..N
                    },
                ),
                (
                    3.0,
                    wide(Pose {
                        chest: [-0.05, 0.2, 0.0],
                        head: [-0.1, 0.4, 0.0],
                        l_arm: Arm::new(0.7, 0.7, 0.0),
                        r_arm: Arm::new(-0.9, -0.2, 1.9),
                        ..N
                    }),
                ),
            ],
        ),
        mv(
            "arm_wave",
            S,
            0.4,
            4.0,
            vec![
                (
                    0.0,
                    wide(Pose {
                        sway: 0.03,
                        chest: [0.0, 0.0, 0.1],
                        l_arm: Arm::new(0.3, 0.1, 1.0).wrist(0.7),
                        r_arm: Arm::new(-0.1, 0.1, 0.1),
                        ..N
                    }),
                ),
                (
                    1.0,
                    wide(Pose {
                        chest: [0.1, 0.0, 0.0],
                        head: [0.0, 0.2, 0.0],
                        l_arm: Arm::new(0.0, 0.1, 0.1).wrist(-0.4),
                        r_arm: Arm::new(0.0, 0.1, 0.1).wrist(0.4),
                        ..N
                    }),
                ),
                (
                    2.0,
                    wide(Pose {
                        sway: -0.03,
                        chest: [0.0, 0.0, -0.1],
                        l_arm: Arm::new(-0.1, 0.1, 0.1),
                        r_arm: Arm::new(0.3, 0.1, 1.0).wrist(0.7),
                        ..N
                    }),
                ),
                (
                    3.0,
                    wide(Pose {
                        drop: 0.04,
                        chest: [0.2, 0.0, 0.0],
                        head: [0.1, -0.2, 0.0],
                        l_arm: Arm::new(-0.5, 0.4, 0.6).wrist(0.5),
                        r_arm: Arm::new(-0.5, 0.4, 0.6).wrist(0.5),
                        ..N
                    }),
                ),
            ],
        ),
        mv(
            "toprock",
            S,
            0.75,
            4.0,
            vec![
                (
                    0.0,
                    wide(Pose {
                        drop: 0.05,
                        chest: [0.2, 0.0, 0.0],
                        l_arm: Arm::new(-0.6, 0.8, 1.4),
                        r_arm: Arm::new(-0.6, 0.8, 1.4),
                        ..N
                    }),
                ),
                (
                    1.0,
                    Pose {
                        left: WL,
                        right: Foot::at(0.08, 0.24).turned(0.4),
                        chest: [0.05, 0.25, 0.0],
                        head: [0.0, 0.3, 0.0],
                        l_arm: Arm::new(-0.3, -0.1, 0.6),
                        r_arm: Arm::new(-0.3, -0.1, 0.6),
                        ..N
                    },
                ),
                (
                    2.0,
                    wide(Pose {
                        drop: 0.05,
                        chest: [0.2, 0.0, 0.0],
                        l_arm: Arm::new(-0.6, 0.8, 1.4),
                        r_arm: Arm::new(-0.6, 0.8, 1.4),
                        ..N
                    }),
                ),
                (
                    3.0,
                    Pose {
                        left: Foot::at(-0.08, 0.24).turned(-0.4),
                        right: WR,
                        chest: [0.05, -0.25, 0.0],
                        head: [0.0, -0.3, 0.0],
                        l_arm: Arm::new(-0.3, -0.1, 0.6),
                        r_arm: Arm::new(-0.3, -0.1, 0.6),
                        ..N
                    },
                ),
            ],
        ),
        mv(
            "body_roll",
            S,
            0.35,
            4.0,
            vec![
                (
                    0.0,
                    wide(Pose {
                        drop: 0.05,
                        chest: [0.4, 0.0, 0.0],
                        head: [0.25, 0.0, 0.0],
                        hip: [-0.1, 0.0, 0.0],
                        l_arm: Arm::new(-1.0, 0.7, 0.9),
                        r_arm: Arm::new(-1.0, 0.7, 0.9),
                        ..N
                    }),
                ),
                (
                    1.0,
                    wide(Pose {
                        fwd: 0.04,
                        chest: [0.15, 0.0, 0.0],
                        hip: [0.15, 0.0, 0.0],
                        l_arm: Arm::new(-1.1, 0.3, 0.5),
                        r_arm: Arm::new(-1.1, 0.3, 0.5),
                        ..N
                    }),
                ),
                (
                    2.0,
                    wide(Pose {
                        chest: [-0.2, 0.0, 0.0],
                        head: [-0.2, 0.0, 0.0],
                        hip: [0.05, 0.0, 0.0],
                        l_arm: Arm::new(-0.9, -0.2, 0.4),
                        r_arm: Arm::new(-0.9, -0.2, 0.4),
                        ..N
                    }),
                ),
                (
                    3.0,
                    wide(Pose {
                        sway: 0.03,
                        chest: [0.05, 0.1, 0.15],
                        head: [0.0, 0.2, 0.1],
                        l_arm: Arm::new(-0.6, 0.5, 1.3),
                        r_arm: Arm::REST,
                        ..N
                    }),
                ),
            ],
        ),
        mv(
            "jazz_kick",
            S,
            0.9,
            4.0,
            vec![
                (
                    0.0,
                    wide(Pose {
                        drop: 0.04,
                        l_arm: Arm::new(-0.1, 0.1, 0.2).wrist(-0.6),
                        r_arm: Arm::new(-0.1, 0.1, 0.2).wrist(-0.6),
                        ..N
                    }),
                ),
                (
                    1.0,
                    Pose {
                        left: Foot::at(0.0, 0.42).lifted(0.38),
                        right: WR,
                        chest: [-0.15, 0.0, 0.0],
                        head: [-0.15, 0.0, 0.0],
                        l_arm: Arm::new(1.0, 0.3, 0.0),
                        r_arm: Arm::new(1.0, 0.3, 0.0),
                        ..N
                    },
                ),
                (
                    2.0,
                    wide(Pose {
                        drop: 0.06,
                        chest: [0.2, 0.0, 0.0],
                        l_arm: Arm::new(-0.6, 0.8, 1.5),
                        r_arm: Arm::new(-0.6, 0.8, 1.5),
                        ..N
                    }),
                ),
                (
                    3.0,
                    Pose {
                        left: WL,
                        right: Foot::at(-0.2, 0.0).turned(-0.3),
                        sway: 0.02,
                        chest: [0.0, -0.3, 0.1],
                        head: [0.0, -0.5, 0.0],
                        l_arm: Arm::new(0.2, 0.0, 0.1).wrist(-0.6),
                        r_arm: Arm::new(-0.5, 1.4, 0.3).wrist(-0.6),
                        ..N
                    },
                ),
            ],
        ),
        mv(
            "kpop_arms",
            S,
            0.55,
            4.0,
            vec![
                (
                    0.0,
                    wide(Pose {
                        drop: 0.03,
                        chest: [0.1, 0.0, 0.0],
                        l_arm: Arm::new(-0.4, 1.9, 0.3),
                        r_arm: Arm::new(-0.4, 1.9, 0.3),
                        ..N
                    }),
                ),
                (
                    1.0,
                    Pose {
                        left: Foot::at(0.2, 0.0),
                        right: WR,
                        chest: [-0.1, 0.0, 0.0],
                        head: [-0.1, 0.0, 0.0],
                        l_arm: Arm::new(0.9, 0.2, 0.0),
                        r_arm: Arm::new(0.9, 0.2, 0.0),
                        ..N
                    },
                ),
                (
                    2.0,
                    Pose {
                        left: Foot::at(0.2, 0.0),
                        right: WR,
                        sway: 0.03,
                        hip: [0.0, 0.0, 0.1],
                        chest: [0.0, 0.2, -0.1],
                        head: [0.0, 0.5, 0.0],
                        // Hands on hips.
                        l_arm: Arm::new(-0.8, -0.3, 1.9).twist(1.2),
                        r_arm: Arm::new(-0.8, -0.3, 1.9).twist(1.2),
                        ..N
                    },
                ),
                (
                    3.0,
                    wide(Pose {
                        chest: [0.05, -0.2, 0.0],
                        head: [0.0, -0.2, 0.0],
                        l_arm: Arm::new(-0.3, 1.2, 2.0),
                        r_arm: Arm::new(0.1, 1.45, 0.0),
                        ..N
                    }),
                ),
            ],
        ),
    ]
}

fn chinese_classical() -> Vec<Move> {
    use GenreFamily::ChineseClassical as C;
    vec![
        mv(
            "cloud_hands",
            C,
            0.35,
            8.0,
            vec![
                (
                    0.0,
                    Pose {
                        drop: 0.06,
                        chest: [0.05, 0.3, 0.0],
                        head: [0.0, 0.35, 0.1],
                        l_arm: Arm::new(0.3, 1.2, 0.9).twist(0.4).wrist(0.4),
                        r_arm: Arm::new(-0.6, 1.0, 0.9).twist(0.4).wrist(0.3),
                        ..N
                    },
                ),
                (
                    2.0,
                    Pose {
                        left: Foot::at(0.14, 0.0),
                        drop: 0.1,
                        chest: [0.0, 0.0, 0.1],
                        l_arm: Arm::new(-0.1, 0.1, 0.5).wrist(-0.4),
                        r_arm: Arm::new(-0.1, 0.1, 0.5).wrist(-0.4),
                        ..N
                    },
                ),
                (
                    4.0,
                    Pose {
                        left: Foot::at(0.14, 0.0),
                        drop: 0.06,
                        chest: [0.05, -0.3, 0.0],
                        head: [0.0, -0.35, -0.1],
                        l_arm: Arm::new(-0.6, 1.0, 0.9).twist(0.4).wrist(0.3),
                        r_arm: Arm::new(0.3, 1.2, 0.9).twist(0.4).wrist(0.4),
                        ..N
                    },
                ),
                (
                    6.0,
                    Pose {
                        drop: 0.1,
                        chest: [0.0, 0.0, -0.1],
                        l_arm: Arm::new(-0.1, 0.1, 0.5).wrist(-0.4),
                        r_arm: Arm::new(-0.1, 0.1, 0.5).wrist(-0.4),
                        ..N
                    },
                ),
            ],
        ),
        mv(
            "sleeve_toss",
            C,
            0.7,
            4.0,
            vec![
                (
                    0.0,
                    Pose {
                        drop: 0.1,
                        chest: [0.25, 0.0, 0.0],
                        head: [0.2, 0.0, 0.0],
                        l_arm: Arm::new(-0.9, 1.5, 0.4).wrist(0.4),
                        r_arm: Arm::new(-0.9, 1.5, 0.4).wrist(0.4),
                        ..N
                    },
                ),
                (
                    1.0,
                    Pose {
                        right: Foot::at(0.0, 0.2),
                        chest: [-0.2, 0.0, 0.0],
                        head: [-0.25, 0.0, 0.0],
                        l_arm: Arm::new(1.1, 0.4, 0.1).wrist(-0.3),
                        r_arm: Arm::new(1.1, 0.4, 0.1).wrist(-0.3),
                        ..N
                    },
                ),
                (
                    2.0,
                    Pose {
                        right: Foot::at(0.0, 0.2),
                        chest: [0.0, 0.2, 0.0],
                        head: [0.0, 0.4, 0.0],
                        l_arm: Arm::new(0.05, -0.1, 0.15).wrist(-0.5),
                        r_arm: Arm::new(0.05, -0.1, 0.15).wrist(-0.5),
                        ..N
                    },
                ),
                (
                    3.0,
                    Pose {
                        drop: 0.05,
                        chest: [0.1, 0.0, 0.0],
                        l_arm: ROUND_LOW,
                        r_arm: ROUND_LOW,
                        ..N
                    },
                ),
            ],
        ),
        mv(
            "tiptoe_run",
            C,
            0.5,
            2.0,
            vec![
                (
                    0.0,
                    Pose {
                        left: Foot::at(0.0, 0.03).lifted(0.06),
                        chest: [-0.05, 0.05, 0.0],
                        l_arm: Arm::new(-0.2, 0.6, 0.7).twist(0.3).wrist(0.4),
                        r_arm: Arm::new(-0.3, 0.5, 0.6).twist(0.3).wrist(0.4),
                        ..N
                    },
                ),
                (
                    0.5,
                    Pose {
                        drop: 0.03,
                        l_arm: Arm::new(-0.25, 0.55, 0.65).twist(0.3).wrist(0.4),
                        r_arm: Arm::new(-0.25, 0.55, 0.65).twist(0.3).wrist(0.4),
                        ..N
                    },
                ),
                (
                    1.0,
                    Pose {
                        right: Foot::at(0.0, 0.03).lifted(0.06),
                        chest: [-0.05, -0.05, 0.0],
                        l_arm: Arm::new(-0.3, 0.5, 0.6).twist(0.3).wrist(0.4),
                        r_arm: Arm::new(-0.2, 0.6, 0.7).twist(0.3).wrist(0.4),
                        ..N
                    },
                ),
                (
                    1.5,
                    Pose {
                        drop: 0.03,
                        l_arm: Arm::new(-0.25, 0.55, 0.65).twist(0.3).wrist(0.4),
                        r_arm: Arm::new(-0.25, 0.55, 0.65).twist(0.3).wrist(0.4),
                        ..N
                    },
                ),
            ],
        ),
        mv(
            "bow_lunge",
            C,
            0.6,
            8.0,
            vec![
                (
                    0.0,
                    Pose {
                        drop: 0.04,
                        l_arm: ROUND_LOW,
                        r_arm: ROUND_LOW,
                        ..N
                    },
                ),
                (
                    2.0,
                    Pose {
                        left: Foot::at(0.14, 0.32).turned(0.3),
                        drop: 0.1,
                        chest: [0.05, 0.3, 0.0],
                        head: [-0.1, 0.4, 0.0],
                        l_arm: Arm::new(1.2, 0.5, 0.5).wrist(-0.4),
                        r_arm: Arm::new(-0.2, -0.2, 0.2).wrist(-0.4),
                        ..N
                    },
                ),
                (
                    4.0,
                    Pose {
                        left: Foot::at(0.14, 0.32).turned(0.3),
                        drop: 0.11,
                        chest: [0.1, 0.35, -0.1],
                        head: [0.0, 0.6, 0.1],
                        l_arm: Arm::new(1.0, 0.7, 0.7).wrist(0.3),
                        r_arm: Arm::new(-0.3, -0.3, 0.3).wrist(0.3),
                        ..N
                    },
                ),
                (
                    6.0,
                    Pose {
                        drop: 0.06,
                        chest: [0.1, 0.0, 0.0],
                        l_arm: Arm::new(-0.4, 1.0, 0.9).twist(0.3).wrist(0.3),
                        r_arm: Arm::new(-0.4, 1.0, 0.9).twist(0.3).wrist(0.3),
                        ..N
                    },
                ),
            ],
        ),
        mv(
            "flying_apsara",
            C,
            0.45,
            8.0,
            vec![
                (
                    0.0,
                    Pose {
                        right: Foot::at(0.0, -0.18).lifted(0.18),
                        hip: [0.0, 0.0, 0.1],
                        chest: [0.05, 0.1, -0.2],
                        head: [0.0, 0.2, 0.3],
                        l_arm: Arm::new(1.0, 0.3, 1.2).wrist(0.5),
                        r_arm: Arm::new(-0.7, -0.4, 0.3).wrist(-0.5),
                        ..N
                    },
                ),
                (
                    2.0,
                    Pose {
                        drop: 0.07,
                        chest: [0.1, 0.0, 0.0],
                        l_arm: ROUND_LOW,
                        r_arm: ROUND_LOW,
                        ..N
                    },
                ),
                (
                    4.0,
                    Pose {
                        left: Foot::at(0.0, -0.18).lifted(0.18),
                        hip: [0.0, 0.0, -0.1],
                        chest: [0.05, -0.1, 0.2],
                        head: [0.0, -0.2, -0.3],
                        l_arm: Arm::new(-0.7, -0.4, 0.3).wrist(-0.5),
                        r_arm: Arm::new(1.0, 0.3, 1.2).wrist(0.5),
                        ..N
                    },
                ),
                (
                    6.0,
                    Pose {
                        drop: 0.07,
                        chest: [0.1, 0.0, 0.0],
                        l_arm: ROUND_LOW,
                        r_arm: ROUND_LOW,
                        ..N
                    },
                ),
            ],
        ),
        mv(
            "orchid_twist",
            C,
            0.3,
            4.0,
            vec![
                (
                    0.0,
                    Pose {
                        drop: 0.09,
                        chest: [0.05, 0.35, 0.05],
                        head: [0.05, 0.45, 0.1],
                        l_arm: Arm::new(-0.1, 1.1, 0.8).twist(0.5).wrist(0.6),
                        r_arm: Arm::new(-0.4, 1.2, 2.0).wrist(0.5),
                        ..N
                    },
                ),
                (
                    2.0,
                    Pose {
                        drop: 0.09,
                        chest: [0.05, -0.35, -0.05],
                        head: [0.05, -0.45, -0.1],
                        l_arm: Arm::new(-0.4, 1.2, 2.0).wrist(0.5),
                        r_arm: Arm::new(-0.1, 1.1, 0.8).twist(0.5).wrist(0.6),
                        ..N
                    },
                ),
            ],
        ),
        mv(
            "fan_open",
            C,
            0.8,
            4.0,
            vec![
                (
                    0.0,
                    Pose {
                        drop: 0.13,
                        chest: [0.3, 0.0, 0.0],
                        head: [0.25, 0.0, 0.0],
                        l_arm: Arm::new(-0.8, 1.3, 0.5),
                        r_arm: Arm::new(-0.8, 1.3, 0.5),
                        ..N
                    },
                ),
                (
                    1.0,
                    Pose {
                        left: Foot::at(0.14, 0.0),
                        chest: [-0.15, 0.0, 0.0],
                        head: [-0.2, 0.0, 0.0],
                        l_arm: Arm::new(0.6, -0.1, 0.15).wrist(-0.5),
                        r_arm: Arm::new(0.6, -0.1, 0.15).wrist(-0.5),
                        ..N
                    },
                ),
                (
                    2.0,
                    Pose {
                        left: Foot::at(0.14, 0.0),
                        sway: 0.03,
                        chest: [0.0, 0.2, -0.1],
                        head: [0.0, 0.5, 0.0],
                        l_arm: Arm::new(0.3, 0.2, 0.3).wrist(-0.5),
                        r_arm: Arm::new(0.8, -0.2, 0.2).wrist(-0.5),
                        ..N
                    },
                ),
                (
                    3.0,
                    Pose {
                        drop: 0.06,
                        chest: [0.1, 0.0, 0.0],
                        l_arm: ROUND_LOW,
                        r_arm: ROUND_LOW,
                        ..N
                    },
                ),
            ],
        ),
    ]
}

fn folk() -> Vec<Move> {
    use GenreFamily::Folk as F;
    // Dai "peacock" arm: forearm up in front, wrist cocked back into a beak.
    let peacock = Arm::new(0.1, 0.9, 1.6).twist(-0.8).wrist(-0.8);
    let peacock_tail = Arm::new(-0.9, -0.5, 0.2).wrist(-0.7);
    let hips = Arm::new(-0.8, -0.3, 1.9).twist(1.2);
    vec![
        mv(
            "peacock",
            F,
            0.45,
            4.0,
            vec![
                (
                    0.0,
                    Pose {
                        drop: 0.1,
                        hip: [0.0, 0.0, 0.12],
                        chest: [0.05, 0.1, -0.15],
                        head: [0.0, 0.2, 0.2],
                        l_arm: peacock,
                        r_arm: peacock_tail,
                        ..N
                    },
                ),
                (
                    1.0,
                    Pose {
                        left: Foot::at(0.02, 0.14),
                        drop: 0.13,
                        hip: [0.0, 0.0, 0.06],
                        chest: [0.1, 0.1, -0.1],
                        head: [0.1, 0.3, 0.2],
                        l_arm: peacock.wrist(-0.5),
                        r_arm: peacock_tail,
                        ..N
                    },
                ),
                (
                    2.0,
                    Pose {
                        left: Foot::at(0.02, 0.14),
                        drop: 0.1,
                        hip: [0.0, 0.0, -0.12],
                        chest: [0.05, -0.1, 0.15],
                        head: [0.0, -0.2, -0.2],
                        l_arm: peacock_tail,
                        r_arm: peacock,
                        ..N
                    },
                ),
                (
                    3.0,
                    Pose {
                        drop: 0.13,
                        hip: [0.0, 0.0, -0.06],
                        chest: [0.1, -0.1, 0.1],
                        head: [0.1, -0.3, -0.2],
                        l_arm: peacock_tail,
                        r_arm: peacock.wrist(-0.5),
                        ..N
                    },
                ),
            ],
        ),
        mv(
            "dai_step",
            F,
            0.55,
            2.0,
            vec![
                (
                    0.0,
                    Pose {
                        right: Foot::at(-0.04, 0.05).lifted(0.07),
                        drop: 0.12,
                        chest: [0.1, 0.0, 0.12],
                        head: [0.0, 0.0, 0.15],
                        l_arm: Arm::new(-0.5, 0.9, 1.3).wrist(-0.6),
                        r_arm: Arm::new(-0.5, 0.9, 1.3).wrist(-0.6),
                        ..N
                    },
                ),
                (
                    0.5,
                    Pose {
                        drop: 0.15,
                        chest: [0.12, 0.0, 0.0],
                        l_arm: Arm::new(-0.6, 0.9, 1.2).wrist(-0.5),
                        r_arm: Arm::new(-0.6, 0.9, 1.2).wrist(-0.5),
                        ..N
                    },
                ),
                (
                    1.0,
                    Pose {
                        left: Foot::at(0.04, 0.05).lifted(0.07),
                        drop: 0.12,
                        chest: [0.1, 0.0, -0.12],
                        head: [0.0, 0.0, -0.15],
                        l_arm: Arm::new(-0.5, 0.9, 1.3).wrist(-0.6),
                        r_arm: Arm::new(-0.5, 0.9, 1.3).wrist(-0.6),
                        ..N
                    },
                ),
                (
                    1.5,
                    Pose {
                        drop: 0.15,
                        chest: [0.12, 0.0, 0.0],
                        l_arm: Arm::new(-0.6, 0.9, 1.2).wrist(-0.5),
                        r_arm: Arm::new(-0.6, 0.9, 1.2).wrist(-0.5),
                        ..N
                    },
                ),
            ],
        ),
        mv(
            "miao_stomp",
            F,
            0.85,
            4.0,
            vec![
                (
                    0.0,
                    wide(Pose {
                        left: Foot::at(0.07, 0.1).lifted(0.26),
                        chest: [0.1, 0.15, 0.0],
                        l_arm: Arm::new(-0.9, -0.5, 0.4),
                        r_arm: Arm::new(-0.5, 1.0, 0.6),
                        ..N
                    }),
                ),
                (
                    1.0,
                    wide(Pose {
                        drop: 0.1,
                        chest: [0.3, 0.0, 0.0],
                        head: [0.2, 0.0, 0.0],
                        l_arm: Arm::new(-1.1, 0.5, 0.5),
                        r_arm: Arm::new(-1.1, 0.5, 0.5),
                        ..N
                    }),
                ),
                (
                    2.0,
                    wide(Pose {
                        right: Foot::at(-0.07, 0.1).lifted(0.26),
                        chest: [0.1, -0.15, 0.0],
                        l_arm: Arm::new(-0.5, 1.0, 0.6),
                        r_arm: Arm::new(-0.9, -0.5, 0.4),
                        ..N
                    }),
                ),
                (
                    3.0,
                    wide(Pose {
                        drop: 0.1,
                        chest: [0.3, 0.0, 0.0],
                        head: [0.2, 0.0, 0.0],
                        l_arm: Arm::new(-1.1, 0.5, 0.5),
                        r_arm: Arm::new(-1.1, 0.5, 0.5),
                        ..N
                    }),
                ),
            ],
        ),
        mv(
            "lusheng_sway",
            F,
            0.4,
            4.0,
            vec![
                (
                    0.0,
                    Pose {
                        right: Foot::at(-0.12, 0.0),
                        sway: -0.03,
                        drop: 0.05,
                        chest: [0.1, -0.25, -0.05],
                        head: [0.0, -0.2, 0.0],
                        l_arm: Arm::new(-0.3, 1.3, 1.4),
                        r_arm: Arm::new(-0.3, 1.3, 1.4),
                        ..N
                    },
                ),
                (
                    1.0,
                    Pose {
                        drop: 0.09,
                        chest: [0.15, 0.0, 0.0],
                        l_arm: Arm::new(-0.4, 1.3, 1.4),
                        r_arm: Arm::new(-0.4, 1.3, 1.4),
                        ..N
                    },
                ),
                (
                    2.0,
                    Pose {
                        left: Foot::at(0.12, 0.0),
                        sway: 0.03,
                        drop: 0.05,
                        chest: [0.1, 0.25, 0.05],
                        head: [0.0, 0.2, 0.0],
                        l_arm: Arm::new(-0.3, 1.3, 1.4),
                        r_arm: Arm::new(-0.3, 1.3, 1.4),
                        ..N
                    },
                ),
                (
                    3.0,
                    Pose {
                        drop: 0.09,
                        chest: [0.15, 0.0, 0.0],
                        l_arm: Arm::new(-0.4, 1.3, 1.4),
                        r_arm: Arm::new(-0.4, 1.3, 1.4),
                        ..N
                    },
                ),
            ],
        ),
        mv(
            "wei_wrist",
            F,
            0.5,
            4.0,
            vec![
                (
                    0.0,
                    Pose {
                        chest: [-0.05, 0.1, 0.0],
                        head: [0.0, 0.2, 0.15],
                        l_arm: Arm::new(0.0, 1.4, 1.5).wrist(0.4),
                        r_arm: Arm::new(1.2, 0.5, 1.0).twist(0.8).wrist(0.5),
                        ..N
                    },
                ),
                (
                    1.0,
                    Pose {
                        right: Foot::at(0.0, 0.1),
                        chest: [-0.05, 0.1, 0.0],
                        head: [0.0, 0.2, -0.15],
                        l_arm: Arm::new(0.0, 1.4, 1.5).twist(0.6).wrist(-0.4),
                        r_arm: Arm::new(1.2, 0.5, 1.0).twist(-0.2).wrist(-0.5),
                        ..N
                    },
                ),
                (
                    2.0,
                    Pose {
                        right: Foot::at(0.0, 0.1),
                        chest: [-0.05, -0.1, 0.0],
                        head: [0.0, -0.2, -0.15],
                        l_arm: Arm::new(1.2, 0.5, 1.0).twist(0.8).wrist(0.5),
                        r_arm: Arm::new(0.0, 1.4, 1.5).wrist(0.4),
                        ..N
                    },
                ),
                (
                    3.0,
                    Pose {
                        chest: [-0.05, -0.1, 0.0],
                        head: [0.0, -0.2, 0.15],
                        l_arm: Arm::new(1.2, 0.5, 1.0).twist(-0.2).wrist(-0.5),
                        r_arm: Arm::new(0.0, 1.4, 1.5).twist(0.6).wrist(-0.4),
                        ..N
                    },
                ),
            ],
        ),
        mv(
            "wei_turn_steps",
            F,
            0.75,
            8.0,
            vec![
                (
                    0.0,
                    Pose {
                        l_arm: Arm::new(0.2, 0.3, 0.5).wrist(0.4),
                        r_arm: Arm::new(0.2, 0.3, 0.5).wrist(0.4),
                        ..N
                    },
                ),
                (
                    1.0,
                    Pose {
                        left: Foot::at(0.05, 0.05).turned(0.7),
                        head: [0.0, 0.4, 0.0],
                        l_arm: Arm::new(0.4, 0.1, 0.4).wrist(-0.4),
                        r_arm: Arm::new(0.0, 0.6, 0.8).wrist(0.4),
                        ..N
                    },
                ),
                (
                    2.0,
                    Pose {
                        left: Foot::at(0.05, 0.05).turned(0.7),
                        right: Foot::at(0.02, 0.05).turned(0.7),
                        drop: 0.05,
                        head: [0.0, 0.3, 0.0],
                        l_arm: Arm::new(0.2, 0.3, 0.5).wrist(0.4),
                        r_arm: Arm::new(0.2, 0.3, 0.5).wrist(0.4),
                        ..N
                    },
                ),
                (
                    4.0,
                    Pose {
                        left: Foot::at(0.05, 0.05).turned(0.7),
                        right: Foot::at(0.02, 0.05).turned(0.7),
                        chest: [-0.1, 0.0, 0.1],
                        head: [-0.1, 0.0, 0.2],
                        l_arm: Arm::new(1.1, 0.4, 0.8).wrist(0.5),
                        r_arm: Arm::new(-0.2, 1.3, 1.4).wrist(-0.4),
                        ..N
                    },
                ),
                (
                    5.0,
                    Pose {
                        left: WL.turned(0.0),
                        right: Foot::at(0.02, 0.05).turned(0.7),
                        head: [0.0, -0.2, 0.0],
                        l_arm: Arm::new(0.2, 0.3, 0.5).wrist(0.4),
                        r_arm: Arm::new(0.2, 0.3, 0.5).wrist(0.4),
                        ..N
                    },
                ),
                (
                    6.0,
                    Pose {
                        left: WL,
                        right: Foot::at(0.0, 0.0),
                        drop: 0.05,
                        l_arm: Arm::new(0.2, 0.3, 0.5).wrist(0.4),
                        r_arm: Arm::new(0.2, 0.3, 0.5).wrist(0.4),
                        ..N
                    },
                ),
                (
                    7.0,
                    Pose {
                        left: Foot::at(0.0, 0.0),
                        chest: [-0.05, 0.0, -0.1],
                        head: [0.0, 0.0, -0.2],
                        l_arm: Arm::new(-0.2, 1.3, 1.4).wrist(-0.4),
                        r_arm: Arm::new(1.1, 0.4, 0.8).wrist(0.5),
                        ..N
                    },
                ),
            ],
        ),
        mv(
            "heel_taps",
            F,
            0.6,
            4.0,
            vec![
                (
                    0.0,
                    Pose {
                        drop: 0.04,
                        l_arm: hips,
                        r_arm: hips,
                        ..N
                    },
                ),
                (
                    1.0,
                    Pose {
                        left: Foot::at(0.03, 0.26),
                        chest: [-0.08, 0.0, -0.12],
                        head: [0.0, 0.25, -0.1],
                        l_arm: hips,
                        r_arm: hips,
                        ..N
                    },
                ),
                (
                    2.0,
                    Pose {
                        drop: 0.07,
                        chest: [0.1, 0.0, 0.0],
                        l_arm: hips,
                        r_arm: hips,
                        ..N
                    },
                ),
                (
                    3.0,
                    Pose {
                        right: Foot::at(-0.03, 0.26),
                        chest: [-0.08, 0.0, 0.12],
                        head: [0.0, -0.25, 0.1],
                        l_arm: hips,
                        r_arm: hips,
                        ..N
                    },
                ),
            ],
        ),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn busy(a: &Foot, b: &Foot) -> bool {
        !(a.same_place(b) && a.grounded() && b.grounded())
    }

    #[test]
    fn at_most_one_foot_moves_between_keys_in_every_move_and_mirror() {
        for m in vocabulary() {
            for keys in [m.keys.clone(), m.mirrored_keys()] {
                let n = keys.len();
                for i in 0..n {
                    let (a, b) = (&keys[i].1, &keys[(i + 1) % n].1);
                    assert!(
                        !(busy(&a.left, &b.left) && busy(&a.right, &b.right)),
                        "{}: both feet move between keys {i} and {}",
                        m.name,
                        (i + 1) % n
                    );
                    assert!(
                        a.left.grounded() || a.right.grounded(),
                        "{}: key {i} has both feet in the air",
                        m.name
                    );
                }
            }
        }
    }

    #[test]
    fn keys_are_ordered_inside_the_cycle() {
        for m in vocabulary() {
            assert_eq!(m.keys[0].0, 0.0, "{}", m.name);
            assert!(m.keys.windows(2).all(|w| w[0].0 < w[1].0), "{}", m.name);
            assert!(m.keys.last().unwrap().0 < m.beats, "{}", m.name);
            assert!((0.0..=1.0).contains(&m.intensity), "{}", m.name);
        }
    }

    #[test]
    fn each_family_has_at_least_six_moves_with_unique_names() {
        let v = vocabulary();
        for f in [
            GenreFamily::Street,
            GenreFamily::ChineseClassical,
            GenreFamily::Folk,
        ] {
            let n = v.iter().filter(|m| m.family == f).count();
            assert!(n >= 6, "{f:?} has only {n} moves");
        }
        let mut names: Vec<_> = v.iter().map(|m| m.name).collect();
        names.sort();
        names.dedup();
        assert_eq!(names.len(), v.len());
    }
}
