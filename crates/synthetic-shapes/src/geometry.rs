//! Plane geometry for the shape recipes: distances, segment intersection, point-in-polygon, convex
//! hull, and projective maps (3×3 matrices acting on `[x, y, 1]`) fitted to point correspondences.
//! Coordinates are pixels (`docs/conventions.md` §1), angles radians.

use nalgebra::{Matrix3, SMatrix, SVector};

/// A point `[x, y]` in pixels.
pub type Pt = [f64; 2];

#[inline]
fn sub(a: Pt, b: Pt) -> Pt {
    [a[0] - b[0], a[1] - b[1]]
}

#[inline]
fn cross(a: Pt, b: Pt) -> f64 {
    a[0] * b[1] - a[1] * b[0]
}

/// Euclidean distance between two points.
pub fn dist(a: Pt, b: Pt) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

/// Distance from `p` to the closed segment `a`–`b`.
pub fn dist_point_segment(p: Pt, a: Pt, b: Pt) -> f64 {
    let ab = sub(b, a);
    let ap = sub(p, a);
    let l2 = ab[0] * ab[0] + ab[1] * ab[1];
    let t = if l2 > 0.0 { ((ap[0] * ab[0] + ap[1] * ab[1]) / l2).clamp(0.0, 1.0) } else { 0.0 };
    dist(p, [a[0] + t * ab[0], a[1] + t * ab[1]])
}

/// Whether the closed segments `a`–`b` and `c`–`d` share a point (touching and collinear overlap count).
pub fn segments_intersect(a: Pt, b: Pt, c: Pt, d: Pt) -> bool {
    let d1 = cross(sub(b, a), sub(c, a));
    let d2 = cross(sub(b, a), sub(d, a));
    let d3 = cross(sub(d, c), sub(a, c));
    let d4 = cross(sub(d, c), sub(b, c));
    if ((d1 > 0.0 && d2 < 0.0) || (d1 < 0.0 && d2 > 0.0))
        && ((d3 > 0.0 && d4 < 0.0) || (d3 < 0.0 && d4 > 0.0))
    {
        return true;
    }
    let on = |p: Pt, q: Pt, r: Pt| {
        r[0] >= p[0].min(q[0]) && r[0] <= p[0].max(q[0]) && r[1] >= p[1].min(q[1]) && r[1] <= p[1].max(q[1])
    };
    (d1 == 0.0 && on(a, b, c))
        || (d2 == 0.0 && on(a, b, d))
        || (d3 == 0.0 && on(c, d, a))
        || (d4 == 0.0 && on(c, d, b))
}

/// Even–odd point-in-polygon test.
pub fn point_in_polygon(poly: &[Pt], p: Pt) -> bool {
    let mut inside = false;
    let n = poly.len();
    let mut j = n - 1;
    for i in 0..n {
        let (a, b) = (poly[i], poly[j]);
        if (a[1] > p[1]) != (b[1] > p[1]) && p[0] < (b[0] - a[0]) * (p[1] - a[1]) / (b[1] - a[1]) + a[0] {
            inside = !inside;
        }
        j = i;
    }
    inside
}

/// Unsigned angle (radians, `[0, π]`) between vectors `u` and `v`.
pub fn angle_between(u: Pt, v: Pt) -> f64 {
    let nu = u[0].hypot(u[1]);
    let nv = v[0].hypot(v[1]);
    ((u[0] * v[0] + u[1] * v[1]) / (nu * nv)).clamp(-1.0, 1.0).acos()
}

/// Whether two simple polygons overlap: an edge of one crosses an edge of the other, or one lies
/// inside the other.
pub fn polygons_overlap(p: &[Pt], q: &[Pt]) -> bool {
    let (n, m) = (p.len(), q.len());
    for i in 0..n {
        for j in 0..m {
            if segments_intersect(p[i], p[(i + 1) % n], q[j], q[(j + 1) % m]) {
                return true;
            }
        }
    }
    point_in_polygon(p, q[0]) || point_in_polygon(q, p[0])
}

/// Indices of the convex-hull vertices of `pts` in counter-clockwise order (Andrew's monotone
/// chain); collinear boundary points are excluded.
pub fn convex_hull(pts: &[Pt]) -> Vec<usize> {
    let mut idx: Vec<usize> = (0..pts.len()).collect();
    idx.sort_by(|&a, &b| pts[a].partial_cmp(&pts[b]).unwrap_or(std::cmp::Ordering::Equal));
    if idx.len() < 3 {
        return idx;
    }
    let turn = |o: usize, a: usize, b: usize| cross(sub(pts[a], pts[o]), sub(pts[b], pts[o]));
    let mut hull: Vec<usize> = Vec::with_capacity(2 * idx.len());
    for pass in 0..2 {
        let start = hull.len();
        let order: Vec<usize> = if pass == 0 { idx.clone() } else { idx.iter().rev().copied().collect() };
        for &i in &order {
            while hull.len() >= start + 2 && turn(hull[hull.len() - 2], hull[hull.len() - 1], i) <= 0.0 {
                hull.pop();
            }
            hull.push(i);
        }
        hull.pop();
    }
    hull
}

/// Apply the projective map `m` to `p`: `(m·[x, y, 1])` dehomogenised. `None` where the third
/// coordinate vanishes.
pub fn apply(m: &Matrix3<f64>, p: Pt) -> Option<Pt> {
    let v = m * nalgebra::Vector3::new(p[0], p[1], 1.0);
    (v.z.abs() > 1e-12).then(|| [v.x / v.z, v.y / v.z])
}

/// The affine map sending `src[i]` to `dst[i]` for three non-collinear points.
pub fn affine_from_3(src: [Pt; 3], dst: [Pt; 3]) -> Option<Matrix3<f64>> {
    let s = Matrix3::new(src[0][0], src[1][0], src[2][0], src[0][1], src[1][1], src[2][1], 1.0, 1.0, 1.0);
    let d = Matrix3::new(dst[0][0], dst[1][0], dst[2][0], dst[0][1], dst[1][1], dst[2][1], 1.0, 1.0, 1.0);
    s.try_inverse().map(|si| d * si)
}

/// The homography (normalised so that `h33 = 1`) sending `src[i]` to `dst[i]` for four points, no
/// three collinear.
pub fn homography_from_4(src: [Pt; 4], dst: [Pt; 4]) -> Option<Matrix3<f64>> {
    let mut a = SMatrix::<f64, 8, 8>::zeros();
    let mut b = SVector::<f64, 8>::zeros();
    for i in 0..4 {
        let ([x, y], [u, v]) = (src[i], dst[i]);
        let r = 2 * i;
        a.row_mut(r).copy_from_slice(&[x, y, 1.0, 0.0, 0.0, 0.0, -x * u, -y * u]);
        a.row_mut(r + 1).copy_from_slice(&[0.0, 0.0, 0.0, x, y, 1.0, -x * v, -y * v]);
        b[r] = u;
        b[r + 1] = v;
    }
    let h = a.lu().solve(&b)?;
    Some(Matrix3::new(h[0], h[1], h[2], h[3], h[4], h[5], h[6], h[7], 1.0))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn segment_distance_hand_values() {
        assert!((dist_point_segment([0.0, 1.0], [-1.0, 0.0], [1.0, 0.0]) - 1.0).abs() < 1e-12);
        assert!((dist_point_segment([4.0, 4.0], [0.0, 0.0], [1.0, 0.0]) - 5.0).abs() < 1e-12);
    }

    #[test]
    fn intersections() {
        assert!(segments_intersect([0.0, 0.0], [2.0, 2.0], [0.0, 2.0], [2.0, 0.0]));
        assert!(!segments_intersect([0.0, 0.0], [1.0, 1.0], [0.0, 2.0], [2.0, 4.0]));
        assert!(segments_intersect([0.0, 0.0], [2.0, 0.0], [1.0, 0.0], [1.0, 5.0]), "touching");
        assert!(!segments_intersect([0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [3.0, 0.0]), "collinear apart");
    }

    #[test]
    fn hull_of_square_with_inner_points() {
        let pts = [[0.0, 0.0], [1.0, 0.2], [4.0, 0.0], [2.0, 2.0], [4.0, 4.0], [0.0, 4.0], [2.0, 0.0]];
        let mut h = convex_hull(&pts);
        h.sort();
        assert_eq!(h, vec![0, 2, 4, 5]);
    }

    #[test]
    fn fitted_maps_reproduce_their_points() {
        let src = [[0.0, 0.0], [10.0, 0.0], [10.0, 8.0], [0.0, 8.0]];
        let dst = [[1.0, 2.0], [12.0, 1.0], [11.0, 9.5], [-0.5, 7.0]];
        let h = homography_from_4(src, dst).unwrap();
        for i in 0..4 {
            let p = apply(&h, src[i]).unwrap();
            assert!(dist(p, dst[i]) < 1e-9);
        }
        let a = affine_from_3([src[0], src[1], src[2]], [dst[0], dst[1], dst[2]]).unwrap();
        assert!(dist(apply(&a, src[1]).unwrap(), dst[1]) < 1e-9);
        assert_eq!(a[(2, 0)], 0.0);
        assert!(homography_from_4([[0.0, 0.0], [1.0, 1.0], [2.0, 2.0], [3.0, 3.0]], dst).is_none());
    }

    #[test]
    fn overlap_detects_containment() {
        let big = [[0.0, 0.0], [10.0, 0.0], [10.0, 10.0], [0.0, 10.0]];
        let small = [[2.0, 2.0], [3.0, 2.0], [3.0, 3.0]];
        let far = [[20.0, 2.0], [23.0, 2.0], [23.0, 3.0]];
        assert!(polygons_overlap(&big, &small));
        assert!(polygons_overlap(&small, &big));
        assert!(!polygons_overlap(&big, &far));
    }
}
