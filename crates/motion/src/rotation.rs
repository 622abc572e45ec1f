//! Rotation conversions: axis-angle, matrix, quaternion (w, x, y, z), 6D (pytorch3d:
//! the first two ROWS of the matrix, Gram-Schmidt decode) and slerp, all in f64.
//!
//! Quaternion/axis-angle follow pytorch3d `rotation_conversions.py`: the matrix →
//! quaternion candidate selection of v0.7.5 (commit 2f11ddc5), and `quaternion_to_axis_angle`
//! with atan2 and a sinc series near 0. pytorch3d <= 0.7.5 does not force w >= 0, so its
//! `matrix_to_axis_angle` can return angles in (π, 2π); [`matrix_to_quaternion_p3d075`] and
//! [`ax_from_6v_p3d075`] reproduce that, the plain functions standardise (v0.7.6 and later).
//! Both describe the same rotation.

use nalgebra::{Matrix3, Quaternion, UnitQuaternion, Vector3};

/// Below this angle the sinc ratios switch to their Taylor series (pytorch3d uses 1e-6).
const SMALL_ANGLE: f64 = 1e-6;

/// `sin(θ/2)/θ`, accurate near 0.
fn sin_half_over_angle(angle: f64) -> f64 {
    if angle.abs() < SMALL_ANGLE {
        0.5 - angle * angle / 48.0
    } else {
        (angle * 0.5).sin() / angle
    }
}

fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

/// Axis-angle (axis × angle, radians) → rotation matrix (Rodrigues, with series near 0).
pub fn axis_angle_to_matrix(aa: &Vector3<f64>) -> Matrix3<f64> {
    let theta2 = aa.norm_squared();
    let theta = theta2.sqrt();
    // a = sin θ / θ, b = (1 - cos θ) / θ²: exact forms lose digits near 0.
    let (a, b) = if theta < 1e-4 {
        (1.0 - theta2 / 6.0, 0.5 - theta2 / 24.0)
    } else {
        (theta.sin() / theta, (1.0 - theta.cos()) / theta2)
    };
    let k = skew(aa);
    Matrix3::identity() + k * a + k * k * b
}

/// Rodrigues exactly as GC `vis.py` `SMPLX_Skeleton.batch_rodrigues`: angle = ‖r + 1e-8‖
/// (1e-8 added to each component), axis = r / angle, R = I + sin K + (1 − cos) K². Kept
/// bit-faithful (not the exact series) so FK matches the official output.
pub fn rodrigues_official(r: &Vector3<f64>) -> Matrix3<f64> {
    let angle = (r + Vector3::repeat(1e-8)).norm();
    let axis = r / angle;
    let k = skew(&axis);
    Matrix3::identity() + k * angle.sin() + k * k * (1.0 - angle.cos())
}

/// Axis-angle → quaternion (w, x, y, z), w >= 0 for angles <= π.
pub fn axis_angle_to_quaternion(aa: &Vector3<f64>) -> Quaternion<f64> {
    let angle = aa.norm();
    let k = sin_half_over_angle(angle);
    Quaternion::new((angle * 0.5).cos(), aa.x * k, aa.y * k, aa.z * k)
}

/// Quaternion (w, x, y, z) → axis-angle, as pytorch3d `quaternion_to_axis_angle`: the
/// angle is 2·atan2(‖v‖, w), so a quaternion with w < 0 gives an angle above π.
pub fn quaternion_to_axis_angle(q: &Quaternion<f64>) -> Vector3<f64> {
    let v = q.imag();
    let half = v.norm().atan2(q.w);
    let angle = 2.0 * half;
    v / sin_half_over_angle(angle)
}

/// `max(0, x).sqrt()` with a zero subgradient, as pytorch3d `_sqrt_positive_part`.
fn sqrt_positive_part(x: f64) -> f64 {
    if x > 0.0 {
        x.sqrt()
    } else {
        0.0
    }
}

/// Matrix → quaternion exactly as pytorch3d 0.7.5 `matrix_to_quaternion`: the candidate
/// built from the largest of the four |q_i| (divided by 2·max(|q_i|, 0.1)). Not
/// standardised: the largest component is the positive one, so w may be negative.
pub fn matrix_to_quaternion_p3d075(m: &Matrix3<f64>) -> Quaternion<f64> {
    let (m00, m01, m02) = (m[(0, 0)], m[(0, 1)], m[(0, 2)]);
    let (m10, m11, m12) = (m[(1, 0)], m[(1, 1)], m[(1, 2)]);
    let (m20, m21, m22) = (m[(2, 0)], m[(2, 1)], m[(2, 2)]);
    let q_abs = [
        sqrt_positive_part(1.0 + m00 + m11 + m22),
        sqrt_positive_part(1.0 + m00 - m11 - m22),
        sqrt_positive_part(1.0 - m00 + m11 - m22),
        sqrt_positive_part(1.0 - m00 - m11 + m22),
    ];
    let rows = [
        [q_abs[0] * q_abs[0], m21 - m12, m02 - m20, m10 - m01],
        [m21 - m12, q_abs[1] * q_abs[1], m10 + m01, m02 + m20],
        [m02 - m20, m10 + m01, q_abs[2] * q_abs[2], m12 + m21],
        [m10 - m01, m20 + m02, m21 + m12, q_abs[3] * q_abs[3]],
    ];
    // torch.argmax returns the first maximum on ties; so does this scan.
    let mut best = 0;
    for i in 1..4 {
        if q_abs[i] > q_abs[best] {
            best = i;
        }
    }
    let d = 2.0 * q_abs[best].max(0.1);
    let r = rows[best];
    Quaternion::new(r[0] / d, r[1] / d, r[2] / d, r[3] / d)
}

/// Flips a quaternion to w >= 0 (pytorch3d `standardize_quaternion`).
pub fn standardize_quaternion(q: &Quaternion<f64>) -> Quaternion<f64> {
    if q.w < 0.0 {
        -q
    } else {
        *q
    }
}

/// Matrix → quaternion (w, x, y, z), standardised to w >= 0 (pytorch3d >= 0.7.6).
pub fn matrix_to_quaternion(m: &Matrix3<f64>) -> Quaternion<f64> {
    standardize_quaternion(&matrix_to_quaternion_p3d075(m))
}

/// Quaternion (w, x, y, z, any norm > 0) → rotation matrix.
pub fn quaternion_to_matrix(q: &Quaternion<f64>) -> Matrix3<f64> {
    UnitQuaternion::from_quaternion(*q)
        .to_rotation_matrix()
        .into_inner()
}

/// Matrix → axis-angle with angle in [0, π] (pytorch3d >= 0.7.6).
pub fn matrix_to_axis_angle(m: &Matrix3<f64>) -> Vector3<f64> {
    quaternion_to_axis_angle(&matrix_to_quaternion(m))
}

/// Matrix → axis-angle as pytorch3d 0.7.5 returns it (angle may be in (π, 2π)).
pub fn matrix_to_axis_angle_p3d075(m: &Matrix3<f64>) -> Vector3<f64> {
    quaternion_to_axis_angle(&matrix_to_quaternion_p3d075(m))
}

/// Matrix → 6D: the first two rows, row-major (R00, R01, R02, R10, R11, R12).
pub fn matrix_to_6d(m: &Matrix3<f64>) -> [f64; 6] {
    [
        m[(0, 0)],
        m[(0, 1)],
        m[(0, 2)],
        m[(1, 0)],
        m[(1, 1)],
        m[(1, 2)],
    ]
}

/// 6D → matrix by Gram-Schmidt (pytorch3d `rotation_6d_to_matrix`): b1 = a1/‖a1‖,
/// b2 = normalize(a2 − (b1·a2) b1), b3 = b1 × b2, rows (b1, b2, b3). Degenerate input
/// (a zero or parallel pair) gives NaN, as in pytorch3d; callers validate.
pub fn rotation_6d_to_matrix(d: &[f64; 6]) -> Matrix3<f64> {
    let a1 = Vector3::new(d[0], d[1], d[2]);
    let a2 = Vector3::new(d[3], d[4], d[5]);
    let b1 = a1 / a1.norm();
    let b2 = a2 - b1 * b1.dot(&a2);
    let b2 = b2 / b2.norm();
    let b3 = b1.cross(&b2);
    Matrix3::from_rows(&[b1.transpose(), b2.transpose(), b3.transpose()])
}

/// Axis-angle → 6D (GC `ax_to_6v`).
pub fn ax_to_6v(aa: &Vector3<f64>) -> [f64; 6] {
    matrix_to_6d(&axis_angle_to_matrix(aa))
}

/// 6D → axis-angle with angle in [0, π] (GC `ax_from_6v` under pytorch3d >= 0.7.6).
pub fn ax_from_6v(d: &[f64; 6]) -> Vector3<f64> {
    matrix_to_axis_angle(&rotation_6d_to_matrix(d))
}

/// 6D → axis-angle as GC `ax_from_6v` gives under pytorch3d 0.7.4/0.7.5.
pub fn ax_from_6v_p3d075(d: &[f64; 6]) -> Vector3<f64> {
    matrix_to_axis_angle_p3d075(&rotation_6d_to_matrix(d))
}

/// Spherical linear interpolation along the shorter arc (t = 0 gives `a`, 1 gives `b`).
pub fn slerp(a: &UnitQuaternion<f64>, b: &UnitQuaternion<f64>, t: f64) -> UnitQuaternion<f64> {
    let mut qb = *b.quaternion();
    let mut cos = a.quaternion().dot(&qb);
    if cos < 0.0 {
        qb = -qb;
        cos = -cos;
    }
    let qa = *a.quaternion();
    if cos > 1.0 - 1e-12 {
        // Nearly equal: linear interpolation avoids dividing by sin(≈0).
        return UnitQuaternion::from_quaternion(qa * (1.0 - t) + qb * t);
    }
    let theta = cos.min(1.0).acos();
    let s = theta.sin();
    let wa = ((1.0 - t) * theta).sin() / s;
    let wb = (t * theta).sin() / s;
    UnitQuaternion::from_quaternion(qa * wa + qb * wb)
}

/// Minimal rotation taking unit vector `from` onto unit vector `to`. Antiparallel input
/// turns by π about an axis perpendicular to `from`.
pub fn rotation_between(from: &Vector3<f64>, to: &Vector3<f64>) -> UnitQuaternion<f64> {
    let f = from.normalize();
    let t = to.normalize();
    match UnitQuaternion::rotation_between(&f, &t) {
        Some(q) => q,
        None => {
            // Antiparallel: any axis perpendicular to f works; pick the most stable one.
            let helper = if f.x.abs() < 0.9 {
                Vector3::x()
            } else {
                Vector3::y()
            };
            let axis = nalgebra::Unit::new_normalize(f.cross(&helper));
            UnitQuaternion::from_axis_angle(&axis, std::f64::consts::PI)
        }
    }
}

/// The rotation that maps the frame spanned by (`p_from`, `l_from`) onto the one spanned
/// by (`p_to`, `l_to`): the primary axes align exactly, the secondary ones as well as the
/// primary constraint allows. Used to align a trunk segment by its spine and hip/shoulder
/// line.
pub fn rotation_between_frames(
    p_from: &Vector3<f64>,
    l_from: &Vector3<f64>,
    p_to: &Vector3<f64>,
    l_to: &Vector3<f64>,
) -> UnitQuaternion<f64> {
    let frame = |p: &Vector3<f64>, l: &Vector3<f64>| -> Option<Matrix3<f64>> {
        let a = p.try_normalize(1e-12)?;
        let b = (l - a * a.dot(l)).try_normalize(1e-12)?;
        Some(Matrix3::from_columns(&[a, b, a.cross(&b)]))
    };
    match (frame(p_from, l_from), frame(p_to, l_to)) {
        (Some(f), Some(t)) => UnitQuaternion::from_matrix(&(t * f.transpose())),
        _ => rotation_between(p_from, p_to),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn aa_strategy() -> impl Strategy<Value = Vector3<f64>> {
        // Angles up to just below π so the axis-angle round trip is unique.
        (
            -1.0f64..1.0,
            -1.0f64..1.0,
            -1.0f64..1.0,
            0.0f64..(std::f64::consts::PI - 1e-6),
        )
            .prop_filter("nonzero axis", |(x, y, z, _)| x * x + y * y + z * z > 1e-6)
            .prop_map(|(x, y, z, a)| Vector3::new(x, y, z).normalize() * a)
    }

    fn is_rotation(m: &Matrix3<f64>) -> bool {
        (m * m.transpose() - Matrix3::identity()).abs().max() < 1e-12
            && (m.determinant() - 1.0).abs() < 1e-12
    }

    proptest! {
        #[test]
        fn axis_angle_matrix_round_trip(aa in aa_strategy()) {
            let m = axis_angle_to_matrix(&aa);
            prop_assert!(is_rotation(&m));
            let back = matrix_to_axis_angle(&m);
            prop_assert!((back - aa).abs().max() < 1e-9, "{aa:?} -> {back:?}");
        }

        #[test]
        fn quaternion_round_trip(aa in aa_strategy()) {
            let q = axis_angle_to_quaternion(&aa);
            prop_assert!((q.norm() - 1.0).abs() < 1e-12);
            prop_assert!((quaternion_to_axis_angle(&q) - aa).abs().max() < 1e-9);
            let m = quaternion_to_matrix(&q);
            prop_assert!((m - axis_angle_to_matrix(&aa)).abs().max() < 1e-12);
            let q2 = matrix_to_quaternion(&m);
            prop_assert!((q2.coords - q.coords).abs().max() < 1e-12);
        }

        #[test]
        fn sixd_round_trip(aa in aa_strategy()) {
            let d = ax_to_6v(&aa);
            let m = rotation_6d_to_matrix(&d);
            prop_assert!((m - axis_angle_to_matrix(&aa)).abs().max() < 1e-12);
            prop_assert!((ax_from_6v(&d) - aa).abs().max() < 1e-9);
            // The 0.7.5 variant is the same rotation even when its angle exceeds π.
            let m75 = axis_angle_to_matrix(&ax_from_6v_p3d075(&d));
            prop_assert!((m75 - m).abs().max() < 1e-9);
        }

        #[test]
        fn gram_schmidt_gives_a_rotation(v in proptest::array::uniform6(-3.0f64..3.0)) {
            let a1 = Vector3::new(v[0], v[1], v[2]);
            let a2 = Vector3::new(v[3], v[4], v[5]);
            prop_assume!(a1.norm() > 1e-3 && a1.normalize().cross(&a2).norm() > 1e-3);
            let m = rotation_6d_to_matrix(&v);
            prop_assert!(is_rotation(&m));
            // Decoding is idempotent: encoding the result and decoding again changes nothing.
            let m2 = rotation_6d_to_matrix(&matrix_to_6d(&m));
            prop_assert!((m2 - m).abs().max() < 1e-12);
        }

        #[test]
        fn slerp_hits_ends_and_middle(a in aa_strategy(), b in aa_strategy()) {
            let qa = UnitQuaternion::from_quaternion(axis_angle_to_quaternion(&a));
            let qb = UnitQuaternion::from_quaternion(axis_angle_to_quaternion(&b));
            prop_assert!(slerp(&qa, &qb, 0.0).angle_to(&qa) < 1e-7);
            prop_assert!(slerp(&qa, &qb, 1.0).angle_to(&qb) < 1e-7);
            let mid = slerp(&qa, &qb, 0.5);
            let total = qa.angle_to(&qb);
            prop_assert!((mid.angle_to(&qa) - total / 2.0).abs() < 1e-7);
            prop_assert!((mid.angle_to(&qb) - total / 2.0).abs() < 1e-7);
        }
    }

    #[test]
    fn official_rodrigues_is_identity_at_zero_and_close_elsewhere() {
        assert!(
            (rodrigues_official(&Vector3::zeros()) - Matrix3::identity())
                .abs()
                .max()
                < 1e-15
        );
        let r = Vector3::new(0.3, -0.2, 0.9);
        assert!(
            (rodrigues_official(&r) - axis_angle_to_matrix(&r))
                .abs()
                .max()
                < 1e-7
        );
    }

    #[test]
    fn rotation_between_handles_antiparallel() {
        let q = rotation_between(&Vector3::x(), &-Vector3::x());
        assert!((q * Vector3::x() + Vector3::x()).norm() < 1e-12);
        let q = rotation_between(&Vector3::z(), &Vector3::y());
        assert!((q * Vector3::z() - Vector3::y()).norm() < 1e-12);
    }
}
