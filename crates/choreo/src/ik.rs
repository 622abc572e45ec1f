//! Analytic leg inverse kinematics on the SMPL-X skeleton, so planted feet stay exactly
//! where the foot planner put them and the pelvis height always matches the legs.
//!
//! The knee is a pure hinge about its local x axis (flexion moves the ankle backward,
//! as in SMPL-X), the hip takes the swing and a knee-direction twist, and the ankle
//! takes whatever is left to give the foot its planned world orientation.

use dancebot_motion::skeleton::{smplx_rest_joints_f64, smplx_rest_offsets};
use nalgebra::{Rotation3, Vector3};

use crate::pose::rx;

/// Smallest knee flexion the solver uses (rad): legs never lock straight.
pub const KNEE_MIN: f64 = 0.12;
/// Largest knee flexion (rad).
pub const KNEE_MAX: f64 = 2.5;

/// SMPL-X joint indices of one leg.
#[derive(Debug, Clone, Copy)]
pub struct LegJoints {
    pub hip: usize,
    pub knee: usize,
    pub ankle: usize,
    pub foot: usize,
}

pub const LEFT_LEG: LegJoints = LegJoints {
    hip: 1,
    knee: 4,
    ankle: 7,
    foot: 10,
};
pub const RIGHT_LEG: LegJoints = LegJoints {
    hip: 2,
    knee: 5,
    ankle: 8,
    foot: 11,
};

/// Rest-pose vectors of one leg (metres, y-up).
#[derive(Debug, Clone)]
pub struct Leg {
    pub joints: LegJoints,
    /// Pelvis joint → hip joint.
    pub hip_from_pelvis: Vector3<f64>,
    /// Hip → knee.
    thigh: Vector3<f64>,
    /// Knee → ankle.
    shin: Vector3<f64>,
    /// Rest ankle position (world, trans = 0).
    pub rest_ankle: Vector3<f64>,
    /// Ankle → foot joint.
    pub ankle_to_foot: Vector3<f64>,
}

/// A solved leg: local rotations of hip, knee and ankle, and how far the ankle ended up
/// from its target (0 unless the target was out of reach).
#[derive(Debug, Clone)]
pub struct LegSolution {
    pub hip: Rotation3<f64>,
    pub knee: Rotation3<f64>,
    pub ankle: Rotation3<f64>,
    #[cfg_attr(not(test), allow(dead_code))]
    pub miss_m: f64,
}

impl Leg {
    pub fn new(joints: LegJoints) -> Leg {
        let off = smplx_rest_offsets().map(|o| Vector3::new(o[0], o[1], o[2]));
        let rest = smplx_rest_joints_f64();
        Leg {
            joints,
            hip_from_pelvis: off[joints.hip],
            thigh: off[joints.knee],
            shin: off[joints.ankle],
            rest_ankle: Vector3::from(rest[joints.ankle]),
            ankle_to_foot: off[joints.foot],
        }
    }

    /// Hip-to-ankle distance at a knee flexion.
    fn reach(&self, knee: f64) -> f64 {
        (self.thigh + rx(knee) * self.shin).norm()
    }

    /// Farthest hip-to-ankle distance the solver will use (knee at [`KNEE_MIN`]).
    pub fn max_reach(&self) -> f64 {
        self.reach(KNEE_MIN)
    }

    /// Knee flexion giving hip-to-ankle distance `d` (reach falls monotonically with
    /// flexion on [0, KNEE_MAX] for this skeleton), clamped to the allowed range.
    fn knee_for(&self, d: f64) -> f64 {
        if d >= self.reach(KNEE_MIN) {
            return KNEE_MIN;
        }
        if d <= self.reach(KNEE_MAX) {
            return KNEE_MAX;
        }
        let (mut lo, mut hi) = (KNEE_MIN, KNEE_MAX);
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            if self.reach(mid) > d {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        0.5 * (lo + hi)
    }

    /// Solves the leg for a pelvis pose, an ankle target, the wanted world orientation
    /// of the foot, and the world direction the knee should point (roughly forward).
    pub fn solve(
        &self,
        pelvis_pos: &Vector3<f64>,
        pelvis_rot: &Rotation3<f64>,
        ankle_target: &Vector3<f64>,
        foot_rot: &Rotation3<f64>,
        knee_dir: &Vector3<f64>,
    ) -> LegSolution {
        let hip_pos = pelvis_pos + pelvis_rot * self.hip_from_pelvis;
        let to_ankle = ankle_target - hip_pos;
        let knee = self.knee_for(to_ankle.norm());
        let knee_rot = rx(knee);
        // Hip→ankle in the thigh's frame, and the knee's forward direction there.
        let v = self.thigh + knee_rot * self.shin;
        let frame = |along: &Vector3<f64>, fwd: &Vector3<f64>| {
            let e1 = along.normalize();
            let e2 = (fwd - e1 * e1.dot(fwd)).normalize();
            nalgebra::Matrix3::from_columns(&[e1, e2, e1.cross(&e2)])
        };
        let local = frame(&v, &Vector3::z());
        let world = frame(&to_ankle, knee_dir);
        let thigh_world = Rotation3::from_matrix_unchecked(world * local.transpose());
        let hip = pelvis_rot.inverse() * thigh_world;
        let shin_world = thigh_world * knee_rot;
        let ankle = shin_world.inverse() * foot_rot;
        let reached = hip_pos + thigh_world * v;
        LegSolution {
            hip,
            knee: knee_rot,
            ankle,
            miss_m: (reached - ankle_target).norm(),
        }
    }

    /// Highest pelvis height (y) at which this leg still reaches an ankle target with the
    /// knee at [`KNEE_MIN`], for a given pelvis horizontal position and rotation.
    pub fn max_pelvis_y(
        &self,
        pelvis_xz: (f64, f64),
        pelvis_rot: &Rotation3<f64>,
        ankle_target: &Vector3<f64>,
    ) -> f64 {
        let h = pelvis_rot * self.hip_from_pelvis;
        let dx = pelvis_xz.0 + h.x - ankle_target.x;
        let dz = pelvis_xz.1 + h.z - ankle_target.z;
        let r = self.max_reach();
        let horiz2 = dx * dx + dz * dz;
        let up = (r * r - horiz2).max(0.0).sqrt();
        ankle_target.y + up - h.y
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pose::ry;
    use dancebot_motion::fk::fk_from_local;
    use dancebot_motion::skeleton::N_SMPLX;
    use nalgebra::Matrix3;

    fn fk_leg(
        leg: &Leg,
        pelvis: &Vector3<f64>,
        prot: &Rotation3<f64>,
        s: &LegSolution,
    ) -> dancebot_motion::fk::FkFrame {
        let mut local = [Matrix3::identity(); N_SMPLX];
        local[0] = *prot.matrix();
        local[leg.joints.hip] = *s.hip.matrix();
        local[leg.joints.knee] = *s.knee.matrix();
        local[leg.joints.ankle] = *s.ankle.matrix();
        let rest0 = Vector3::from(smplx_rest_joints_f64()[0]);
        let trans = pelvis - rest0;
        fk_from_local(&local, &[trans.x, trans.y, trans.z])
    }

    #[test]
    fn official_fk_puts_the_ankle_on_target_with_the_planned_foot() {
        for (joints, side) in [(LEFT_LEG, 1.0), (RIGHT_LEG, -1.0)] {
            let leg = Leg::new(joints);
            let pelvis = Vector3::new(0.03, -0.42, 0.05);
            let prot = ry(0.3) * rx(0.1);
            let target = leg.rest_ankle + Vector3::new(side * 0.12, 0.05, 0.2);
            let foot = ry(-0.4);
            let s = leg.solve(&pelvis, &prot, &target, &foot, &(ry(0.2) * Vector3::z()));
            assert!(s.miss_m < 1e-9, "miss {}", s.miss_m);
            let f = fk_leg(&leg, &pelvis, &prot, &s);
            assert!((f.positions[joints.ankle] - target).norm() < 1e-9);
            assert!((f.rotations[joints.ankle] - foot.matrix()).norm() < 1e-9);
            // The knee points the asked way: forward of the hip-ankle line.
            let knee = f.positions[joints.knee];
            let mid = 0.5 * (f.positions[joints.hip] + target);
            assert!((knee - mid).dot(&(ry(0.2) * Vector3::z())) > 0.0);
        }
    }

    #[test]
    fn out_of_reach_targets_are_reported_not_hidden() {
        let leg = Leg::new(LEFT_LEG);
        let pelvis = Vector3::from(smplx_rest_joints_f64()[0]);
        let target = leg.rest_ankle - Vector3::new(0.0, 0.3, 0.0);
        let s = leg.solve(
            &pelvis,
            &Rotation3::identity(),
            &target,
            &Rotation3::identity(),
            &Vector3::z(),
        );
        assert!(s.miss_m > 0.25);
        assert!((s.knee.angle() - KNEE_MIN).abs() < 1e-12);
    }

    #[test]
    fn max_pelvis_height_is_exactly_reachable() {
        let leg = Leg::new(RIGHT_LEG);
        let prot = ry(-0.2);
        let target = leg.rest_ankle + Vector3::new(-0.1, 0.0, 0.15);
        let y = leg.max_pelvis_y((0.0, 0.0), &prot, &target);
        let pelvis = Vector3::new(0.0, y, 0.0);
        let s = leg.solve(
            &pelvis,
            &prot,
            &target,
            &Rotation3::identity(),
            &Vector3::z(),
        );
        assert!(s.miss_m < 1e-6);
        assert!((s.knee.angle() - KNEE_MIN).abs() < 1e-6);
    }
}
