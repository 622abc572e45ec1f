//! Primitive shapes fitted to a mesh's vertices, so a mesh gets the same capsules a box,
//! cylinder or sphere of its size gets (`model::capsules_of`): the oriented bounding box
//! on the vertices' principal axes (or on the mesh's own axes when those give a box no
//! bigger, as CAD parts usually are drawn axis-aligned), recognised as a cylinder when its
//! cross-section about one axis is round and as a sphere when it is round about all three.
//! Each fitted shape contains every vertex, so its capsules are never much smaller than
//! the mesh.

use nalgebra::{Isometry3, Matrix3, Point3, Rotation3, Translation3, UnitQuaternion, Vector3};

/// A primitive containing the mesh, in the mesh's frame (`frame` maps the primitive's own
/// frame into the mesh's: box axes, or the cylinder's axis along z).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Fitted {
    Box {
        frame: Isometry3<f64>,
        size: [f64; 3],
    },
    Cylinder {
        frame: Isometry3<f64>,
        radius: f64,
        length: f64,
    },
    Sphere {
        center: Point3<f64>,
        radius: f64,
    },
}

/// A round cross-section: its farthest vertex from the axis within this factor of the
/// half-width (a 12-sided prism is 1.035, a square 1.414).
const ROUND: f64 = 1.1;

/// The oriented bounding box of `vertices` (its frame and full sizes). Candidate axes: the
/// principal axes of the vertices' covariance and the mesh's own; the smaller box wins,
/// and the mesh's own unless the principal one is at least 1 % smaller.
pub fn obb(vertices: &[[f64; 3]]) -> (Isometry3<f64>, [f64; 3]) {
    let n = vertices.len().max(1) as f64;
    let pts: Vec<Vector3<f64>> = vertices.iter().map(|v| Vector3::from(*v)).collect();
    let mean = pts.iter().sum::<Vector3<f64>>() / n;
    let mut cov = Matrix3::zeros();
    for p in &pts {
        let d = p - mean;
        cov += d * d.transpose();
    }
    let mut axes = cov.symmetric_eigen().eigenvectors;
    if axes.determinant() < 0.0 {
        axes.set_column(2, &(-axes.column(2)));
    }
    let boxed = |r: &Matrix3<f64>| {
        let mut lo = Vector3::repeat(f64::INFINITY);
        let mut hi = Vector3::repeat(f64::NEG_INFINITY);
        for p in &pts {
            let u = r.transpose() * p;
            lo = lo.inf(&u);
            hi = hi.sup(&u);
        }
        if pts.is_empty() {
            lo = Vector3::zeros();
            hi = Vector3::zeros();
        }
        let size = hi - lo;
        let center = r * ((lo + hi) / 2.0);
        (center, size, size.x * size.y * size.z)
    };
    let own = boxed(&Matrix3::identity());
    let pca = boxed(&axes);
    let (r, (center, size, _)) = if pca.2 < 0.99 * own.2 {
        (axes, pca)
    } else {
        (Matrix3::identity(), own)
    };
    let rot = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(r));
    (
        Isometry3::from_parts(Translation3::from(center), rot),
        [size.x, size.y, size.z],
    )
}

/// The primitive fitted to `vertices` (see the module doc).
pub fn fit(vertices: &[[f64; 3]]) -> Fitted {
    let (frame, size) = obb(vertices);
    let local: Vec<Vector3<f64>> = vertices
        .iter()
        .map(|v| frame.inverse_transform_point(&Point3::from(*v)).coords)
        .collect();
    // Round about axis k: the other two half-widths alike and no vertex much farther out.
    let round_about = |k: usize| {
        let (i, j) = ((k + 1) % 3, (k + 2) % 3);
        let (hi, hj) = (size[i] / 2.0, size[j] / 2.0);
        let h = hi.max(hj);
        let r_max = local
            .iter()
            .map(|u| (u[i] * u[i] + u[j] * u[j]).sqrt())
            .fold(0.0, f64::max);
        let alike = hi.min(hj) >= h / ROUND;
        (alike && r_max <= ROUND * h).then_some(r_max)
    };
    let round: Vec<(usize, f64)> = (0..3)
        .filter_map(|k| round_about(k).map(|r| (k, r)))
        .collect();
    match round[..] {
        [(k, radius)] => {
            // The cylinder's axis is the box's axis k, as z.
            let (i, j) = ((k + 1) % 3, (k + 2) % 3);
            let r = frame.rotation.to_rotation_matrix();
            let m = Matrix3::from_columns(&[
                r.matrix().column(i).into_owned(),
                r.matrix().column(j).into_owned(),
                r.matrix().column(k).into_owned(),
            ]);
            let rot = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(m));
            Fitted::Cylinder {
                frame: Isometry3::from_parts(frame.translation, rot),
                radius,
                length: size[k],
            }
        }
        [] => Fitted::Box { frame, size },
        _ => Fitted::Sphere {
            center: frame * Point3::origin(),
            radius: local.iter().map(|u| u.norm()).fold(0.0, f64::max),
        },
    }
}

/// At most about `max` of `vertices` that span (nearly) the same convex hull: all of them
/// when there are no more than `max`, else the farthest vertex along each of `max`
/// directions spread evenly over the sphere (each is a hull vertex; fewer when several
/// directions pick the same one). For MuJoCo, which takes a mesh's convex hull.
pub fn hull_points(vertices: &[[f64; 3]], max: usize) -> Vec<[f64; 3]> {
    if vertices.len() <= max {
        return vertices.to_vec();
    }
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    let mut picked: Vec<usize> = (0..max)
        .map(|k| {
            // Fibonacci sphere.
            let z = 1.0 - 2.0 * (k as f64 + 0.5) / max as f64;
            let r = (1.0 - z * z).sqrt();
            let a = golden * k as f64;
            let d = [r * a.cos(), r * a.sin(), z];
            let dot = |v: &[f64; 3]| v[0] * d[0] + v[1] * d[1] + v[2] * d[2];
            (0..vertices.len())
                .max_by(|&a, &b| dot(&vertices[a]).total_cmp(&dot(&vertices[b])))
                .unwrap_or(0)
        })
        .collect();
    picked.sort_unstable();
    picked.dedup();
    picked.into_iter().map(|i| vertices[i]).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cylinder(r: f64, l: f64, n: usize) -> Vec<[f64; 3]> {
        let mut v = Vec::new();
        for k in 0..n {
            let a = 2.0 * std::f64::consts::PI * k as f64 / n as f64;
            for z in [-l / 2.0, l / 2.0] {
                v.push([r * a.cos(), r * a.sin(), z]);
            }
        }
        v
    }

    #[test]
    fn a_box_a_cylinder_and_a_sphere_are_recognised() {
        let corners: Vec<[f64; 3]> = (0..8)
            .map(|k| {
                let s = |b: usize, h: f64| if k >> b & 1 == 1 { h } else { -h };
                [1.0 + s(0, 0.05), s(1, 0.02), s(2, 0.01)]
            })
            .collect();
        let Fitted::Box { frame, size } = fit(&corners) else {
            panic!("{:?}", fit(&corners))
        };
        assert!((frame.translation.vector - Vector3::new(1.0, 0.0, 0.0)).norm() < 1e-12);
        assert!((size[0] - 0.1).abs() < 1e-12 && (size[2] - 0.02).abs() < 1e-12);
        // A cylinder along x (rotated): its radius and length, its axis along x.
        let q = UnitQuaternion::from_euler_angles(0.0, std::f64::consts::FRAC_PI_2, 0.0);
        let along_x: Vec<[f64; 3]> = cylinder(0.016, 0.075, 24)
            .iter()
            .map(|v| {
                let p = q * Point3::from(*v);
                [p.x, p.y, p.z]
            })
            .collect();
        let Fitted::Cylinder {
            frame,
            radius,
            length,
        } = fit(&along_x)
        else {
            panic!("{:?}", fit(&along_x))
        };
        assert!((radius - 0.016).abs() < 1e-9 && (length - 0.075).abs() < 1e-9);
        assert!((frame.rotation * Vector3::z()).x.abs() > 1.0 - 1e-9);
        // A disc (shorter than wide) is still a cylinder about its axis.
        assert!(matches!(
            fit(&cylinder(0.03, 0.01, 32)),
            Fitted::Cylinder { .. }
        ));
        let mut ball = Vec::new();
        for i in 0..12 {
            for j in 0..24 {
                let (t, p) = (
                    std::f64::consts::PI * (i as f64 + 0.5) / 12.0,
                    j as f64 * 0.2618,
                );
                ball.push([
                    0.03 * t.sin() * p.cos(),
                    0.03 * t.sin() * p.sin(),
                    0.03 * t.cos(),
                ]);
            }
        }
        let Fitted::Sphere { radius, .. } = fit(&ball) else {
            panic!("{:?}", fit(&ball))
        };
        assert!((radius - 0.03).abs() < 1e-3, "{radius}");
    }

    #[test]
    fn hull_points_keep_the_extremes() {
        let v = cylinder(0.02, 0.1, 3000);
        let h = hull_points(&v, 512);
        assert!(h.len() <= 512 && h.len() > 100, "{}", h.len());
        let zmax = h.iter().map(|p| p[2]).fold(f64::MIN, f64::max);
        assert_eq!(zmax, 0.05);
        assert_eq!(hull_points(&v[..10], 512).len(), 10);
    }
}
