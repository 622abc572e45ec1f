//! Turns placed moves into frames: a global key timeline on the beat clock, a foot
//! planner that keeps a foot fixed whenever it stands and steps it along a
//! [`Swing`] (lift, travel, land) late in the key interval, and leg IK so the pelvis and
//! legs agree.

use dancebot_motion::fk::fk_from_local;
use dancebot_motion::skeleton::{gcdance_to_smplx, smplx_rest_joints_f64, N_SMPLX};
use dancebot_motion::{Motion, MotionFormat, N_JOINTS};
use nalgebra::{Matrix3, Rotation3, Vector3};
use std::f64::consts::PI;

use crate::ik::{Leg, LEFT_LEG, RIGHT_LEG};
use crate::plan::Placed;
use crate::pose::{
    left_arm_rotations, mirror, neck_rotations, pelvis_rotation, right_arm_rotations, ry, rz,
    spine_rotations, Foot, Pose,
};
use crate::rhythm::Rhythm;
use crate::style::Style;
use crate::swing::Swing;
use crate::vocab::Move;

/// How far the pelvis moves over the standing foot when the other one is off the floor,
/// as a fraction of the half distance between the feet.
const WEIGHT_SHIFT: f64 = 0.8;
/// Share of the flat-foot ankle rotation a foot in the air lets go of: none below
/// [`ANKLE_RELAX_FROM`] metres of lift (a foot near the floor stays flat, so its toes do
/// not scrape along it on the way up and it lands flat), all of it
/// [`ANKLE_RELAX_LIFT`] metres higher.
const ANKLE_RELAX: f64 = 0.6;
const ANKLE_RELAX_FROM: f64 = 0.04;
const ANKLE_RELAX_LIFT: f64 = 0.16;
/// Deepest pelvis lowering below standing (m).
const MAX_DROP: f64 = 0.16;
/// σ of the pelvis path low-pass, frames.
const PELVIS_SMOOTH_FRAMES: f64 = 2.5;
/// Fastest any joint may move, metres per frame (4.5 m/s at 30 fps).
const MAX_JOINT_STEP_M: f64 = 0.15;
/// Keys closer than this (beats) are merged: the later one wins.
const MIN_KEY_GAP: f64 = 0.2;
/// Softness of the pelvis-height limit (m): the pelvis eases into the legs' reach
/// instead of hitting it.
const REACH_SOFTNESS: f64 = 0.04;

/// A key on the song's beat clock.
#[derive(Debug, Clone, PartialEq)]
pub struct Key {
    pub beat: f64,
    pub pose: Pose,
    /// Bounce depth (m) around this key.
    pub bounce: f64,
}

/// The key timeline of a whole song: intro from neutral, every placed move's keys (the
/// first key of the next move closes the previous one, which makes the transition), and
/// a return to neutral at the end.
pub fn timeline(
    rhythm: &Rhythm,
    vocab: &[Move],
    placed: &[Placed],
    style: &Style,
    tempo_bpm: f64,
) -> Vec<Key> {
    let unit = if tempo_bpm > style.half_time_above_bpm {
        2.0
    } else {
        1.0
    };
    let (u0, u_end) = rhythm.beat_span();
    let mut keys = vec![Key {
        beat: u0.min(0.0) - 1.0,
        pose: Pose::NEUTRAL,
        bounce: 0.0,
    }];
    let push = |keys: &mut Vec<Key>, k: Key| {
        let last = keys.last().expect("timeline starts with a key");
        if k.beat - last.beat < MIN_KEY_GAP {
            if keys.len() > 1 {
                keys.pop();
            } else {
                return;
            }
        }
        keys.push(k);
    };
    for p in placed {
        let m = &vocab[p.move_id];
        let src = if p.mirrored {
            m.mirrored_keys()
        } else {
            m.keys.clone()
        };
        let bounce = style.bounce * (0.6 + 0.8 * p.energy);
        let end = p.start_beat + p.n_beats - 1e-9;
        'cycles: for rep in 0.. {
            for (kb, pose) in &src {
                let beat = p.start_beat + (rep as f64 * m.beats + kb) * unit;
                if beat >= end {
                    break 'cycles;
                }
                push(
                    &mut keys,
                    Key {
                        beat,
                        pose: pose.scaled(p.size).carried(style.posture, style.arm_lift),
                        bounce,
                    },
                );
            }
        }
    }
    let last = keys.last().map(|k| k.beat).unwrap_or(u0);
    push(
        &mut keys,
        Key {
            beat: u_end.max(last + 1.0) + 0.5,
            pose: Pose::NEUTRAL,
            bounce: 0.0,
        },
    );
    split_double_steps(keys)
}

/// A foot is busy between two keys unless it stays planted on the same spot.
fn busy(a: &Foot, b: &Foot) -> bool {
    !(a.same_place(b) && a.grounded() && b.grounded())
}

fn grounded(f: Foot) -> Foot {
    Foot { lift: 0.0, ..f }
}

/// Where both feet would leave the floor between two keys (at a move change), insert
/// keys so that they step one after the other and the dancer always stands on one.
fn split_double_steps(keys: Vec<Key>) -> Vec<Key> {
    let mut out: Vec<Key> = Vec::with_capacity(keys.len());
    for (i, b) in keys.iter().enumerate() {
        if i > 0 {
            let a = &keys[i - 1];
            let (al, ar, bl, br) = (a.pose.left, a.pose.right, b.pose.left, b.pose.right);
            if busy(&al, &bl) && busy(&ar, &br) {
                // The foot in the air lands first; else the foot that will be lifted
                // goes last; else the left goes first.
                let left_first = if !al.grounded() {
                    true
                } else if !ar.grounded() {
                    false
                } else {
                    bl.grounded()
                };
                let (first_b, second_a, second_b) = if left_first {
                    (bl, ar, br)
                } else {
                    (br, al, bl)
                };
                let third = !first_b.grounded();
                let phases = if third { 3.0 } else { 2.0 };
                let mut mids: Vec<(Foot, Foot)> = vec![(grounded(first_b), second_a)];
                if third {
                    mids.push((grounded(first_b), second_b));
                }
                for (j, (f, s)) in mids.into_iter().enumerate() {
                    let frac = (j + 1) as f64 / phases;
                    let mut pose = a.pose.lerp_upper(&b.pose, frac);
                    let (l, r) = if left_first { (f, s) } else { (s, f) };
                    pose.left = l;
                    pose.right = r;
                    out.push(Key {
                        beat: a.beat + frac * (b.beat - a.beat),
                        pose,
                        bounce: a.bounce + frac * (b.bounce - a.bounce),
                    });
                }
            }
        }
        out.push(b.clone());
    }
    out
}

fn smoothstep(s: f64) -> f64 {
    s * s * (3.0 - 2.0 * s)
}

/// Key-to-key easing: zero velocity at every key (so movement accents land on the
/// beats); `sharpness` 1 dwells on the keys and snaps between them.
fn ease(s: f64, sharpness: f64) -> f64 {
    let a = smoothstep(s);
    a + (smoothstep(a) - a) * sharpness
}

/// One foot at one instant.
#[derive(Debug, Clone, Copy)]
struct FootNow {
    foot: Foot,
    /// On the floor and still (the contact flag).
    planted: bool,
    /// The foot leaves its place or changes its lift between the two keys.
    busy: bool,
    /// Middle of its swing, as a fraction of the key interval (the weight leans over
    /// the other foot most then).
    swing_mid: f64,
}

/// Clearance of a step: the genre's step height, less for short steps.
fn clearance(a: &Foot, b: &Foot, step_height: f64) -> f64 {
    let dist = ((b.dx - a.dx).powi(2) + (b.dz - a.dz).powi(2)).sqrt();
    let turn = (b.yaw - a.yaw).abs();
    step_height * (dist / 0.15 + turn / 0.6).clamp(0.5, 1.0)
}

/// The foot at fraction `s` of a key interval of `interval_s` seconds. A foot that
/// keeps its place stands; one that only changes its lift rises or sinks in place over
/// the interval; one that goes elsewhere stands until its [`Swing`] must start and
/// lands on the next key.
fn foot_now(a: &Foot, b: &Foot, s: f64, interval_s: f64, step_height: f64) -> FootNow {
    if !busy(a, b) {
        return FootNow {
            foot: *a,
            planted: true,
            busy: false,
            swing_mid: 0.5,
        };
    }
    if a.same_place(b) {
        let e = smoothstep(s);
        return FootNow {
            foot: Foot {
                lift: a.lift + (b.lift - a.lift) * e,
                ..*a
            },
            planted: false,
            busy: true,
            swing_mid: 0.5,
        };
    }
    let sw = Swing::new(a, b, clearance(a, b, step_height), interval_s);
    let share = (sw.duration_s / interval_s.max(1e-9)).min(1.0);
    let start = 1.0 - share;
    let (p, lift) = sw.at((s - start).max(0.0) * interval_s);
    let lerp = |x: f64, y: f64| x + (y - x) * p;
    FootNow {
        foot: Foot {
            dx: lerp(a.dx, b.dx),
            dz: lerp(a.dz, b.dz),
            yaw: lerp(a.yaw, b.yaw),
            lift,
        },
        planted: a.grounded() && s <= start,
        busy: true,
        swing_mid: 1.0 - 0.5 * share,
    }
}

/// How far the weight leans away from a busy foot at `s`: 0 at both keys, 1 in the
/// middle of its swing.
fn lean(f: &FootNow, s: f64) -> f64 {
    let m = f.swing_mid.clamp(1e-6, 1.0 - 1e-6);
    let x = if s < m {
        0.5 * s / m
    } else {
        0.5 + 0.5 * (s - m) / (1.0 - m)
    };
    (PI * x).sin().powi(2)
}

/// Which way the weight leans at a key: +1 over the left foot, −1 over the right.
fn key_weight(p: &Pose) -> f64 {
    match (p.left.grounded(), p.right.grounded()) {
        (true, false) => 1.0,
        (false, true) => -1.0,
        _ => 0.0,
    }
}

/// Polynomial smooth minimum: never above `min(a, b)`, smooth where they cross.
fn smooth_min(a: f64, b: f64, k: f64) -> f64 {
    let h = (k - (a - b).abs()).max(0.0) / k;
    a.min(b) - h * h * k * 0.25
}

/// Everything about a frame except the pelvis height and the legs.
struct FrameState {
    up: Pose,
    lf: FootNow,
    rf: FootNow,
    ank: [Vector3<f64>; 2],
    facing: f64,
    prot: Rotation3<f64>,
    pxz: [f64; 2],
    y_want: f64,
}

/// Gaussian low-pass (σ in frames, edges held), for the pelvis's horizontal path.
fn gaussian_smooth(x: &[f64], sigma: f64) -> Vec<f64> {
    let r = (3.0 * sigma).ceil() as isize;
    let w: Vec<f64> = (-r..=r)
        .map(|k| (-((k * k) as f64) / (2.0 * sigma * sigma)).exp())
        .collect();
    let n = x.len() as isize;
    (0..n)
        .map(|t| {
            let (mut acc, mut sum) = (0.0, 0.0);
            for (k, wk) in (-r..=r).zip(&w) {
                acc += wk * x[(t + k).clamp(0, n - 1) as usize];
                sum += wk;
            }
            acc / sum
        })
        .collect()
}

/// What every frame of one render shares: the beat clock, the keys, the style, the legs'
/// IK, the SMPL-X rest joints and the finger pose.
struct Renderer<'a> {
    rhythm: &'a Rhythm,
    keys: &'a [Key],
    style: &'a Style,
    legs: [Leg; 2],
    rest: [Vector3<f64>; N_SMPLX],
    hands: [Rotation3<f64>; 30],
}

impl Renderer<'_> {
    /// Frame `f`'s plan before the pelvis path is smoothed: the eased upper body, the
    /// feet, the ankle targets, the pelvis's wanted position and rotation.
    fn plan_frame(&self, f: usize, fps: f64) -> FrameState {
        let (rhythm, keys, style, legs, rest) =
            (self.rhythm, self.keys, self.style, &self.legs, &self.rest);
        let u = rhythm
            .beat_at(f as f64 / fps)
            .clamp(keys[0].beat, keys[keys.len() - 1].beat);
        let i = (keys.partition_point(|k| k.beat <= u)).clamp(1, keys.len() - 1) - 1;
        let (a, b) = (&keys[i], &keys[i + 1]);
        let s = ((u - a.beat) / (b.beat - a.beat)).clamp(0.0, 1.0);
        // Sharp hits need time to dwell: on short key intervals (fast tempi) the easing
        // softens so hands do not whip faster than a dancer's.
        let interval_s = rhythm.time_at(b.beat) - rhythm.time_at(a.beat);
        let sharpness = style.sharpness * ((interval_s - 0.25) / 0.3).clamp(0.0, 1.0);
        let e = ease(s, sharpness);
        let up = a.pose.lerp_upper(&b.pose, e);

        let lf = foot_now(&a.pose.left, &b.pose.left, s, interval_s, style.step_height);
        let rf = foot_now(
            &a.pose.right,
            &b.pose.right,
            s,
            interval_s,
            style.step_height,
        );
        let ankle = |leg: &Leg, ft: &Foot| leg.rest_ankle + Vector3::new(ft.dx, ft.lift, ft.dz);
        let ank = [ankle(&legs[0], &lf.foot), ankle(&legs[1], &rf.foot)];

        // Weight over the standing foot, plus a lean away from a stepping foot.
        let base_w = {
            let (wa, wb) = (key_weight(&a.pose), key_weight(&b.pose));
            wa + (wb - wa) * smoothstep(s)
        };
        let w = base_w
            + (1.0 - base_w.abs())
                * match (lf.busy, rf.busy) {
                    (true, false) => -lean(&lf, s),
                    (false, true) => lean(&rf, s),
                    _ => 0.0,
                };
        let rest_mid = 0.5 * (legs[0].rest_ankle + legs[1].rest_ankle);
        let mid = 0.5 * (ank[0] + ank[1]);
        let half = 0.5 * (ank[0] - ank[1]);
        let facing = 0.5 * (lf.foot.yaw + rf.foot.yaw);
        let offset = ry(facing) * Vector3::new(up.sway, 0.0, up.fwd);
        let px = rest[0].x + (mid.x - rest_mid.x) + WEIGHT_SHIFT * w * half.x + offset.x;
        let pz = rest[0].z + (mid.z - rest_mid.z) + WEIGHT_SHIFT * w * half.z + offset.z;
        let prot = pelvis_rotation(up.hip, facing);

        let bounce_depth = a.bounce + (b.bounce - a.bounce) * e;
        let phase = (2.0 * PI * u).cos();
        let bounce = bounce_depth
            * if style.bounce_down_on_beat {
                0.5 * (1.0 + phase)
            } else {
                0.5 * (1.0 - phase)
            };
        // Knees bend at most this far below standing: deeper pliés force the ankles
        // past a human's dorsiflexion.
        let y_want = rest[0].y - (style.stance_drop + up.drop + bounce).min(MAX_DROP);
        FrameState {
            up,
            lf,
            rf,
            ank,
            facing,
            prot,
            pxz: [px, pz],
            y_want,
        }
    }

    /// The pelvis at its smoothed horizontal position, as high as wanted but eased
    /// under the legs' reach.
    fn pelvis_position(&self, st: &FrameState, px: f64, pz: f64) -> Vector3<f64> {
        let y_reach = self
            .legs
            .iter()
            .zip(&st.ank)
            .map(|(leg, t)| leg.max_pelvis_y((px, pz), &st.prot, t))
            .fold(f64::INFINITY, f64::min);
        let py = smooth_min(st.y_want, y_reach - 0.005, REACH_SOFTNESS);
        Vector3::new(px, py, pz)
    }

    /// Local rotations with the pelvis and the legs solved by IK; the rest at identity.
    fn lower_body(&self, st: &FrameState, pelvis: &Vector3<f64>) -> [Rotation3<f64>; N_JOINTS] {
        let (facing, prot, ank) = (st.facing, st.prot, &st.ank);
        let mut local = [Rotation3::identity(); N_JOINTS];
        local[0] = prot;
        for (leg, (ft, target)) in self
            .legs
            .iter()
            .zip([(&st.lf.foot, &ank[0]), (&st.rf.foot, &ank[1])])
        {
            let knee_dir = ry(0.5 * (facing + ft.yaw)) * Vector3::z();
            let sol = leg.solve(pelvis, &prot, target, &ry(ft.yaw), &knee_dir);
            local[leg.joints.hip] = sol.hip;
            local[leg.joints.knee] = sol.knee;
            local[leg.joints.ankle] = relaxed_ankle(
                leg,
                &prot,
                &sol,
                target,
                ft.lift,
                self.rest[leg.joints.foot].y,
            );
        }
        local
    }

    /// Speed governor: where a sharp hit would move some joint faster than a dancer can
    /// (arm swings at fast tempi), the upper body eases toward the pose instead of
    /// snapping to it. The legs are left alone, so the feet stay planted. Returns the
    /// upper body used and the world joints, for the next frame.
    fn govern_speed(
        &self,
        local: &mut [Rotation3<f64>; N_JOINTS],
        mut up: Pose,
        t: &[f64; 3],
        prev: Option<&(Pose, [Vector3<f64>; N_SMPLX])>,
    ) -> (Pose, [Vector3<f64>; N_SMPLX]) {
        let mut joints = world_joints(local, t);
        if let Some((pu, pj)) = prev {
            for _ in 0..4 {
                let step = max_step(&joints, pj);
                if step <= MAX_JOINT_STEP_M {
                    break;
                }
                up = pu.lerp_upper(&up, 0.97 * MAX_JOINT_STEP_M / step);
                set_upper_body(local, &up, &self.hands);
                joints = world_joints(local, t);
            }
        }
        (up, joints)
    }
}

/// Renders `n_frames` frames at 30 fps.
pub fn render(
    rhythm: &Rhythm,
    keys: &[Key],
    style: &Style,
    n_frames: usize,
    generator: &str,
) -> Motion {
    let renderer = Renderer {
        rhythm,
        keys,
        style,
        legs: [Leg::new(LEFT_LEG), Leg::new(RIGHT_LEG)],
        rest: smplx_rest_joints_f64().map(Vector3::from),
        hands: hand_rotations(style.finger_curl),
    };
    let fps = dancebot_motion::GCDANCE_FPS;
    let mut poses = Vec::with_capacity(n_frames);
    let mut trans = Vec::with_capacity(n_frames);
    let mut contacts = Vec::with_capacity(n_frames);

    let states: Vec<FrameState> = (0..n_frames).map(|f| renderer.plan_frame(f, fps)).collect();

    // The weight shift can turn quickly where a move change splits a beat into two
    // steps; a light low-pass of the pelvis's horizontal path keeps it human. The legs
    // are solved afterwards, so the feet are unaffected.
    let xs = gaussian_smooth(
        &states.iter().map(|s| s.pxz[0]).collect::<Vec<_>>(),
        PELVIS_SMOOTH_FRAMES,
    );
    let zs = gaussian_smooth(
        &states.iter().map(|s| s.pxz[1]).collect::<Vec<_>>(),
        PELVIS_SMOOTH_FRAMES,
    );
    let mut prev: Option<(Pose, [Vector3<f64>; N_SMPLX])> = None;
    for (st, (px, pz)) in states.iter().zip(xs.into_iter().zip(zs)) {
        let pelvis = renderer.pelvis_position(st, px, pz);
        let mut local = renderer.lower_body(st, &pelvis);
        set_upper_body(&mut local, &st.up, &renderer.hands);
        let t = pelvis - renderer.rest[0];
        let t = [t.x, t.y, t.z];
        prev = Some(renderer.govern_speed(&mut local, st.up, &t, prev.as_ref()));

        poses.push(local.map(|r| {
            let v = r.scaled_axis();
            [v.x, v.y, v.z]
        }));
        trans.push(t);
        let (cl, cr) = (
            f32::from(u8::from(st.lf.planted)),
            f32::from(u8::from(st.rf.planted)),
        );
        contacts.push([cl, cr, cl, cr]);
    }
    Motion {
        fps,
        poses,
        trans,
        contacts,
        format: MotionFormat::Generated {
            generator: generator.to_string(),
        },
    }
}

/// Torso, head, arms and hands of `up` into the local rotations.
fn set_upper_body(local: &mut [Rotation3<f64>; N_JOINTS], up: &Pose, hands: &[Rotation3<f64>; 30]) {
    let [s1, s2, s3] = spine_rotations(up.chest);
    local[3] = s1;
    local[6] = s2;
    local[9] = s3;
    let [neck, head] = neck_rotations(up.head);
    local[12] = neck;
    local[15] = head;
    let [lc, ls, le, lw] = left_arm_rotations(&up.l_arm);
    let [rc, rs, re, rw] = right_arm_rotations(&up.r_arm);
    for (j, r) in [
        (13, lc),
        (16, ls),
        (18, le),
        (20, lw),
        (14, rc),
        (17, rs),
        (19, re),
        (21, rw),
    ] {
        local[j] = r;
    }
    local[22..].copy_from_slice(hands);
}

/// World joint positions (official SMPL-X FK) of GCDance local rotations.
fn world_joints(local: &[Rotation3<f64>; N_JOINTS], trans: &[f64; 3]) -> [Vector3<f64>; N_SMPLX] {
    let mut m = [Matrix3::identity(); N_SMPLX];
    for (j, r) in local.iter().enumerate() {
        m[gcdance_to_smplx(j)] = *r.matrix();
    }
    fk_from_local(&m, trans).positions
}

/// Largest distance any joint moved between two frames.
fn max_step(a: &[Vector3<f64>; N_SMPLX], b: &[Vector3<f64>; N_SMPLX]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(p, q)| (p - q).norm())
        .fold(0.0, f64::max)
}

/// A foot in the air is not held flat: the ankle relaxes part of the way toward the
/// shin (pointed toes behind, flexed toes in a kick), as long as the toes stay above the
/// floor. Planted feet (`lift` 0) stay flat.
fn relaxed_ankle(
    leg: &Leg,
    pelvis_rot: &Rotation3<f64>,
    sol: &crate::ik::LegSolution,
    ankle_pos: &Vector3<f64>,
    lift: f64,
    floor_y: f64,
) -> Rotation3<f64> {
    let k = ANKLE_RELAX * ((lift - ANKLE_RELAX_FROM) / ANKLE_RELAX_LIFT).clamp(0.0, 1.0);
    if k <= 0.0 {
        return sol.ankle;
    }
    let toe_y = |k: f64| {
        let r = Rotation3::identity().slerp(&sol.ankle, 1.0 - k);
        (ankle_pos + pelvis_rot * sol.hip * sol.knee * r * leg.ankle_to_foot).y
    };
    // Relax as far as the toes stay clear of the floor (toe height is monotonic in k
    // over this range for a foot pointing down-and-forward).
    let clear = floor_y + 0.005;
    let k = if toe_y(k) >= clear {
        k
    } else if toe_y(0.0) < clear {
        0.0
    } else {
        let (mut lo, mut hi) = (0.0, k);
        for _ in 0..30 {
            let mid = 0.5 * (lo + hi);
            if toe_y(mid) >= clear {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        lo
    };
    Rotation3::identity().slerp(&sol.ankle, 1.0 - k)
}

/// Finger joints (GCDance 22..51: left index, middle, pinky, ring, thumb × 3, then the
/// right hand): a relaxed curl, more at the middle knuckle.
fn hand_rotations(curl: f64) -> [Rotation3<f64>; 30] {
    let share = [0.7, 1.0, 0.8];
    let mut out = [Rotation3::identity(); 30];
    for finger in 0..5 {
        for seg in 0..3 {
            let c = curl * share[seg] * if finger == 4 { 0.3 } else { 1.0 };
            // Left fingers point along +x with the palm down: flexion turns them to −y.
            let left = rz(-c);
            out[finger * 3 + seg] = left;
            out[15 + finger * 3 + seg] = mirror(&left);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn easing_hits_the_keys_with_zero_velocity() {
        for sharp in [0.0, 0.5, 1.0] {
            assert_eq!(ease(0.0, sharp), 0.0);
            assert!((ease(1.0, sharp) - 1.0).abs() < 1e-12);
            let h = 1e-6;
            assert!(ease(h, sharp) / h < 1e-3);
            assert!((1.0 - ease(1.0 - h, sharp)) / h < 1e-3);
            // Monotonic.
            let mut prev = 0.0;
            for k in 1..=100 {
                let v = ease(k as f64 / 100.0, sharp);
                assert!(v >= prev);
                prev = v;
            }
        }
    }

    #[test]
    fn smooth_min_never_exceeds_min() {
        for (a, b) in [(0.0, 0.0), (1.0, 0.99), (-0.3, 0.2), (0.5, -0.5)] {
            let m = smooth_min(a, b, 0.04);
            assert!(m <= a.min(b) + 1e-15);
            assert!(m >= a.min(b) - 0.01);
        }
    }

    #[test]
    fn double_steps_are_split_so_one_foot_always_stands() {
        let k = |beat: f64, l: Foot, r: Foot| Key {
            beat,
            pose: Pose {
                left: l,
                right: r,
                ..Pose::NEUTRAL
            },
            bounce: 0.0,
        };
        let keys = vec![
            k(0.0, Foot::at(0.0, 0.0).lifted(0.2), Foot::at(0.0, 0.0)),
            k(1.0, Foot::at(0.2, 0.0), Foot::at(-0.1, 0.0).lifted(0.1)),
            k(2.0, Foot::at(0.0, 0.3).lifted(0.2), Foot::at(0.0, 0.1)),
        ];
        let out = split_double_steps(keys);
        assert!(out.len() > 3);
        for w in out.windows(2) {
            let (a, b) = (&w[0].pose, &w[1].pose);
            assert!(
                !(busy(&a.left, &b.left) && busy(&a.right, &b.right)),
                "{w:?}"
            );
            assert!(w[0].beat < w[1].beat);
        }
    }
}
