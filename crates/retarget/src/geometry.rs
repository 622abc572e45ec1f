//! Small geometry: convex support polygons (signed distance, projection) and
//! capsule–capsule distance.

use nalgebra::{Point2, Point3, Vector2};

/// Convex hull (counter-clockwise) of up to a few dozen points, Andrew's monotone chain.
pub fn convex_hull(points: &[Point2<f64>]) -> Vec<Point2<f64>> {
    let mut p: Vec<Point2<f64>> = points.to_vec();
    p.sort_by(|a, b| a.x.total_cmp(&b.x).then(a.y.total_cmp(&b.y)));
    p.dedup_by(|a, b| (a.x - b.x).abs() < 1e-12 && (a.y - b.y).abs() < 1e-12);
    if p.len() < 3 {
        return p;
    }
    let cross = |o: &Point2<f64>, a: &Point2<f64>, b: &Point2<f64>| {
        (a.x - o.x) * (b.y - o.y) - (a.y - o.y) * (b.x - o.x)
    };
    let mut hull: Vec<Point2<f64>> = Vec::with_capacity(2 * p.len());
    for pass in 0..2 {
        let start = hull.len();
        let iter: Box<dyn Iterator<Item = &Point2<f64>>> = if pass == 0 {
            Box::new(p.iter())
        } else {
            Box::new(p.iter().rev())
        };
        for q in iter {
            while hull.len() >= start + 2
                && cross(&hull[hull.len() - 2], &hull[hull.len() - 1], q) <= 0.0
            {
                hull.pop();
            }
            hull.push(*q);
        }
        hull.pop();
    }
    hull
}

/// Signed distance from `x` to the boundary of convex CCW polygon `poly`: positive inside.
pub fn signed_distance(poly: &[Point2<f64>], x: &Point2<f64>) -> f64 {
    if poly.len() < 3 {
        return f64::NEG_INFINITY;
    }
    let mut inside = f64::INFINITY;
    let mut outside: f64 = 0.0;
    let mut is_out = false;
    for i in 0..poly.len() {
        let a = poly[i];
        let b = poly[(i + 1) % poly.len()];
        let e = b - a;
        let n = Vector2::new(e.y, -e.x).normalize(); // outward for CCW
        let d = (x - a).dot(&n);
        if d > 0.0 {
            is_out = true;
        }
        inside = inside.min(-d);
        let _ = &mut outside;
    }
    if !is_out {
        return inside;
    }
    // Outside: distance to the nearest edge segment.
    let mut best = f64::INFINITY;
    for i in 0..poly.len() {
        let a = poly[i];
        let b = poly[(i + 1) % poly.len()];
        let e = b - a;
        let t = ((x - a).dot(&e) / e.norm_squared()).clamp(0.0, 1.0);
        best = best.min((x - (a + e * t)).norm());
    }
    -best
}

/// The point of the polygon shrunk by `margin` nearest to `x` (x itself when it is at
/// least `margin` inside). Found by bisection towards the polygon's centroid, which is
/// enough for the few-cm polygons of robot feet.
pub(crate) fn project_inside(poly: &[Point2<f64>], x: &Point2<f64>, margin: f64) -> Point2<f64> {
    if signed_distance(poly, x) >= margin {
        return *x;
    }
    let c = centroid(poly);
    if signed_distance(poly, &c) < margin {
        return c;
    }
    // First pull along each edge normal (exact for one violated edge), then bisect.
    let mut p = *x;
    for _ in 0..3 {
        for i in 0..poly.len() {
            let a = poly[i];
            let b = poly[(i + 1) % poly.len()];
            let e = b - a;
            let n = Vector2::new(e.y, -e.x).normalize();
            let d = (p - a).dot(&n) + margin;
            if d > 0.0 {
                p -= n * d;
            }
        }
    }
    if signed_distance(poly, &p) >= margin - 1e-9 {
        return p;
    }
    let (mut lo, mut hi) = (0.0, 1.0);
    for _ in 0..40 {
        let mid = (lo + hi) / 2.0;
        let q = x + (c - x) * mid;
        if signed_distance(poly, &q) >= margin {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    x + (c - x) * hi
}

pub(crate) fn centroid(poly: &[Point2<f64>]) -> Point2<f64> {
    let mut s = Vector2::zeros();
    for p in poly {
        s += p.coords;
    }
    Point2::from(s / poly.len().max(1) as f64)
}

/// Distance between segments p1–q1 and p2–q2 (Ericson, Real-Time Collision Detection 5.1.9).
pub(crate) fn segment_distance(
    p1: &Point3<f64>,
    q1: &Point3<f64>,
    p2: &Point3<f64>,
    q2: &Point3<f64>,
) -> (f64, Point3<f64>, Point3<f64>) {
    let d1 = q1 - p1;
    let d2 = q2 - p2;
    let r = p1 - p2;
    let a = d1.dot(&d1);
    let e = d2.dot(&d2);
    let f = d2.dot(&r);
    let eps = 1e-12;
    let (s, t);
    if a <= eps && e <= eps {
        return ((p1 - p2).norm(), *p1, *p2);
    }
    if a <= eps {
        s = 0.0;
        t = (f / e).clamp(0.0, 1.0);
    } else {
        let c = d1.dot(&r);
        if e <= eps {
            t = 0.0;
            s = (-c / a).clamp(0.0, 1.0);
        } else {
            let b = d1.dot(&d2);
            let denom = a * e - b * b;
            let mut s0 = if denom > eps {
                ((b * f - c * e) / denom).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let mut t0 = (b * s0 + f) / e;
            if t0 < 0.0 {
                t0 = 0.0;
                s0 = (-c / a).clamp(0.0, 1.0);
            } else if t0 > 1.0 {
                t0 = 1.0;
                s0 = ((b - c) / a).clamp(0.0, 1.0);
            }
            s = s0;
            t = t0;
        }
    }
    let c1 = p1 + d1 * s;
    let c2 = p2 + d2 * t;
    ((c1 - c2).norm(), c1, c2)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn square_distances_and_projection() {
        let sq = convex_hull(&[
            Point2::new(0.0, 0.0),
            Point2::new(1.0, 0.0),
            Point2::new(1.0, 1.0),
            Point2::new(0.0, 1.0),
            Point2::new(0.5, 0.5),
        ]);
        assert_eq!(sq.len(), 4);
        assert!((signed_distance(&sq, &Point2::new(0.5, 0.5)) - 0.5).abs() < 1e-12);
        assert!((signed_distance(&sq, &Point2::new(0.1, 0.5)) - 0.1).abs() < 1e-12);
        assert!((signed_distance(&sq, &Point2::new(2.0, 0.5)) + 1.0).abs() < 1e-12);
        assert!((signed_distance(&sq, &Point2::new(2.0, 2.0)) + 2f64.sqrt()).abs() < 1e-12);
        let p = project_inside(&sq, &Point2::new(3.0, 0.5), 0.1);
        assert!((p - Point2::new(0.9, 0.5)).norm() < 1e-9, "{p}");
        let p = project_inside(&sq, &Point2::new(-1.0, -1.0), 0.1);
        assert!(signed_distance(&sq, &p) >= 0.1 - 1e-9);
    }

    #[test]
    fn segment_distance_cases() {
        let o = Point3::origin();
        let (d, _, _) = segment_distance(
            &o,
            &Point3::new(1.0, 0.0, 0.0),
            &Point3::new(0.5, 1.0, 0.0),
            &Point3::new(0.5, 2.0, 0.0),
        );
        assert!((d - 1.0).abs() < 1e-12);
        let (d, _, _) = segment_distance(
            &o,
            &Point3::new(1.0, 0.0, 0.0),
            &Point3::new(0.0, 1.0, 0.0),
            &Point3::new(1.0, 1.0, 0.0),
        );
        assert!((d - 1.0).abs() < 1e-12);
        let (d, _, _) = segment_distance(
            &o,
            &Point3::new(1.0, 0.0, 0.0),
            &Point3::new(2.0, 0.0, 0.0),
            &Point3::new(3.0, 0.0, 0.0),
        );
        assert!((d - 1.0).abs() < 1e-12);
        let (d, _, _) = segment_distance(
            &Point3::new(0.0, -1.0, 0.0),
            &Point3::new(0.0, 1.0, 0.0),
            &Point3::new(-1.0, 0.0, 0.5),
            &Point3::new(1.0, 0.0, 0.5),
        );
        assert!((d - 0.5).abs() < 1e-12);
    }
}
