//! One RANSAC driver, [`ransac`], over a [`Model`] trait — used by the homography ([`find_homography`]),
//! the fundamental matrix ([`crate::epipolar`]) and the essential matrix on bearings and its
//! degeneracy checks ([`crate::two_view`]).
//!
//! The driver (OpenCV's `RANSACPointSetRegistrator`, calib3d `ptsetreg.cpp`, 4.x):
//!
//! - minimal samples of [`Model::sample_size`] distinct correspondences, drawn by a seeded
//!   generator and redrawn (up to 10 000 times) while [`Model::sample_ok`] rejects them;
//! - each sample gives zero or more candidate models ([`Model::fit_sample`]: one for a DLT, up to
//!   ten for the five-point solver); a correspondence is an inlier of a candidate when
//!   [`Model::residual`] is at most [`Model::bound`]`(threshold)`;
//! - a candidate with more inliers than the best so far (and at least the sample size) becomes the
//!   best and shrinks the iteration count to the standard adaptive bound
//!   `N = log(1 − p) / log(1 − w^s)` (p the confidence, w the inlier ratio, s the sample size),
//!   rounded to the nearest integer and never above the current count (OpenCV's
//!   `RANSACUpdateNumIters`);
//! - a least-squares refit on the best model's inliers ([`Model::refit`]); where
//!   [`Model::rescore_refit`] says so the refit's own inliers replace the mask when there are at
//!   least as many.
//!
//! With exactly [`Model::sample_size`] correspondences there is no sampling: the candidates of the
//! whole set are scored.
//!
//! The homography follows OpenCV's `findHomography(src, dst, RANSAC, thr)`:
//!
//! - samples rejected when 3 points are collinear (in either image) or when the 4 triangles'
//!   orientations are inconsistent between the images;
//! - model by [`warp_lut::homography_dlt`] (exact for the 4 points of a sample; the normalised DLT
//!   as OpenCV's kernel for more), `H[2][2] = 1`;
//! - inlier when the squared reprojection error `|H·src − dst|²` is `≤ thr²`;
//! - final refit on the inliers (DLT), then 10 Levenberg–Marquardt iterations minimising the
//!   reprojection error in the second image; the mask stays the RANSAC model's.
//!
//! The random sampling is seeded and deterministic, but it is not OpenCV's generator: estimates on
//! noisy data agree with OpenCV's to well within a pixel, not bit for bit.

use nalgebra::{SMatrix, SVector};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use warp_lut::homography_dlt;

/// RANSAC settings; [`RansacParams::opencv`] gives `findHomography`'s defaults.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RansacParams {
    /// Largest residual of an inlier, in the model's unit: pixels (homography: reprojection error,
    /// fundamental matrix: Sampson distance), degrees (essential matrix: angular error).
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

/// A model RANSAC can fit: what a minimal sample is, how it becomes candidate models, how far one
/// correspondence is from a model, and how the inliers refit it.
pub trait Model {
    /// One correspondence (a pixel pair, a bearing pair).
    type Datum: Copy;
    /// A fitted model (a 3×3 matrix, a rotation).
    type Fit: Clone;
    /// Correspondences in a minimal sample.
    fn sample_size(&self) -> usize;
    /// Whether a minimal sample is worth fitting (e.g. not collinear); every sample by default.
    fn sample_ok(&self, _sample: &[Self::Datum]) -> bool {
        true
    }
    /// The candidate models of a minimal sample (possibly none), appended to `out`.
    fn fit_sample(&self, sample: &[Self::Datum], out: &mut Vec<Self::Fit>);
    /// The residual of one correspondence, compared with [`Model::bound`].
    fn residual(&self, fit: &Self::Fit, datum: &Self::Datum) -> f64;
    /// The largest residual of an inlier for a threshold in the model's unit (the identity by
    /// default; e.g. the squared threshold for a squared residual).
    fn bound(&self, threshold: f64) -> f64 {
        threshold
    }
    /// The least-squares model of `inliers` (the best RANSAC model's), starting from `fit`; `None`
    /// keeps `fit`.
    fn refit(&self, inliers: &[Self::Datum], fit: &Self::Fit) -> Option<Self::Fit>;
    /// Whether the refit's own inliers replace the RANSAC model's mask (when there are at least as
    /// many); `true` by default.
    fn rescore_refit(&self) -> bool {
        true
    }
}

/// What [`ransac`] found: the refitted model, its inlier mask and the samples drawn.
#[derive(Clone, Debug, PartialEq)]
pub struct Estimate<F> {
    pub model: F,
    pub inliers: Vec<bool>,
    /// Minimal samples fitted (0 when the data was one minimal sample).
    pub iterations: usize,
}

impl<F> Estimate<F> {
    /// Number of inliers.
    pub fn inlier_count(&self) -> usize {
        self.inliers.iter().filter(|&&b| b).count()
    }
}

/// The standard adaptive RANSAC iteration count `log(1 − p) / log(1 − w^s)` for confidence `p`,
/// inlier ratio `w` and sample size `s`, rounded, never above `max_iters` (OpenCV's
/// `RANSACUpdateNumIters`); 0 when every correspondence is an inlier.
pub fn iterations_needed(confidence: f64, inlier_ratio: f64, sample_size: usize, max_iters: usize) -> usize {
    update_iters(confidence, 1.0 - inlier_ratio, sample_size, max_iters)
}

/// [`iterations_needed`] from the outlier ratio, in OpenCV's arithmetic.
fn update_iters(confidence: f64, outlier_ratio: f64, sample_size: usize, max_iters: usize) -> usize {
    let p = confidence.clamp(0.0, 1.0);
    let ep = outlier_ratio.clamp(0.0, 1.0);
    let num = (1.0 - p).max(f64::MIN_POSITIVE);
    let denom = 1.0 - (1.0 - ep).powi(sample_size as i32);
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

/// Fit `model` to `data` by RANSAC (module documentation). `None` with fewer correspondences than
/// a minimal sample, when no sample passes [`Model::sample_ok`], or when no candidate has at least
/// [`Model::sample_size`] inliers.
pub fn ransac<M: Model>(model: &M, data: &[M::Datum], params: &RansacParams) -> Option<Estimate<M::Fit>> {
    let (n, s) = (data.len(), model.sample_size());
    if n < s || s == 0 {
        return None;
    }
    let bound = model.bound(params.threshold);
    let mut mask = vec![false; n];
    let mut fits = Vec::new();
    let mut best: Option<(M::Fit, Vec<bool>, usize)> = None;
    let mut iterations = 0;
    if n == s {
        model.fit_sample(data, &mut fits);
        for f in fits.drain(..) {
            let good = count_inliers(model, &f, data, bound, &mut mask, 0);
            if good == s && best.is_none() {
                best = Some((f, mask.clone(), good));
            }
        }
    } else {
        let mut rng = ChaCha8Rng::seed_from_u64(params.seed);
        let mut niters = params.max_iters;
        let mut idx = vec![0usize; s];
        let mut sample = Vec::with_capacity(s);
        while iterations < niters {
            if !draw_sample(model, data, &mut rng, &mut idx, &mut sample) {
                if iterations == 0 {
                    return None;
                }
                break;
            }
            iterations += 1;
            model.fit_sample(&sample, &mut fits);
            for f in fits.drain(..) {
                let need = best.as_ref().map_or(s - 1, |b| b.2.max(s - 1));
                let good = count_inliers(model, &f, data, bound, &mut mask, need);
                if good > need {
                    niters = update_iters(params.confidence, (n - good) as f64 / n as f64, s, niters);
                    best = Some((f, mask.clone(), good));
                }
            }
        }
    }
    let (fit, mask, good) = best?;
    let inlier_data: Vec<M::Datum> = data.iter().zip(&mask).filter(|(_, &m)| m).map(|(d, _)| *d).collect();
    let Some(refit) = model.refit(&inlier_data, &fit) else {
        return Some(Estimate { model: fit, inliers: mask, iterations });
    };
    if !model.rescore_refit() {
        return Some(Estimate { model: refit, inliers: mask, iterations });
    }
    let mut mask2 = vec![false; n];
    if count_inliers(model, &refit, data, bound, &mut mask2, 0) >= good {
        Some(Estimate { model: refit, inliers: mask2, iterations })
    } else {
        Some(Estimate { model: fit, inliers: mask, iterations })
    }
}

/// Inliers of `fit` into `mask`, and their count; stops early (with a count `≤ need`) once the
/// count can no longer exceed `need`.
fn count_inliers<M: Model>(
    model: &M,
    fit: &M::Fit,
    data: &[M::Datum],
    bound: f64,
    mask: &mut [bool],
    need: usize,
) -> usize {
    let n = data.len();
    let mut good = 0;
    for (i, d) in data.iter().enumerate() {
        let ok = model.residual(fit, d) <= bound;
        mask[i] = ok;
        good += ok as usize;
        if good + (n - 1 - i) <= need {
            return good;
        }
    }
    good
}

/// A minimal sample accepted by [`Model::sample_ok`] (distinct indices), up to 10 000 attempts.
fn draw_sample<M: Model>(
    model: &M,
    data: &[M::Datum],
    rng: &mut ChaCha8Rng,
    idx: &mut [usize],
    sample: &mut Vec<M::Datum>,
) -> bool {
    let n = data.len();
    for _ in 0..10_000 {
        for k in 0..idx.len() {
            idx[k] = loop {
                let i = rng.random_range(0..n);
                if !idx[..k].contains(&i) {
                    break i;
                }
            };
        }
        sample.clear();
        sample.extend(idx.iter().map(|&i| data[i]));
        if model.sample_ok(sample) {
            return true;
        }
    }
    false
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

/// The pixel homography as a RANSAC [`Model`] (OpenCV's `findHomography`, module documentation):
/// correspondences `(src, dst)`, residual the squared reprojection error.
#[derive(Clone, Copy, Debug, Default)]
pub struct HomographyModel;

impl Model for HomographyModel {
    type Datum = ([f64; 2], [f64; 2]);
    type Fit = [[f64; 3]; 3];
    fn sample_size(&self) -> usize {
        4
    }
    fn sample_ok(&self, sample: &[Self::Datum]) -> bool {
        let s: [[f64; 2]; 4] = std::array::from_fn(|i| sample[i].0);
        let d: [[f64; 2]; 4] = std::array::from_fn(|i| sample[i].1);
        sample_ok(&s, &d)
    }
    fn fit_sample(&self, sample: &[Self::Datum], out: &mut Vec<Self::Fit>) {
        let s: [[f64; 2]; 4] = std::array::from_fn(|i| sample[i].0);
        let d: [[f64; 2]; 4] = std::array::from_fn(|i| sample[i].1);
        out.extend(homography_dlt(&s, &d));
    }
    fn residual(&self, h: &Self::Fit, (p, q): &Self::Datum) -> f64 {
        sq_error(h, *p, *q)
    }
    fn bound(&self, threshold: f64) -> f64 {
        threshold * threshold
    }
    /// OpenCV's post-processing: refit on the inliers by DLT, then 10 Levenberg–Marquardt steps on
    /// the 8 free entries (`h[2][2] = 1`) minimising the reprojection error.
    fn refit(&self, inliers: &[Self::Datum], h: &Self::Fit) -> Option<Self::Fit> {
        if inliers.len() <= 4 {
            return None;
        }
        let (s, d): (Vec<[f64; 2]>, Vec<[f64; 2]>) = inliers.iter().copied().unzip();
        let h = homography_dlt(&s, &d).unwrap_or(*h);
        Some(levenberg_marquardt(h, &s, &d, 10))
    }
    fn rescore_refit(&self) -> bool {
        false
    }
}

/// Estimate the homography `src → dst` (pixels) by RANSAC as OpenCV's `findHomography` does.
/// `None` with fewer than 4 correspondences, or when no sample yields a model.
pub fn find_homography(
    src: &[[f64; 2]],
    dst: &[[f64; 2]],
    params: &RansacParams,
) -> Option<HomographyEstimate> {
    assert_eq!(src.len(), dst.len(), "find_homography: one destination per source point");
    let data: Vec<([f64; 2], [f64; 2])> = src.iter().copied().zip(dst.iter().copied()).collect();
    let est = ransac(&HomographyModel, &data, params)?;
    Some(HomographyEstimate { h: est.model, inliers: est.inliers })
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
        assert!(close(&homography_dlt(&src, &dst).unwrap(), &H, 1e-9));
        let src = grid_points(50);
        let dst: Vec<_> = src.iter().map(|&p| apply(&H, p)).collect();
        assert!(close(&homography_dlt(&src, &dst).unwrap(), &H, 1e-9));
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

    /// `y = x + c`: one-point samples giving two candidates (one of them absurd), refit by the mean.
    struct Offset;
    impl Model for Offset {
        type Datum = (f64, f64);
        type Fit = f64;
        fn sample_size(&self) -> usize {
            1
        }
        fn fit_sample(&self, s: &[(f64, f64)], out: &mut Vec<f64>) {
            out.extend([s[0].1 - s[0].0 + 1000.0, s[0].1 - s[0].0]);
        }
        fn residual(&self, c: &f64, (x, y): &(f64, f64)) -> f64 {
            (y - x - c).abs()
        }
        fn refit(&self, inl: &[(f64, f64)], _c: &f64) -> Option<f64> {
            Some(inl.iter().map(|(x, y)| y - x).sum::<f64>() / inl.len() as f64)
        }
    }

    #[test]
    fn the_driver_scores_every_candidate_and_refits() {
        let data: Vec<(f64, f64)> = (0..40)
            .map(|i| {
                let x = i as f64;
                if i % 4 == 0 {
                    (x, 100.0 - x)
                } else {
                    (x, x + 5.0 + if i % 2 == 0 { 0.1 } else { -0.1 })
                }
            })
            .collect();
        let p = RansacParams { threshold: 0.5, confidence: 0.99, max_iters: 100, seed: 3 };
        let est = ransac(&Offset, &data, &p).unwrap();
        assert!((est.model - (5.0 - 1.0 / 30.0)).abs() < 1e-12, "the mean of the inliers: {}", est.model);
        assert_eq!(est.inlier_count(), 30);
        assert!(est.iterations >= 1 && est.iterations <= 10, "{} samples for 75 % inliers", est.iterations);
        // one minimal sample of data: no sampling
        let one = ransac(&Offset, &data[1..2], &p).unwrap();
        assert_eq!((one.iterations, one.inliers.clone()), (0, vec![true]));
        assert!(ransac(&Offset, &[], &p).is_none());
        // same seed, same estimate
        assert_eq!(ransac(&Offset, &data, &p), ransac(&Offset, &data, &p));
    }

    #[test]
    fn iteration_update_matches_formula() {
        // 50 % inliers: log(0.005) / log(1 − 0.5⁴) = 82.4 → 82.
        assert_eq!(iterations_needed(0.995, 0.5, 4, 2000), 82);
        assert_eq!(iterations_needed(0.995, 1.0, 4, 2000), 0);
        assert_eq!(iterations_needed(0.995, 0.01, 4, 2000), 2000);
        // 30 % inliers, 5-point samples, 99 %: log(0.01) / log(1 − 0.3⁵) = 1893.2
        assert_eq!(iterations_needed(0.99, 0.3, 5, 10_000), 1893);
        assert_eq!(iterations_needed(0.99, 0.3, 5, 1000), 1000);
    }
}
