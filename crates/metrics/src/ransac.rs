//! Homography estimation by RANSAC, following OpenCV's `findHomography(src, dst, RANSAC, thr)`
//! (calib3d `fundam.cpp` / `ptsetreg.cpp`, OpenCV 4.x):
//!
//! - minimal samples of 4 correspondences, rejected when 3 points of a sample are collinear (in
//!   either image) or when the 4 triangles' orientations are inconsistent between the images;
//! - model by the normalised DLT (centroid shift, mean-L1-distance scaling, smallest eigenvector of
//!   `LᵀL`), normalised so `H[2][2] = 1`;
//! - inlier when the squared reprojection error `|H·src − dst|²` is `≤ thr²`;
//! - a better model (more inliers) shrinks the iteration count adaptively:
//!   `N = log(1 − confidence) / log(1 − (1 − ε)⁴)` (ε = outlier ratio), never above `max_iters`;
//! - final refit on the inliers (DLT), then 10 Levenberg–Marquardt iterations minimising the
//!   reprojection error in the second image.
//!
//! The random sampling is seeded and deterministic, but it is not OpenCV's generator: estimates on
//! noisy data agree with OpenCV's to well within a pixel, not bit for bit.

use nalgebra::{Matrix3, SMatrix, SVector};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// RANSAC settings; [`RansacParams::opencv`] gives `findHomography`'s defaults.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RansacParams {
    /// Maximum reprojection error of an inlier, pixels.
    pub threshold: f64,
    /// Desired probability that at least one sample is outlier-free.
    pub confidence: f64,
    pub max_iters: usize,
    /// Seed of the sampling generator.
    pub seed: u64,
}

impl RansacParams {
    /// OpenCV's `findHomography(…, RANSAC, threshold)`: confidence 0.995, 2000 iterations.
    pub fn opencv(threshold: f64) -> Self {
        RansacParams { threshold, confidence: 0.995, max_iters: 2000, seed: 0 }
    }
}

/// A homography estimate: `h` maps first-image pixels to second-image pixels (row-major,
/// `h[2][2] = 1`), `inliers[i]` tells whether correspondence `i` is within the threshold of the
/// RANSAC model.
#[derive(Clone, Debug, PartialEq)]
pub struct HomographyEstimate {
    pub h: [[f64; 3]; 3],
    pub inliers: Vec<bool>,
}

impl HomographyEstimate {
    /// `h` applied to `p` (projective division, no validity check).
    pub fn apply(&self, p: [f64; 2]) -> [f64; 2] {
        apply(&self.h, p)
    }
}

/// `h` applied to pixel `p` (projective division; a point at infinity gives non-finite values).
pub fn apply(h: &[[f64; 3]; 3], p: [f64; 2]) -> [f64; 2] {
    let w = h[2][0] * p[0] + h[2][1] * p[1] + h[2][2];
    [(h[0][0] * p[0] + h[0][1] * p[1] + h[0][2]) / w, (h[1][0] * p[0] + h[1][1] * p[1] + h[1][2]) / w]
}

/// Normalised DLT on `src[i] → dst[i]` (any count ≥ 4), as OpenCV's homography kernel.
/// `None` for degenerate input (all points coincide, or a non-finite solution).
pub fn dlt(src: &[[f64; 2]], dst: &[[f64; 2]]) -> Option<[[f64; 3]; 3]> {
    let n = src.len() as f64;
    let centroid = |p: &[[f64; 2]]| {
        let s = p.iter().fold([0.0, 0.0], |a, q| [a[0] + q[0], a[1] + q[1]]);
        [s[0] / n, s[1] / n]
    };
    let (c_s, c_d) = (centroid(src), centroid(dst));
    let l1 = |p: &[[f64; 2]], c: [f64; 2]| {
        p.iter().map(|q| (q[0] - c[0]).abs() + (q[1] - c[1]).abs()).sum::<f64>()
    };
    let (l_s, l_d) = (l1(src, c_s), l1(dst, c_d));
    if l_s.abs() < f64::EPSILON || l_d.abs() < f64::EPSILON {
        return None;
    }
    let (s_s, s_d) = (n / l_s, n / l_d);
    let mut ltl = SMatrix::<f64, 9, 9>::zeros();
    for (p, q) in src.iter().zip(dst) {
        let (x_, y_) = ((p[0] - c_s[0]) * s_s, (p[1] - c_s[1]) * s_s);
        let (x, y) = ((q[0] - c_d[0]) * s_d, (q[1] - c_d[1]) * s_d);
        let lx = SVector::<f64, 9>::from([x_, y_, 1.0, 0.0, 0.0, 0.0, -x * x_, -x * y_, -x]);
        let ly = SVector::<f64, 9>::from([0.0, 0.0, 0.0, x_, y_, 1.0, -y * x_, -y * y_, -y]);
        ltl += lx * lx.transpose() + ly * ly.transpose();
    }
    let eig = ltl.symmetric_eigen();
    let imin = eig.eigenvalues.imin();
    let v = eig.eigenvectors.column(imin);
    let h0 = Matrix3::new(v[0], v[1], v[2], v[3], v[4], v[5], v[6], v[7], v[8]);
    let inv_norm_d = Matrix3::new(1.0 / s_d, 0.0, c_d[0], 0.0, 1.0 / s_d, c_d[1], 0.0, 0.0, 1.0);
    let norm_s = Matrix3::new(s_s, 0.0, -c_s[0] * s_s, 0.0, s_s, -c_s[1] * s_s, 0.0, 0.0, 1.0);
    let h = inv_norm_d * h0 * norm_s;
    let h = h / h[(2, 2)];
    h.iter().all(|x| x.is_finite()).then(|| std::array::from_fn(|i| std::array::from_fn(|j| h[(i, j)])))
}

/// Squared reprojection error of `src → dst` under `h`, OpenCV style (`h[2][2]` taken as 1).
fn sq_error(h: &[[f64; 3]; 3], p: [f64; 2], q: [f64; 2]) -> f64 {
    let ww = 1.0 / (h[2][0] * p[0] + h[2][1] * p[1] + 1.0);
    let dx = (h[0][0] * p[0] + h[0][1] * p[1] + h[0][2]) * ww - q[0];
    let dy = (h[1][0] * p[0] + h[1][1] * p[1] + h[1][2]) * ww - q[1];
    dx * dx + dy * dy
}

/// Whether the last of `pts` lies on a line through two earlier ones (OpenCV `haveCollinearPoints`).
fn last_collinear(pts: &[[f64; 2]]) -> bool {
    let Some((last, rest)) = pts.split_last() else { return false };
    for (j, pj) in rest.iter().enumerate() {
        let (dx1, dy1) = (pj[0] - last[0], pj[1] - last[1]);
        for pk in &rest[..j] {
            let (dx2, dy2) = (pk[0] - last[0], pk[1] - last[1]);
            let tol = f32::EPSILON as f64 * (dx1.abs() + dy1.abs() + dx2.abs() + dy2.abs());
            if (dx2 * dy1 - dy2 * dx1).abs() <= tol {
                return true;
            }
        }
    }
    false
}

fn det3(a: [f64; 2], b: [f64; 2], c: [f64; 2]) -> f64 {
    (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
}

/// OpenCV's sample check: no collinear triple, and the four triangles have the same orientation in
/// both images (all flipped or none).
fn sample_ok(s: &[[f64; 2]; 4], d: &[[f64; 2]; 4]) -> bool {
    if last_collinear(s) || last_collinear(d) {
        return false;
    }
    const TRIS: [[usize; 3]; 4] = [[0, 1, 2], [1, 2, 3], [0, 2, 3], [0, 1, 3]];
    let negative = TRIS
        .iter()
        .filter(|t| det3(s[t[0]], s[t[1]], s[t[2]]) * det3(d[t[0]], d[t[1]], d[t[2]]) < 0.0)
        .count();
    negative == 0 || negative == 4
}

/// OpenCV `RANSACUpdateNumIters`.
fn update_iters(confidence: f64, outlier_ratio: f64, max_iters: usize) -> usize {
    let p = confidence.clamp(0.0, 1.0);
    let ep = outlier_ratio.clamp(0.0, 1.0);
    let num = (1.0 - p).max(f64::MIN_POSITIVE);
    let denom = 1.0 - (1.0 - ep).powi(4);
    if denom < f64::MIN_POSITIVE {
        return 0;
    }
    let (num, denom) = (num.ln(), denom.ln());
    if denom >= 0.0 || -num >= max_iters as f64 * -denom {
        max_iters
    } else {
        (num / denom).round() as usize
    }
}

fn count_inliers(
    h: &[[f64; 3]; 3],
    src: &[[f64; 2]],
    dst: &[[f64; 2]],
    thr2: f64,
    mask: &mut [bool],
) -> usize {
    let mut n = 0;
    for i in 0..src.len() {
        mask[i] = sq_error(h, src[i], dst[i]) <= thr2;
        n += mask[i] as usize;
    }
    n
}

/// Estimate the homography `src → dst` (pixels) by RANSAC as OpenCV's `findHomography` does.
/// `None` with fewer than 4 correspondences, or when no sample yields a model.
pub fn find_homography(
    src: &[[f64; 2]],
    dst: &[[f64; 2]],
    params: &RansacParams,
) -> Option<HomographyEstimate> {
    assert_eq!(src.len(), dst.len(), "find_homography: one destination per source point");
    let n = src.len();
    if n < 4 {
        return None;
    }
    let thr2 = params.threshold * params.threshold;
    let mut mask = vec![false; n];
    let (best_h, best_mask) = if n == 4 {
        let h = dlt(src, dst)?;
        (h, vec![true; 4])
    } else {
        let mut rng = ChaCha8Rng::seed_from_u64(params.seed);
        let mut best: Option<([[f64; 3]; 3], Vec<bool>, usize)> = None;
        let mut niters = params.max_iters;
        let mut iter = 0;
        while iter < niters {
            let Some(idx) = draw_sample(src, dst, &mut rng) else {
                if iter == 0 {
                    return None;
                }
                break;
            };
            iter += 1;
            let s = idx.map(|i| src[i]);
            let d = idx.map(|i| dst[i]);
            let Some(h) = dlt(&s, &d) else { continue };
            let good = count_inliers(&h, src, dst, thr2, &mut mask);
            if good > best.as_ref().map_or(3, |b| b.2.max(3)) {
                niters = update_iters(params.confidence, (n - good) as f64 / n as f64, niters);
                best = Some((h, mask.clone(), good));
            }
        }
        let (h, m, _) = best?;
        (h, m)
    };
    let (h, inliers) = refine(best_h, best_mask, src, dst);
    Some(HomographyEstimate { h, inliers })
}

/// A valid minimal sample (distinct indices, OpenCV's geometric checks), up to 10000 attempts.
fn draw_sample(src: &[[f64; 2]], dst: &[[f64; 2]], rng: &mut ChaCha8Rng) -> Option<[usize; 4]> {
    let n = src.len();
    for _ in 0..10_000 {
        let mut idx = [0usize; 4];
        for k in 0..4 {
            idx[k] = loop {
                let i = rng.random_range(0..n);
                if !idx[..k].contains(&i) {
                    break i;
                }
            };
        }
        if sample_ok(&idx.map(|i| src[i]), &idx.map(|i| dst[i])) {
            return Some(idx);
        }
    }
    None
}

/// OpenCV's post-processing: refit on the inliers by DLT, then 10 Levenberg–Marquardt steps on the
/// 8 free entries (`h[2][2] = 1`) minimising the reprojection error. The inlier mask is the RANSAC
/// model's.
fn refine(
    h: [[f64; 3]; 3],
    mask: Vec<bool>,
    src: &[[f64; 2]],
    dst: &[[f64; 2]],
) -> ([[f64; 3]; 3], Vec<bool>) {
    let (s, d): (Vec<[f64; 2]>, Vec<[f64; 2]>) =
        (0..src.len()).filter(|&i| mask[i]).map(|i| (src[i], dst[i])).unzip();
    if s.len() <= 4 {
        return (h, mask);
    }
    let h = dlt(&s, &d).unwrap_or(h);
    (levenberg_marquardt(h, &s, &d, 10), mask)
}

fn total_error(h: &[[f64; 3]; 3], s: &[[f64; 2]], d: &[[f64; 2]]) -> f64 {
    s.iter().zip(d).map(|(p, q)| sq_error(h, *p, *q)).sum()
}

fn levenberg_marquardt(h: [[f64; 3]; 3], s: &[[f64; 2]], d: &[[f64; 2]], iters: usize) -> [[f64; 3]; 3] {
    let to_vec = |h: &[[f64; 3]; 3]| SVector::<f64, 8>::from_fn(|k, _| h[k / 3][k % 3]);
    let to_h = |v: &SVector<f64, 8>| -> [[f64; 3]; 3] {
        std::array::from_fn(|i| std::array::from_fn(|j| if i == 2 && j == 2 { 1.0 } else { v[i * 3 + j] }))
    };
    let mut v = to_vec(&h);
    let mut err = total_error(&to_h(&v), s, d);
    let mut lambda = 1e-3;
    for _ in 0..iters {
        let mut jtj = SMatrix::<f64, 8, 8>::zeros();
        let mut jtr = SVector::<f64, 8>::zeros();
        for (p, q) in s.iter().zip(d) {
            let (x, y) = (p[0], p[1]);
            let w = v[6] * x + v[7] * y + 1.0;
            let ww = 1.0 / w;
            let u = (v[0] * x + v[1] * y + v[2]) * ww;
            let t = (v[3] * x + v[4] * y + v[5]) * ww;
            let ju = SVector::<f64, 8>::from([x * ww, y * ww, ww, 0.0, 0.0, 0.0, -u * x * ww, -u * y * ww]);
            let jt = SVector::<f64, 8>::from([0.0, 0.0, 0.0, x * ww, y * ww, ww, -t * x * ww, -t * y * ww]);
            jtj += ju * ju.transpose() + jt * jt.transpose();
            jtr += ju * (u - q[0]) + jt * (t - q[1]);
        }
        let mut improved = false;
        for _ in 0..10 {
            let mut a = jtj;
            for k in 0..8 {
                a[(k, k)] *= 1.0 + lambda;
            }
            let Some(step) = a.cholesky().map(|c| c.solve(&jtr)) else {
                lambda *= 10.0;
                continue;
            };
            let cand = v - step;
            let e = total_error(&to_h(&cand), s, d);
            if e.is_finite() && e < err {
                v = cand;
                err = e;
                lambda = (lambda / 10.0).max(1e-12);
                improved = true;
                break;
            }
            lambda *= 10.0;
        }
        if !improved {
            break;
        }
    }
    to_h(&v)
}

#[cfg(test)]
mod tests {
    use super::*;

    const H: [[f64; 3]; 3] = [[0.9, 0.1, 12.0], [-0.05, 1.1, -7.0], [2e-4, -1e-4, 1.0]];

    fn grid_points(n: usize) -> Vec<[f64; 2]> {
        (0..n).map(|i| [(i * 37 % 311) as f64, (i * 53 % 229) as f64]).collect()
    }

    fn close(a: &[[f64; 3]; 3], b: &[[f64; 3]; 3], tol: f64) -> bool {
        (0..3).all(|i| (0..3).all(|j| (a[i][j] - b[i][j]).abs() <= tol * (1.0 + b[i][j].abs())))
    }

    #[test]
    fn dlt_recovers_exact_homography() {
        let src = grid_points(4);
        let src = vec![src[0], [300.0, 5.0], [10.0, 200.0], [250.0, 220.0]];
        let dst: Vec<_> = src.iter().map(|&p| apply(&H, p)).collect();
        assert!(close(&dlt(&src, &dst).unwrap(), &H, 1e-9));
        let src = grid_points(50);
        let dst: Vec<_> = src.iter().map(|&p| apply(&H, p)).collect();
        assert!(close(&dlt(&src, &dst).unwrap(), &H, 1e-9));
    }

    #[test]
    fn ransac_rejects_outliers() {
        let src = grid_points(100);
        let mut dst: Vec<_> = src.iter().map(|&p| apply(&H, p)).collect();
        for i in (0..100).step_by(3) {
            dst[i] = [dst[i][0] + 40.0 + i as f64, dst[i][1] - 25.0];
        }
        let est = find_homography(&src, &dst, &RansacParams::opencv(3.0)).unwrap();
        assert!(close(&est.h, &H, 1e-6), "{:?}", est.h);
        for i in 0..100 {
            assert_eq!(est.inliers[i], i % 3 != 0, "point {i}");
        }
    }

    #[test]
    fn degenerate_inputs() {
        assert!(find_homography(&[[0.0, 0.0]; 3], &[[0.0, 0.0]; 3], &RansacParams::opencv(3.0)).is_none());
        let line: Vec<[f64; 2]> = (0..10).map(|i| [i as f64, 2.0 * i as f64]).collect();
        assert!(find_homography(&line, &line, &RansacParams::opencv(3.0)).is_none());
    }

    #[test]
    fn iteration_update_matches_formula() {
        // 50 % outliers: log(0.005) / log(1 − 0.5⁴) = 82.4 → 82.
        assert_eq!(update_iters(0.995, 0.5, 2000), 82);
        assert_eq!(update_iters(0.995, 0.0, 2000), 0);
        assert_eq!(update_iters(0.995, 0.99, 2000), 2000);
    }
}
