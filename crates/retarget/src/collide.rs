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
    /// Pairs closer than `min_dist` in a sample pose but not touching there (a shank and
    /// its own foot): they may come that close, but never into each other (a deep knee
    /// bend in a high step pushed an OP3 shank 0.2 mm into its foot).
    pub close_pairs: Vec<(usize, usize)>,
}

impl Collider {
    pub fn new(model: &Model, poses: &[&[Isometry3<f64>]], min_dist: f64) -> Collider {
        let mut caps = Vec::new();
        for (link_id, link) in model.links.iter().enumerate() {
            for capsule in &link.capsules {
                caps.push(LinkCapsule {
                    link: link_id,
                    a: capsule.a,
                    b: capsule.b,
                    radius: capsule.radius,
                });
            }
        }
        let mut pairs = Vec::new();
        let mut close_pairs = Vec::new();
        for i in 0..caps.len() {
            for j in i + 1..caps.len() {
                let (link_a, link_b) = (caps[i].link, caps[j].link);
                if link_a == link_b || model.tree_distance(link_a, link_b) <= 1 {
                    continue;
                }
                let closest = poses
                    .iter()
                    .map(|sample| distance(&caps[i], &caps[j], sample).0)
                    .fold(f64::INFINITY, f64::min);
                if closest >= min_dist {
                    pairs.push((i, j));
                } else if closest > 0.0 {
                    close_pairs.push((i, j));
                }
            }
        }
        Collider {
            caps,
            pairs,
            close_pairs,
        }
    }

    /// Smallest surface distance over all pairs, with the pair.
    pub fn min_distance(&self, poses: &[Isometry3<f64>]) -> (f64, Option<(usize, usize)>) {
        let at = self.at(poses);
        let mut best = (f64::INFINITY, None);
        for &(i, j) in &self.pairs {
            if let Some(dist) = at.distance_below(i, j, best.0) {
                best = (dist, Some((i, j)));
            }
        }
        best
    }

    /// Whether any [`Collider::close_pairs`] pair interpenetrates at `poses`.
    pub fn close_pairs_touch(&self, poses: &[Isometry3<f64>]) -> Option<(usize, usize)> {
        let at = self.at(poses);
        self.close_pairs
            .iter()
            .copied()
            .find(|&(i, j)| at.distance_below(i, j, 0.0).is_some())
    }

    /// The capsules at link poses `poses`, for many distance queries in one pose.
    pub fn at<'a>(&'a self, poses: &'a [Isometry3<f64>]) -> Posed<'a> {
        Posed {
            caps: &self.caps,
            poses,
            centres: self
                .caps
                .iter()
                .map(|cap| poses[cap.link] * cap.centre())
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
        let (cap_i, cap_j) = (&self.caps[i], &self.caps[j]);
        let gap = (self.centres[i] - self.centres[j]).norm()
            - cap_i.bounding_radius()
            - cap_j.bounding_radius();
        if gap >= below {
            return None;
        }
        let dist = distance(cap_i, cap_j, self.poses).0;
        (dist < below).then_some(dist)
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
    cap_a: &LinkCapsule,
    cap_b: &LinkCapsule,
    poses: &[Isometry3<f64>],
) -> (f64, Point3<f64>, Point3<f64>) {
    let pose_a = poses[cap_a.link];
    let pose_b = poses[cap_b.link];
    let (dist, closest_a, closest_b) = segment_distance(
        &(pose_a * cap_a.a),
        &(pose_a * cap_a.b),
        &(pose_b * cap_b.a),
        &(pose_b * cap_b.b),
    );
    (dist - cap_a.radius - cap_b.radius, closest_a, closest_b)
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
        let mut random = move || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        let (mut hits, mut misses) = (0, 0);
        for _ in 0..20_000 {
            let cap_a = cap(
                0,
                [random(), random(), random()],
                [random(), random(), random()],
                0.1 * random().abs(),
            );
            let cap_b = cap(
                1,
                [random(), random(), random()],
                [random(), random(), random()],
                0.1 * random().abs(),
            );
            let poses: Vec<Isometry3<f64>> = (0..2)
                .map(|_| {
                    Isometry3::from_parts(
                        Translation3::new(random(), random(), random()),
                        UnitQuaternion::from_scaled_axis(Vector3::new(
                            3.0 * random(),
                            3.0 * random(),
                            3.0 * random(),
                        )),
                    )
                })
                .collect();
            let below = random().abs();
            let exact = distance(&cap_a, &cap_b, &poses).0;
            let collider = Collider {
                caps: vec![cap_a, cap_b],
                pairs: vec![(0, 1)],
                close_pairs: Vec::new(),
            };
            match collider.at(&poses).distance_below(0, 1, below) {
                Some(dist) => {
                    assert_eq!(dist, exact);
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

    #[test]
    fn close_pairs_may_come_close_but_not_touch() {
        let cap = |link| LinkCapsule {
            link,
            a: Point3::new(0.0, 0.0, 0.0),
            b: Point3::new(0.0, 0.0, 0.1),
            radius: 0.01,
        };
        let collider = Collider {
            caps: vec![cap(0), cap(1)],
            pairs: Vec::new(),
            close_pairs: vec![(0, 1)],
        };
        let at = |x: f64| vec![Isometry3::identity(), Isometry3::translation(x, 0.0, 0.0)];
        // Surfaces 5 mm apart: closer than a 10 mm clearance, but allowed for this pair.
        assert_eq!(collider.close_pairs_touch(&at(0.025)), None);
        // Surfaces 1 mm into each other.
        assert_eq!(collider.close_pairs_touch(&at(0.019)), Some((0, 1)));
    }
}
