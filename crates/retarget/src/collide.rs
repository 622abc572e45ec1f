//! Self-collision: one capsule per link shape, the pairs worth checking, and distances.

use crate::geometry::segment_distance;
use crate::model::Model;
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
        let mut best = (f64::INFINITY, None);
        for &(i, j) in &self.pairs {
            let d = distance(&self.caps[i], &self.caps[j], poses).0;
            if d < best.0 {
                best = (d, Some((i, j)));
            }
        }
        best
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
