//! The fundamental matrix by RANSAC on pixel correspondences: minimal samples of 8, the normalised
//! eight-point algorithm (Hartley: centroid shift and scaling to mean distance √2, SVD, rank 2
//! enforced), inliers by the Sampson distance, a final refit on the inliers — through the one
//! RANSAC driver, [`crate::ransac::ransac`]. `x′ᵀ F x = 0` for `x` in the first image.
//!
//! A pinhole model: on fisheye pixels the epipolar constraint holds only approximately, so for
//! fisheye images the threshold must allow for the distortion (or the points be undistorted first;
//! with a calibrated camera, [`crate::two_view`]'s essential matrix on bearings is exact).

use crate::ransac::{ransac, Model, RansacParams};
use nalgebra::{DMatrix, Matrix3, Vector3};

/// A fundamental-matrix estimate: `f` (row-major, `|f| = 1`) and which correspondences are inliers.
#[derive(Clone, Debug, PartialEq)]
pub struct FundamentalEstimate {
    pub f: [[f64; 3]; 3],
    pub inliers: Vec<bool>,
}

/// Hartley normalisation of a point set: the similarity `T` and the normalised points.
fn normalise(p: &[[f64; 2]]) -> (Matrix3<f64>, Vec<[f64; 2]>) {
    let n = p.len() as f64;
    let c = [p.iter().map(|q| q[0]).sum::<f64>() / n, p.iter().map(|q| q[1]).sum::<f64>() / n];
    let mean = p.iter().map(|q| (q[0] - c[0]).hypot(q[1] - c[1])).sum::<f64>() / n;
    let s = if mean > 0.0 { std::f64::consts::SQRT_2 / mean } else { 1.0 };
    let t = Matrix3::new(s, 0.0, -s * c[0], 0.0, s, -s * c[1], 0.0, 0.0, 1.0);
    (t, p.iter().map(|q| [s * (q[0] - c[0]), s * (q[1] - c[1])]).collect())
}

/// The normalised eight-point estimate from `≥ 8` correspondences; `None` when degenerate.
pub fn eight_point(src: &[[f64; 2]], dst: &[[f64; 2]]) -> Option<Matrix3<f64>> {
    if src.len() < 8 || src.len() != dst.len() {
        return None;
    }
    let (ta, a) = normalise(src);
    let (tb, b) = normalise(dst);
    let mut m = DMatrix::<f64>::zeros(a.len().max(9), 9);
    for (r, (p, q)) in a.iter().zip(&b).enumerate() {
        let (x, y, u, v) = (p[0], p[1], q[0], q[1]);
        for (c, val) in [u * x, u * y, u, v * x, v * y, v, x, y, 1.0].into_iter().enumerate() {
            m[(r, c)] = val;
        }
    }
    let svd = m.svd(false, true);
    let vt = svd.v_t?;
    let (imin, _) = svd.singular_values.iter().enumerate().min_by(|x, y| x.1.total_cmp(y.1))?;
    let f = vt.row(imin);
    let f = Matrix3::new(f[0], f[1], f[2], f[3], f[4], f[5], f[6], f[7], f[8]);
    // rank 2: zero the smallest singular value
    let mut s = f.svd(true, true);
    let (u, v_t) = (s.u?, s.v_t?);
    let k = (0..3).min_by(|&i, &j| s.singular_values[i].total_cmp(&s.singular_values[j]))?;
    s.singular_values[k] = 0.0;
    let f = u * Matrix3::from_diagonal(&s.singular_values) * v_t;
    let f = tb.transpose() * f * ta;
    let norm = f.norm();
    (norm.is_finite() && norm > 0.0).then(|| f / norm)
}

/// Sampson distance² of `x ↔ x′` under `f` (pixels², a first-order geometric error).
pub fn sampson_sq(f: &Matrix3<f64>, x: [f64; 2], xp: [f64; 2]) -> f64 {
    let a = Vector3::new(x[0], x[1], 1.0);
    let b = Vector3::new(xp[0], xp[1], 1.0);
    let fa = f * a;
    let ftb = f.transpose() * b;
    let num = b.dot(&fa);
    let den = fa[0] * fa[0] + fa[1] * fa[1] + ftb[0] * ftb[0] + ftb[1] * ftb[1];
    if den > 0.0 {
        num * num / den
    } else {
        f64::INFINITY
    }
}

/// The fundamental matrix as a RANSAC [`Model`]: correspondences `(x, x′)` in pixels, residual the
/// squared Sampson distance.
#[derive(Clone, Copy, Debug, Default)]
pub struct FundamentalModel;

impl Model for FundamentalModel {
    type Datum = ([f64; 2], [f64; 2]);
    type Fit = Matrix3<f64>;
    fn sample_size(&self) -> usize {
        8
    }
    fn fit_sample(&self, sample: &[Self::Datum], out: &mut Vec<Self::Fit>) {
        let (s, d): (Vec<[f64; 2]>, Vec<[f64; 2]>) = sample.iter().copied().unzip();
        out.extend(eight_point(&s, &d));
    }
    fn residual(&self, f: &Self::Fit, (x, xp): &Self::Datum) -> f64 {
        sampson_sq(f, *x, *xp)
    }
    fn bound(&self, threshold: f64) -> f64 {
        threshold * threshold
    }
    fn refit(&self, inliers: &[Self::Datum], _f: &Self::Fit) -> Option<Self::Fit> {
        let (s, d): (Vec<[f64; 2]>, Vec<[f64; 2]>) = inliers.iter().copied().unzip();
        eight_point(&s, &d)
    }
}

/// Estimate `F` (first image → epipolar lines in the second) by RANSAC; inliers have a Sampson
/// distance `≤ params.threshold` px; the refit on the inliers is kept when it explains at least as
/// many. `None` with fewer than 8 correspondences or no model.
pub fn find_fundamental(
    src: &[[f64; 2]],
    dst: &[[f64; 2]],
    params: &RansacParams,
) -> Option<FundamentalEstimate> {
    assert_eq!(src.len(), dst.len(), "find_fundamental: one destination per source point");
    let data: Vec<([f64; 2], [f64; 2])> = src.iter().copied().zip(dst.iter().copied()).collect();
    let est = ransac(&FundamentalModel, &data, params)?;
    let f = est.model;
    Some(FundamentalEstimate {
        f: std::array::from_fn(|i| std::array::from_fn(|j| f[(i, j)])),
        inliers: est.inliers,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// Two pinhole cameras looking at random 3-D points: correspondences with a known geometry.
    fn scene(n: usize, seed: u64) -> (Vec<[f64; 2]>, Vec<[f64; 2]>) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let (fx, cx, cy) = (300.0, 320.0, 240.0);
        let (ang, t) = (0.2f64, [0.5, 0.1, 0.05]);
        let mut a = Vec::new();
        let mut b = Vec::new();
        for _ in 0..n {
            let p = [rng.random_range(-2.0..2.0), rng.random_range(-1.5..1.5), rng.random_range(4.0..8.0)];
            // camera B: rotation about y by `ang`, then translation
            let q = [
                ang.cos() * p[0] + ang.sin() * p[2] + t[0],
                p[1] + t[1],
                -ang.sin() * p[0] + ang.cos() * p[2] + t[2],
            ];
            a.push([fx * p[0] / p[2] + cx, fx * p[1] / p[2] + cy]);
            b.push([fx * q[0] / q[2] + cx, fx * q[1] / q[2] + cy]);
        }
        (a, b)
    }

    #[test]
    fn eight_point_fits_a_two_view_scene_exactly() {
        let (a, b) = scene(20, 1);
        let f = eight_point(&a, &b).unwrap();
        for (p, q) in a.iter().zip(&b) {
            assert!(sampson_sq(&f, *p, *q) < 1e-12, "{}", sampson_sq(&f, *p, *q));
        }
        assert!(f.determinant().abs() < 1e-9, "rank 2");
    }

    #[test]
    fn ransac_separates_outliers() {
        let (a, mut b) = scene(100, 2);
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        for q in b.iter_mut().take(30) {
            *q = [rng.random_range(0.0..640.0), rng.random_range(0.0..480.0)];
        }
        let e = find_fundamental(&a, &b, &RansacParams::opencv(1.0)).unwrap();
        let kept: Vec<usize> = (0..100).filter(|&i| e.inliers[i]).collect();
        assert!((30..100).all(|i| e.inliers[i]), "a true correspondence rejected");
        // a random point can fall near its epipolar line by chance; most must go
        assert!(kept.len() <= 75, "{} inliers", kept.len());
        assert!(find_fundamental(&a[..7], &b[..7], &RansacParams::opencv(1.0)).is_none());
    }
}
