//! golden/fk: the official SMPLX_Skeleton (float32 CPU torch).

use crate::common::{max_abs_diff, npy};
use dancebot_motion::fk::{fk_frame, fk_positions};
use dancebot_motion::rotation::rodrigues_official;
use dancebot_motion::skeleton::{SMPLX_PARENTS, SMPLX_REST_JOINTS};
use nalgebra::Vector3;

fn poses() -> (Vec<[[f64; 3]; 52]>, Vec<[f64; 3]>) {
    let (p, shape) = npy("fk/poses156.npy");
    assert_eq!(shape, vec![8, 156]);
    let (r, _) = npy("fk/root.npy");
    let poses = (0..8)
        .map(|n| std::array::from_fn(|j| std::array::from_fn(|k| p[156 * n + 3 * j + k])))
        .collect();
    let roots = (0..8)
        .map(|n| [r[3 * n], r[3 * n + 1], r[3 * n + 2]])
        .collect();
    (poses, roots)
}

#[test]
fn rest_joints_and_parents_are_the_golden_bytes() {
    let (j, shape) = npy("fk/rest_joints.npy");
    assert_eq!(shape, vec![55, 3]);
    let ours: Vec<f64> = SMPLX_REST_JOINTS
        .iter()
        .flatten()
        .map(|&v| f64::from(v))
        .collect();
    // Bit-exact: the table is the float32 file.
    assert_eq!(max_abs_diff(&ours, &j), 0.0);
    let (p, _) = npy("fk/parents55.npy");
    let ours: Vec<f64> = SMPLX_PARENTS.iter().map(|&v| f64::from(v)).collect();
    assert_eq!(ours, p);
    let (p52, _) = npy("fk/parents52_smplh.npy");
    let ours: Vec<f64> = dancebot_motion::skeleton::GCDANCE_PARENTS
        .iter()
        .map(|&v| f64::from(v))
        .collect();
    assert_eq!(ours, p52);
}

#[test]
fn rodrigues_matches_official_rotmats() {
    let (p, _) = npy("fk/poses165.npy");
    let (r, shape) = npy("fk/rotmats55.npy");
    assert_eq!(shape, vec![8, 55, 3, 3]);
    let mut worst = 0f64;
    for n in 0..8 {
        for j in 0..55 {
            let o = 165 * n + 3 * j;
            let m = rodrigues_official(&Vector3::new(p[o], p[o + 1], p[o + 2]));
            let flat: Vec<f64> = (0..3)
                .flat_map(|a| (0..3).map(move |b| m[(a, b)]))
                .collect();
            let o = (55 * n + j) * 9;
            worst = worst.max(max_abs_diff(&flat, &r[o..o + 9]));
        }
    }
    eprintln!("fk golden: rotmats55 {worst:e}");
    assert!(worst < 1e-6, "rotmats off by {worst:e}");
}

#[test]
fn fk_matches_official_joints55_f32_and_f64() {
    let (poses, roots) = poses();
    let (j32, shape) = npy("fk/joints55.npy");
    assert_eq!(shape, vec![8, 55, 3]);
    let (j64, _) = npy("fk/joints55_f64.npy");
    let ours: Vec<f64> = poses
        .iter()
        .zip(&roots)
        .flat_map(|(p, r)| fk_positions(p, r).into_iter().flatten())
        .collect();
    let d32 = max_abs_diff(&ours, &j32);
    let d64 = max_abs_diff(&ours, &j64);
    eprintln!("fk golden: vs f32 {d32:e}, vs f64 {d64:e}");
    assert!(d32 < 1e-5, "vs f32 reference {d32:e}");
    // Same algorithm as the f64 reference run; measured 5.4e-8 (the reference's inputs
    // went through float32), far below the f32-vs-f64 spread of 1.9e-7.
    assert!(d64 < 1e-6, "vs f64 reference {d64:e}");
}

#[test]
fn fk_from_6d_path_matches_joints55_from_6d() {
    let (d, _) = npy("fk/rot6d_52.npy");
    let (roots, _) = npy("fk/root.npy");
    let (j_ref, _) = npy("fk/joints55_from_6d.npy");
    let mut ours = Vec::new();
    for n in 0..8 {
        let pose: [[f64; 3]; 52] = std::array::from_fn(|j| {
            let v: [f64; 6] = std::array::from_fn(|k| d[(52 * n + j) * 6 + k]);
            let a = dancebot_motion::rotation::ax_from_6v(&v);
            [a.x, a.y, a.z]
        });
        let r = [roots[3 * n], roots[3 * n + 1], roots[3 * n + 2]];
        ours.extend(fk_positions(&pose, &r).into_iter().flatten());
    }
    let diff = max_abs_diff(&ours, &j_ref);
    eprintln!("fk golden: joints55_from_6d {diff:e}");
    assert!(diff < 1e-5, "{diff:e}");
}

#[test]
fn rest_pose_puts_pelvis_at_j0_plus_root() {
    let zero = [[0.0; 3]; 52];
    let f = fk_frame(&zero, &[1.0, 2.0, 3.0]);
    for (i, p) in f.positions.iter().enumerate() {
        let j = SMPLX_REST_JOINTS[i];
        let want = Vector3::new(
            f64::from(j[0]) + 1.0,
            f64::from(j[1]) + 2.0,
            f64::from(j[2]) + 3.0,
        );
        assert!((p - want).norm() < 1e-7, "joint {i}");
    }
}
