//! Human plausibility, checked with the official SMPL-X FK on dances of real songs:
//! planted feet never slide, feet never go through the floor, the body always stands on
//! a foot (pelvis height consistent with the legs), joints stay inside human ranges and
//! nothing jumps between frames.

use crate::common::{dance, song};
use dancebot_choreo::Genre;
use dancebot_motion::skeleton::smplx_rest_joints_f64;
use dancebot_motion::Motion;
use nalgebra::{Rotation3, Vector3};

/// One dance per family on two songs of different tempo, mirrored variants included
/// by the seeds.
fn sample_dances() -> Vec<(String, Motion)> {
    let mut out = Vec::new();
    for (s, genres) in [
        ("Choice", [Genre::Breaking, Genre::DunHuang, Genre::Miao]),
        ("Hungarian", [Genre::Jazz, Genre::ShenYun, Genre::Wei]),
        ("Vibe_Ace", [Genre::Locking, Genre::HanTang, Genre::Dai]),
    ] {
        for (i, g) in genres.into_iter().enumerate() {
            out.push((format!("{s}/{g}"), dance(song(s), g, 11 + i as u64).motion));
        }
    }
    out
}

/// Foot joints (SMPL-X 7, 8, 10, 11) in the order of `Motion::contacts`.
const FEET: [usize; 4] = [7, 8, 10, 11];

#[test]
fn planted_feet_stay_exactly_in_place_on_the_floor() {
    let rest = smplx_rest_joints_f64();
    for (name, m) in sample_dances() {
        let j = m.joints();
        let mut planted_frames = 0;
        for t in 0..m.len() {
            for (c, &joint) in FEET.iter().enumerate() {
                if m.contacts[t][c] < 0.5 {
                    continue;
                }
                planted_frames += 1;
                let y = j[t][joint][1];
                assert!(
                    (y - rest[joint][1]).abs() < 1e-6,
                    "{name}: frame {t} joint {joint} planted at height {y}, floor {}",
                    rest[joint][1]
                );
                if t + 1 < m.len() && m.contacts[t + 1][c] > 0.5 {
                    let d: f64 = (0..3)
                        .map(|k| (j[t + 1][joint][k] - j[t][joint][k]).powi(2))
                        .sum::<f64>()
                        .sqrt();
                    assert!(d < 1e-6, "{name}: joint {joint} slides {d} m at frame {t}");
                }
            }
        }
        // Most of the time both feet stand: a dance, not a run.
        let share = planted_frames as f64 / (4.0 * m.len() as f64);
        assert!(share > 0.5, "{name}: feet planted {share:.2} of the time");
    }
}

#[test]
fn the_body_always_stands_on_a_foot_and_never_sinks_into_the_floor() {
    let rest = smplx_rest_joints_f64();
    for (name, m) in sample_dances() {
        let j = m.joints();
        for (t, (c, jt)) in m.contacts.iter().zip(&j).enumerate() {
            let c = *c;
            assert!(c.iter().all(|&x| x == 0.0 || x == 1.0), "{name}: {c:?}");
            assert!(
                c[0] == 1.0 || c[1] == 1.0,
                "{name}: frame {t} has no foot on the floor"
            );
            for &joint in &FEET {
                let above = jt[joint][1] - rest[joint][1];
                assert!(
                    above > -1e-6,
                    "{name}: frame {t} joint {joint} is {above} m below the floor"
                );
            }
            // Pelvis above the feet by at least a bent leg, at most a straight one.
            let hip_height = jt[0][1] - rest[10][1];
            assert!(
                (0.6..=0.95).contains(&hip_height),
                "{name}: frame {t} pelvis at {hip_height} m"
            );
        }
    }
}

fn rot(aa: &[f64; 3]) -> Rotation3<f64> {
    Rotation3::from_scaled_axis(Vector3::new(aa[0], aa[1], aa[2]))
}

#[test]
fn joint_angles_stay_inside_human_ranges() {
    // Largest rotation away from the rest pose, radians, per GCDance joint.
    let mut max = [1.0; 52];
    for (j, lim) in [
        (0, 0.6), // pelvis tilt (checked on its tilt below, yaw is free)
        (1, 1.9),
        (2, 1.9),
        (3, 0.5),
        (4, 2.5),
        (5, 2.5),
        (6, 0.5),
        (9, 0.5),
        (7, 0.9),
        (8, 0.9),
        (10, 0.1),
        (11, 0.1),
        (12, 0.5),
        (15, 0.6),
        (13, 0.6),
        (14, 0.6),
        (16, 2.7),
        (17, 2.7),
        (18, 2.4),
        (19, 2.4),
        (20, 1.1),
        (21, 1.1),
    ] {
        max[j] = lim;
    }
    for (name, m) in sample_dances() {
        for (t, p) in m.poses.iter().enumerate() {
            for (j, aa) in p.iter().enumerate() {
                let r = rot(aa);
                let angle = if j == 0 {
                    // Tilt of the pelvis: angle between its up axis and the world's.
                    (r * Vector3::y())
                        .dot(&Vector3::y())
                        .clamp(-1.0, 1.0)
                        .acos()
                } else {
                    r.angle()
                };
                assert!(
                    angle <= max[j] + 1e-9,
                    "{name}: frame {t} joint {j} at {angle} rad"
                );
            }
            // Knees are hinges that only flex (about +x).
            for k in [4, 5] {
                let aa = p[k];
                assert!(
                    aa[1].abs() < 1e-9 && aa[2].abs() < 1e-9,
                    "{name}: knee {k} {aa:?}"
                );
                assert!(
                    (0.1..=2.5).contains(&aa[0]),
                    "{name}: frame {t} knee {k} flexion {}",
                    aa[0]
                );
            }
            // Elbows bend forward only: left flexion is −y, right +y (SMPL-X T-pose).
            assert!(
                rot(&p[18]).scaled_axis().y <= 1e-9,
                "{name}: frame {t} left elbow hyperextends"
            );
            assert!(
                rot(&p[19]).scaled_axis().y >= -1e-9,
                "{name}: frame {t} right elbow hyperextends"
            );
        }
    }
}

#[test]
fn nothing_jumps_between_frames() {
    for (name, m) in sample_dances() {
        let j = m.joints();
        for t in 1..m.len() {
            for (k, (now, before)) in j[t].iter().zip(&j[t - 1]).enumerate() {
                let d: f64 = (0..3)
                    .map(|a| (now[a] - before[a]).powi(2))
                    .sum::<f64>()
                    .sqrt();
                // The renderer's governor holds 4.5 m/s (0.15 m/frame): fast hands,
                // never a teleport.
                assert!(
                    d < 0.16,
                    "{name}: joint {k} moves {d} m between frames {} and {t}",
                    t - 1
                );
            }
            let dp: f64 = (0..3)
                .map(|a| (m.trans[t][a] - m.trans[t - 1][a]).powi(2))
                .sum::<f64>()
                .sqrt();
            assert!(dp < 0.05, "{name}: pelvis moves {dp} m at frame {t}");
        }
    }
}
