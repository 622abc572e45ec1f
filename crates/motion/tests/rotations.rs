//! golden/rotations: scipy (f64) and pytorch3d references, tolerances of golden/README.md.

use crate::common::{max_abs_diff, npy};
use dancebot_motion::rotation::*;
use nalgebra::{Matrix3, Quaternion, Vector3};

fn rows3(v: &[f64]) -> Vec<Vector3<f64>> {
    v.chunks(3).map(Vector3::from_column_slice).collect()
}

fn mats(v: &[f64]) -> Vec<Matrix3<f64>> {
    // npy is C order: row-major 3x3.
    v.chunks(9).map(Matrix3::from_row_slice).collect()
}

fn flat(m: &Matrix3<f64>) -> Vec<f64> {
    (0..3)
        .flat_map(|r| (0..3).map(move |c| m[(r, c)]))
        .collect()
}

#[test]
fn axis_angle_to_matrix_quaternion_6d_match_scipy() {
    let (aa, shape) = npy("rotations/axis_angle.npy");
    assert_eq!(shape, vec![64, 3]);
    let (m_ref, _) = npy("rotations/matrix.npy");
    let (q_ref, _) = npy("rotations/quat_wxyz.npy");
    let (d_ref, _) = npy("rotations/rot6d.npy");
    let (angle, _) = npy("rotations/angle.npy");
    let mut worst = [0f64; 3];
    for (i, a) in rows3(&aa).iter().enumerate() {
        let m = axis_angle_to_matrix(a);
        worst[0] = worst[0].max(max_abs_diff(&flat(&m), &m_ref[9 * i..9 * i + 9]));
        let d = ax_to_6v(a);
        worst[1] = worst[1].max(max_abs_diff(&d, &d_ref[6 * i..6 * i + 6]));
        let q = axis_angle_to_quaternion(a);
        let qr = &q_ref[4 * i..4 * i + 4];
        let mut dq = max_abs_diff(&[q.w, q.i, q.j, q.k], qr);
        // At exactly π the sign of the reference is arbitrary (README).
        if (angle[i] - std::f64::consts::PI).abs() < 1e-9 {
            dq = dq.min(max_abs_diff(&[-q.w, -q.i, -q.j, -q.k], qr));
        }
        worst[2] = worst[2].max(dq);
    }
    eprintln!(
        "rotations golden: matrix {:e}, 6d {:e}, quaternion {:e}",
        worst[0], worst[1], worst[2]
    );
    assert!(worst[0] < 1e-12, "matrix {:e}", worst[0]);
    assert!(worst[1] < 1e-12, "6d {:e}", worst[1]);
    assert!(worst[2] < 1e-12, "quaternion {:e}", worst[2]);
}

#[test]
fn matrix_to_quaternion_and_axis_angle_match_scipy() {
    let (aa, _) = npy("rotations/axis_angle.npy");
    let (m_ref, _) = npy("rotations/matrix.npy");
    let (q_ref, _) = npy("rotations/quat_wxyz.npy");
    let (angle, _) = npy("rotations/angle.npy");
    let aa = rows3(&aa);
    for (i, m) in mats(&m_ref).iter().enumerate() {
        let q = matrix_to_quaternion(m);
        let qr = Quaternion::new(
            q_ref[4 * i],
            q_ref[4 * i + 1],
            q_ref[4 * i + 2],
            q_ref[4 * i + 3],
        );
        let near_pi = (angle[i] - std::f64::consts::PI).abs() < 1e-9;
        let dq = (q.coords - qr.coords).abs().max();
        let dq = if near_pi {
            dq.min((q.coords + qr.coords).abs().max())
        } else {
            dq
        };
        assert!(dq < 1e-12, "row {i}: quaternion off by {dq:e}");
        let back = matrix_to_axis_angle(m);
        // Near 0 and π compare rotations (README); elsewhere axis-angle values to 1e-9.
        if angle[i] < 1e-6 || angle[i] > std::f64::consts::PI - 1e-4 {
            let d = max_abs_diff(&flat(&axis_angle_to_matrix(&back)), &flat(m));
            assert!(d < 1e-12, "row {i}: rotation off by {d:e}");
        } else {
            let d = (back - aa[i]).abs().max();
            assert!(d < 1e-9, "row {i}: axis-angle off by {d:e}");
        }
    }
}

#[test]
fn gram_schmidt_and_ax_from_6v_match_pytorch3d_both_versions() {
    let (d, _) = npy("rotations/rand6d.npy");
    let (m_ref, _) = npy("rotations/rand6d_matrix.npy");
    let (q75, _) = npy("rotations/rand6d_quat_p3d075.npy");
    let (ax75, _) = npy("rotations/rand6d_ax_from_6v_p3d075.npy");
    let (ax76, _) = npy("rotations/rand6d_ax_from_6v_p3d076plus.npy");
    let (ax75_f32, _) = npy("rotations/rand6d_ax_from_6v_p3d075_f32.npy");
    let mut worst = [0f64; 5];
    for i in 0..64 {
        let v: [f64; 6] = std::array::from_fn(|k| d[6 * i + k]);
        let m = rotation_6d_to_matrix(&v);
        worst[0] = worst[0].max(max_abs_diff(&flat(&m), &m_ref[9 * i..9 * i + 9]));
        let q = matrix_to_quaternion_p3d075(&m);
        worst[1] = worst[1].max(max_abs_diff(&[q.w, q.i, q.j, q.k], &q75[4 * i..4 * i + 4]));
        let a75 = ax_from_6v_p3d075(&v);
        worst[2] = worst[2].max(max_abs_diff(a75.as_slice(), &ax75[3 * i..3 * i + 3]));
        let a76 = ax_from_6v(&v);
        worst[3] = worst[3].max(max_abs_diff(a76.as_slice(), &ax76[3 * i..3 * i + 3]));
        assert!(a76.norm() <= std::f64::consts::PI + 1e-12);
        // Rows 0..3 are near-degenerate (a2 ≈ c·a1): float32 rounding of the input moves
        // their Gram-Schmidt output, so only the well-conditioned rows are held to 1e-5.
        if i >= 4 {
            worst[4] = worst[4].max(max_abs_diff(a75.as_slice(), &ax75_f32[3 * i..3 * i + 3]));
        }
    }
    assert!(worst[0] < 1e-12, "gram-schmidt {:e}", worst[0]);
    assert!(worst[1] < 1e-12, "quaternion 0.7.5 {:e}", worst[1]);
    assert!(worst[2] < 1e-9, "ax_from_6v 0.7.5 {:e}", worst[2]);
    assert!(worst[3] < 1e-9, "ax_from_6v 0.7.6+ {:e}", worst[3]);
    // The f32 reference ran in float32: our f64 result agrees to f32 tolerance.
    assert!(worst[4] < 1e-5, "ax_from_6v 0.7.5 f32 {:e}", worst[4]);
    eprintln!("rotations golden worst: {worst:?}");
}
