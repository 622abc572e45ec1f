//! A keyframe pose in dancer terms (feet on the floor, pelvis offsets, torso and arm
//! angles) and its conversion to SMPL-X local joint rotations.
//!
//! Conventions (SMPL-X rest, y-up): the dancer faces +z, +x is the dancer's **left**.
//! Angles are radians. Everything is authored for the left side; [`Pose::mirrored`]
//! swaps sides, so every move has a mirrored variant for free.

use nalgebra::{Matrix3, Rotation3, Vector3};

/// One foot: ankle offset on the floor from its rest position, heading, and lift.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Foot {
    /// Sideways offset of the ankle from its rest position, metres (+ = dancer's left).
    pub dx: f64,
    /// Forward offset, metres.
    pub dz: f64,
    /// Heading of the foot, radians (+ = toes turned to the dancer's left).
    pub yaw: f64,
    /// Height of the ankle above its standing height, metres. 0 = planted.
    pub lift: f64,
}

impl Foot {
    pub const fn at(dx: f64, dz: f64) -> Foot {
        Foot {
            dx,
            dz,
            yaw: 0.0,
            lift: 0.0,
        }
    }
    pub const fn turned(self, yaw: f64) -> Foot {
        Foot { yaw, ..self }
    }
    pub const fn lifted(self, lift: f64) -> Foot {
        Foot { lift, ..self }
    }
    fn mirrored(self) -> Foot {
        Foot {
            dx: -self.dx,
            yaw: -self.yaw,
            ..self
        }
    }
    /// Same place on the floor (a foot that keeps its place stays planted).
    pub fn same_place(&self, o: &Foot) -> bool {
        (self.dx - o.dx).abs() < 1e-6
            && (self.dz - o.dz).abs() < 1e-6
            && (self.yaw - o.yaw).abs() < 1e-6
    }
    pub fn grounded(&self) -> bool {
        self.lift.abs() < 1e-6
    }
}

/// One arm, described for the left side; the right arm uses the same meanings mirrored.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Arm {
    /// Upper-arm elevation: −π/2 hanging down, 0 horizontal, π/2 straight up.
    pub elev: f64,
    /// Upper-arm azimuth: 0 out to the side, π/2 straight forward, more = across the body,
    /// negative = behind.
    pub azim: f64,
    /// Twist about the upper arm, which picks the plane the elbow bends in.
    pub twist: f64,
    /// Elbow flexion, 0 straight.
    pub elbow: f64,
    /// Wrist flexion toward the palm (negative = extension, the "peacock" hand).
    pub wrist: f64,
}

impl Arm {
    /// Relaxed, hanging slightly away from the body with soft elbows.
    pub const REST: Arm = Arm {
        elev: -1.25,
        azim: 0.15,
        twist: 0.0,
        elbow: 0.25,
        wrist: 0.0,
    };
    pub const fn new(elev: f64, azim: f64, elbow: f64) -> Arm {
        Arm {
            elev,
            azim,
            twist: 0.0,
            elbow,
            wrist: 0.0,
        }
    }
    pub const fn twist(self, twist: f64) -> Arm {
        Arm { twist, ..self }
    }
    pub const fn wrist(self, wrist: f64) -> Arm {
        Arm { wrist, ..self }
    }
    fn lerp(&self, o: &Arm, s: f64) -> Arm {
        Arm {
            elev: lerp(self.elev, o.elev, s),
            azim: lerp(self.azim, o.azim, s),
            twist: lerp(self.twist, o.twist, s),
            elbow: lerp(self.elbow, o.elbow, s),
            wrist: lerp(self.wrist, o.wrist, s),
        }
    }
    /// Scaled about `base`, kept inside the joint ranges (an elbow never hyperextends).
    fn scaled_from(&self, base: &Arm, k: f64) -> Arm {
        let a = base.lerp(self, k);
        Arm {
            elev: a.elev.clamp(-1.5, 1.5),
            elbow: a.elbow.clamp(0.0, 2.3),
            wrist: a.wrist.clamp(-1.0, 1.0),
            ..a
        }
    }
}

/// A keyframe: feet, pelvis, torso, head and arms.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    pub left: Foot,
    pub right: Foot,
    /// Pelvis shift toward the dancer's left (m), on top of the automatic weight shift.
    pub sway: f64,
    /// Pelvis shift forward (m).
    pub fwd: f64,
    /// Pelvis lowered (m, knees bend), on top of the genre's stance depth.
    pub drop: f64,
    /// Pelvis rotation: [tilt forward, turn left, roll (left hip up)].
    pub hip: [f64; 3],
    /// Torso relative to the pelvis: [bend forward, twist left, lean left].
    pub chest: [f64; 3],
    /// Head relative to the torso: [nod down, turn left, tilt left].
    pub head: [f64; 3],
    pub l_arm: Arm,
    pub r_arm: Arm,
}

impl Default for Pose {
    fn default() -> Pose {
        Pose::NEUTRAL
    }
}

fn lerp(a: f64, b: f64, s: f64) -> f64 {
    a + (b - a) * s
}
fn lerp3(a: [f64; 3], b: [f64; 3], s: f64) -> [f64; 3] {
    [
        lerp(a[0], b[0], s),
        lerp(a[1], b[1], s),
        lerp(a[2], b[2], s),
    ]
}

impl Pose {
    /// Standing, feet under the hips, arms relaxed.
    pub const NEUTRAL: Pose = Pose {
        left: Foot::at(0.0, 0.0),
        right: Foot::at(0.0, 0.0),
        sway: 0.0,
        fwd: 0.0,
        drop: 0.0,
        hip: [0.0; 3],
        chest: [0.0; 3],
        head: [0.0; 3],
        l_arm: Arm::REST,
        r_arm: Arm::REST,
    };

    /// Left and right swapped through the body's mid-plane.
    pub fn mirrored(&self) -> Pose {
        let m = |v: [f64; 3]| [v[0], -v[1], -v[2]];
        Pose {
            left: self.right.mirrored(),
            right: self.left.mirrored(),
            sway: -self.sway,
            fwd: self.fwd,
            drop: self.drop,
            hip: m(self.hip),
            chest: m(self.chest),
            head: m(self.head),
            l_arm: self.r_arm,
            r_arm: self.l_arm,
        }
    }

    /// Upper-body blend (feet are handled by the foot planner, never blended).
    pub fn lerp_upper(&self, o: &Pose, s: f64) -> Pose {
        Pose {
            left: self.left,
            right: self.right,
            sway: lerp(self.sway, o.sway, s),
            fwd: lerp(self.fwd, o.fwd, s),
            drop: lerp(self.drop, o.drop, s),
            hip: lerp3(self.hip, o.hip, s),
            chest: lerp3(self.chest, o.chest, s),
            head: lerp3(self.head, o.head, s),
            l_arm: self.l_arm.lerp(&o.l_arm, s),
            r_arm: self.r_arm.lerp(&o.r_arm, s),
        }
    }

    /// The pose with a genre's carriage added: a torso offset and a lift of both arms.
    pub fn carried(&self, torso: [f64; 3], arm_lift: f64) -> Pose {
        let lift = |a: Arm| Arm {
            elev: (a.elev + arm_lift).clamp(-1.5, 1.5),
            ..a
        };
        Pose {
            chest: [
                self.chest[0] + torso[0],
                self.chest[1] + torso[1],
                self.chest[2] + torso[2],
            ],
            l_arm: lift(self.l_arm),
            r_arm: lift(self.r_arm),
            ..*self
        }
    }

    /// Upper-body movement scaled about the neutral pose by `k` (energy and genre size).
    pub fn scaled(&self, k: f64) -> Pose {
        let n = Pose::NEUTRAL;
        let s3 = |v: [f64; 3]| v.map(|x| x * k);
        Pose {
            sway: self.sway * k,
            fwd: self.fwd * k,
            drop: self.drop * k,
            hip: s3(self.hip),
            chest: s3(self.chest),
            head: s3(self.head),
            l_arm: self.l_arm.scaled_from(&n.l_arm, k),
            r_arm: self.r_arm.scaled_from(&n.r_arm, k),
            ..*self
        }
    }
}

/// Rotation about a world/parent axis.
pub fn rx(a: f64) -> Rotation3<f64> {
    Rotation3::from_axis_angle(&Vector3::x_axis(), a)
}
pub fn ry(a: f64) -> Rotation3<f64> {
    Rotation3::from_axis_angle(&Vector3::y_axis(), a)
}
pub fn rz(a: f64) -> Rotation3<f64> {
    Rotation3::from_axis_angle(&Vector3::z_axis(), a)
}

/// Reflection through the body's mid-plane (x → −x) applied to a rotation.
pub fn mirror(r: &Rotation3<f64>) -> Rotation3<f64> {
    let m = Matrix3::from_diagonal(&Vector3::new(-1.0, 1.0, 1.0));
    Rotation3::from_matrix_unchecked(m * r.matrix() * m)
}

/// Pelvis world rotation for a facing (yaw) and the pose's hip angles.
pub fn pelvis_rotation(hip: [f64; 3], facing: f64) -> Rotation3<f64> {
    ry(facing + hip[1]) * rx(hip[0]) * rz(-hip[2])
}

/// Bend forward, twist left, lean left, as one rotation (applied in that parent frame).
fn bend_twist_lean(v: [f64; 3]) -> Rotation3<f64> {
    ry(v[1]) * rx(v[0]) * rz(-v[2])
}

/// Share of the torso rotation taken by spine1, spine2, spine3.
const SPINE_SHARE: [f64; 3] = [0.35, 0.35, 0.3];
/// Share of the head rotation taken by neck and head.
const NECK_SHARE: [f64; 2] = [0.4, 0.6];

/// Local rotations of spine1/2/3 (SMPL-X 3, 6, 9).
pub fn spine_rotations(chest: [f64; 3]) -> [Rotation3<f64>; 3] {
    SPINE_SHARE.map(|f| bend_twist_lean(chest.map(|x| x * f)))
}

/// Local rotations of neck and head (SMPL-X 12, 15).
pub fn neck_rotations(head: [f64; 3]) -> [Rotation3<f64>; 2] {
    NECK_SHARE.map(|f| bend_twist_lean(head.map(|x| x * f)))
}

/// Local rotations of collar, shoulder, elbow, wrist for a LEFT arm.
pub fn left_arm_rotations(a: &Arm) -> [Rotation3<f64>; 4] {
    let (se, ce) = a.elev.sin_cos();
    let (sa, ca) = a.azim.sin_cos();
    let dir = Vector3::new(ce * ca, se, ce * sa);
    // The collar takes part of a raise above the shoulder and of a reach forward,
    // as the shoulder girdle does.
    let collar = ry(-0.2 * a.azim.clamp(0.0, 1.6)) * rz(0.3 * a.elev.max(0.0));
    let local_dir = collar.inverse() * dir;
    let swing = Rotation3::rotation_between(&Vector3::x(), &local_dir)
        // Exactly opposite (arm straight across the chest): swing about the vertical.
        .unwrap_or_else(|| ry(std::f64::consts::PI));
    let shoulder = swing * rx(a.twist);
    let elbow = ry(-a.elbow);
    let wrist = rz(-a.wrist);
    [collar, shoulder, elbow, wrist]
}

/// The same for a RIGHT arm described with left-side meanings.
pub fn right_arm_rotations(a: &Arm) -> [Rotation3<f64>; 4] {
    left_arm_rotations(a).map(|r| mirror(&r))
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::FRAC_PI_2;

    #[test]
    fn arm_direction_follows_elevation_and_azimuth() {
        // Upper arm of the rest T-pose points along +x; rotate it by collar*shoulder.
        let upper = |a: &Arm| {
            let r = left_arm_rotations(a);
            (r[0] * r[1]) * Vector3::x()
        };
        let down = upper(&Arm::new(-FRAC_PI_2 + 1e-9, 0.0, 0.0));
        assert!(
            (down - Vector3::new(0.0, -1.0, 0.0)).norm() < 1e-6,
            "{down}"
        );
        let fwd = upper(&Arm::new(0.0, FRAC_PI_2, 0.0));
        assert!((fwd - Vector3::new(0.0, 0.0, 1.0)).norm() < 1e-9, "{fwd}");
        let up = upper(&Arm::new(FRAC_PI_2, 0.0, 0.0));
        assert!((up - Vector3::new(0.0, 1.0, 0.0)).norm() < 1e-9, "{up}");
    }

    #[test]
    fn elbow_of_a_hanging_arm_bends_forward() {
        let r = left_arm_rotations(&Arm::new(-FRAC_PI_2 + 1e-9, 0.0, FRAC_PI_2));
        let forearm = (r[0] * r[1] * r[2]) * Vector3::x();
        assert!((forearm - Vector3::z()).norm() < 1e-6, "{forearm}");
        // And the right arm mirrors: its forearm also points forward.
        let r = right_arm_rotations(&Arm::new(-FRAC_PI_2 + 1e-9, 0.0, FRAC_PI_2));
        let forearm = (r[0] * r[1] * r[2]) * -Vector3::x();
        assert!((forearm - Vector3::z()).norm() < 1e-6, "{forearm}");
    }

    #[test]
    fn mirroring_twice_is_identity_and_swaps_sides() {
        let p = Pose {
            left: Foot::at(0.2, 0.1).turned(0.3),
            sway: 0.05,
            chest: [0.1, 0.2, 0.3],
            l_arm: Arm::new(0.5, 1.0, 0.2),
            ..Pose::NEUTRAL
        };
        let m = p.mirrored();
        assert_eq!(m.right.dx, -0.2);
        assert_eq!(m.right.yaw, -0.3);
        assert_eq!(m.r_arm, p.l_arm);
        assert_eq!(m.chest, [0.1, -0.2, -0.3]);
        assert_eq!(m.mirrored(), p);
    }

    #[test]
    fn spine_and_neck_shares_add_up() {
        assert!((SPINE_SHARE.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        assert!((NECK_SHARE.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        // A pure forward bend splits into three forward bends summing to the total.
        let r = spine_rotations([0.6, 0.0, 0.0]);
        let total = r[0] * r[1] * r[2];
        assert!((total.angle() - 0.6).abs() < 1e-12);
    }
}
