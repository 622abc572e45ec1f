//! Self-collision: one capsule per link shape, the pairs worth checking, and distances.

use crate::geometry::segment_distance;
use crate::model::Model;
use crate::robot::Robot;
use nalgebra::{Isometry3, Point3};

/// A capsule of link `link`, in that link's frame.
#[derive(Debug, Clone, Copy)]
pub(crate) struct LinkCapsule {
    pub link: usize,
    pub a: Point3<f64>,
    pub b: Point3<f64>,
    pub radius: f64,
}

/// The capsules and the pairs to check: every pair of capsules on different links more
/// than one joint apart in the tree, except pairs already closer than `min_dist` in the
/// zero or nominal pose (they touch by design, like a thigh and the hip block).
pub(crate) struct Collider {
    pub caps: Vec<LinkCapsule>,
    pub pairs: Vec<(usize, usize)>,
}

impl Collider {
    pub fn new(model: &Model, poses: &[&[Isometry3<f64>]], min_dist: f64) -> Collider {
        let mut caps = Vec::new();
        for (li, l) in model.links.iter().enumerate() {
            for c in &l.capsules {
                caps.push(LinkCapsule {
                    link: li,
                    a: c.a,
                    b: c.b,
                    radius: c.radius,
                });
            }
        }
        let mut pairs = Vec::new();
        for i in 0..caps.len() {
            for j in i + 1..caps.len() {
                let (a, b) = (caps[i].link, caps[j].link);
                if a == b || model.tree_distance(a, b) <= 1 {
                    continue;
                }
                let touching = poses
                    .iter()
                    .any(|p| distance(&caps[i], &caps[j], p).0 < min_dist);
                if !touching {
                    pairs.push((i, j));
                }
            }
        }
        Collider { caps, pairs }
    }

    /// Smallest surface distance over all pairs, with the pair.
    pub fn min_distance(&self, poses: &[Isometry3<f64>]) -> (f64, Option<(usize, usize)>) {
        let at = self.at(poses);
        let mut best = (f64::INFINITY, None);
        for &(i, j) in &self.pairs {
            if let Some(d) = at.distance_below(i, j, best.0) {
                best = (d, Some((i, j)));
            }
        }
        best
    }

    /// The capsules at link poses `poses`, for many distance queries in one pose.
    pub fn at<'a>(&'a self, poses: &'a [Isometry3<f64>]) -> Posed<'a> {
        Posed {
            caps: &self.caps,
            poses,
            centres: self
                .caps
                .iter()
                .map(|c| poses[c.link] * c.centre())
                .collect(),
        }
    }
}

/// The robot's collider: its link capsules and the pairs to check, leaving out pairs
/// closer than `min_dist` in any of the link poses `poses` (they touch by design).
pub(crate) fn robot_collider(
    robot: &Robot,
    poses: &[&[Isometry3<f64>]],
    min_dist: f64,
) -> Collider {
    Collider::new(&robot.model, poses, min_dist)
}

/// The capsules in one pose, with their bounding spheres' centres in the world.
pub(crate) struct Posed<'a> {
    caps: &'a [LinkCapsule],
    poses: &'a [Isometry3<f64>],
    centres: Vec<Point3<f64>>,
}

impl Posed<'_> {
    /// [`distance`] between capsules `i` and `j` when it is below `below`, else `None`,
    /// skipping the exact segment distance where their bounding spheres are already that
    /// far apart. The collision checks ask "closer than d?" for hundreds of pairs per
    /// frame and most pairs are far apart, so the bound answers most of them.
    pub fn distance_below(&self, i: usize, j: usize, below: f64) -> Option<f64> {
        let (a, b) = (&self.caps[i], &self.caps[j]);
        let gap =
            (self.centres[i] - self.centres[j]).norm() - a.bounding_radius() - b.bounding_radius();
        if gap >= below {
            return None;
        }
        let d = distance(a, b, self.poses).0;
        (d < below).then_some(d)
    }
}

impl LinkCapsule {
    fn centre(&self) -> Point3<f64> {
        nalgebra::center(&self.a, &self.b)
    }

    /// Radius of the sphere around [`Self::centre`] that holds the whole capsule.
    fn bounding_radius(&self) -> f64 {
        0.5 * (self.b - self.a).norm() + self.radius
    }
}

/// Surface distance between two capsules at link poses `poses`, with the closest points
/// on their axes (world).
pub(crate) fn distance(
    a: &LinkCapsule,
    b: &LinkCapsule,
    poses: &[Isometry3<f64>],
) -> (f64, Point3<f64>, Point3<f64>) {
    let pa = poses[a.link];
    let pb = poses[b.link];
    let (d, ca, cb) = segment_distance(&(pa * a.a), &(pa * a.b), &(pb * b.a), &(pb * b.b));
    (d - a.radius - b.radius, ca, cb)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Translation3, UnitQuaternion, Vector3};

    fn cap(link: usize, a: [f64; 3], b: [f64; 3], radius: f64) -> LinkCapsule {
        LinkCapsule {
            link,
            a: Point3::from(a),
            b: Point3::from(b),
            radius,
        }
    }

    /// The early-out never changes an answer: for random capsules and poses,
    /// `distance_below` is `Some(exact)` exactly when the exact distance is below the bound.
    #[test]
    fn distance_below_agrees_with_the_exact_distance() {
        let mut seed = 0x2545_f491_4f6c_dd1du64;
        let mut r = move || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        let (mut hits, mut misses) = (0, 0);
        for _ in 0..20_000 {
            let a = cap(0, [r(), r(), r()], [r(), r(), r()], 0.1 * r().abs());
            let b = cap(1, [r(), r(), r()], [r(), r(), r()], 0.1 * r().abs());
            let poses: Vec<Isometry3<f64>> = (0..2)
                .map(|_| {
                    Isometry3::from_parts(
                        Translation3::new(r(), r(), r()),
                        UnitQuaternion::from_scaled_axis(Vector3::new(
                            3.0 * r(),
                            3.0 * r(),
                            3.0 * r(),
                        )),
                    )
                })
                .collect();
            let below = r().abs();
            let exact = distance(&a, &b, &poses).0;
            let col = Collider {
                caps: vec![a, b],
                pairs: vec![(0, 1)],
            };
            match col.at(&poses).distance_below(0, 1, below) {
                Some(d) => {
                    assert_eq!(d, exact);
                    assert!(exact < below);
                    hits += 1;
                }
                None => {
                    assert!(exact >= below, "{exact} < {below} but skipped");
                    misses += 1;
                }
            }
        }
        assert!(hits > 1000 && misses > 1000, "{hits} hits, {misses} misses");
    }
}
