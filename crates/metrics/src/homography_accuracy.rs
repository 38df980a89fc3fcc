//! Homography estimation correctness H_c (`docs/conventions.md` §6; rpautrat/SuperPoint `compute_homography`).

use crate::matching::mutual_matches;
use crate::matching_score::Kept;
use crate::ransac::{find_homography, RansacParams};
use crate::region::{shared_in_a, shared_in_b, to_f64};
use anyhow::{Context, Result};
use keypoints::{gather_descriptors, Detections};
use serde::Serialize;
use warp_lut::ImageMapping;

/// H_c of one image pair.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct HomographyPair {
    /// Shared first-image points (forward mapping inside B), after top-k.
    pub n1: usize,
    /// Shared second-image points (inverse mapping inside A), after top-k.
    pub n2: usize,
    /// Mutual nearest-neighbour descriptor matches.
    pub matches: usize,
    /// RANSAC inliers among the matches.
    pub inliers: usize,
    /// Mean distance (pixels of B) between the four corners of A mapped by the estimate and by the
    /// truth; `None` when no homography could be estimated (fewer than 4 matches, degenerate) or
    /// the truth is undefined at a corner.
    pub corner_error: Option<f64>,
    /// `corner_error ≤ eps`; a pair without an estimate is incorrect.
    pub correct: bool,
}

/// The corners `(0,0), (W−1,0), (0,H−1), (W−1,H−1)` of a `[W, H]` image, pixels.
pub fn corners(size: [u32; 2]) -> [[f64; 2]; 4] {
    let (w, h) = (size[0] as f64 - 1.0, size[1] as f64 - 1.0);
    [[0.0, 0.0], [w, 0.0], [0.0, h], [w, h]]
}

/// H_c of one pair: shared points (top `k` of each image by score), mutual nearest-neighbour
/// matching of their descriptors (L2 or Hamming), homography by RANSAC (`ransac`, e.g.
/// [`RansacParams::opencv`]`(3.0)`), mean corner error against `mapping`; correct if `≤ eps` px.
/// Errors when either side lacks descriptors or their kinds differ.
pub fn homography_accuracy(
    det_a: &Detections,
    det_b: &Detections,
    mapping: &dyn ImageMapping,
    k: usize,
    eps: f64,
    ransac: &RansacParams,
) -> Result<HomographyPair> {
    let Kept { n1, n2, matches } = shared_mutual_matches(det_a, det_b, mapping, k)?;
    let src: Vec<[f64; 2]> = matches.iter().map(|m| to_f64(det_a.points[m.0])).collect();
    let dst: Vec<[f64; 2]> = matches.iter().map(|m| to_f64(det_b.points[m.1])).collect();
    let est = find_homography(&src, &dst, ransac);
    let inliers = est.as_ref().map_or(0, |e| e.inliers.iter().filter(|&&b| b).count());
    let corner_error = est.as_ref().and_then(|e| {
        let cs = corners(mapping.size_a());
        let mut sum = 0.0;
        for c in cs {
            let t = mapping.forward(c)?;
            let q = e.apply(c);
            sum += ((q[0] - t[0]).powi(2) + (q[1] - t[1]).powi(2)).sqrt();
        }
        let mean = sum / 4.0;
        mean.is_finite().then_some(mean)
    });
    let correct = corner_error.is_some_and(|e| e <= eps);
    Ok(HomographyPair { n1, n2, matches: matches.len(), inliers, corner_error, correct })
}

/// The matches [`homography_accuracy`] gives its RANSAC, `(index into det_a, index into det_b)`:
/// what a figure of H_c draws.
pub fn homography_matches(
    det_a: &Detections,
    det_b: &Detections,
    mapping: &dyn ImageMapping,
    k: usize,
) -> Result<Vec<(usize, usize)>> {
    Ok(shared_mutual_matches(det_a, det_b, mapping, k)?.matches)
}

/// Kept points of each image and the mutual matches of their descriptors.
fn shared_mutual_matches(
    det_a: &Detections,
    det_b: &Detections,
    mapping: &dyn ImageMapping,
    k: usize,
) -> Result<Kept<(usize, usize)>> {
    let sa = shared_in_a(det_a, mapping, k);
    let sb = shared_in_b(det_b, mapping, k);
    let ia: Vec<usize> = sa.iter().map(|s| s.0).collect();
    let ib: Vec<usize> = sb.iter().map(|s| s.0).collect();
    let da = det_a.descriptors.as_ref().context("H_c needs descriptors: first image has none")?;
    let db = det_b.descriptors.as_ref().context("H_c needs descriptors: second image has none")?;
    let matches = mutual_matches(&gather_descriptors(da, &ia), &gather_descriptors(db, &ib))?;
    Ok(Kept { n1: sa.len(), n2: sb.len(), matches: matches.iter().map(|m| (ia[m.a], ib[m.b])).collect() })
}

/// Fraction of correct pairs; `None` for no pairs.
pub fn homography_accuracy_rate(pairs: &[HomographyPair]) -> Option<f64> {
    crate::mean(pairs.iter().map(|p| p.correct as u8 as f64))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_mapping::Affine;
    use keypoints::Descriptors;

    /// `n` points on a jittered grid of A with random unit descriptors; B = the same under `m`,
    /// plus `shift` px on every B point (a systematic error that moves the estimate).
    fn pair(m: &Affine, shift: f32) -> (Detections, Detections) {
        let n = 64;
        let pts: Vec<[f32; 2]> = (0..n)
            .map(|i| [10.0 + (i % 8) as f32 * 25.0 + (i * 7 % 5) as f32, 12.0 + (i / 8) as f32 * 22.0])
            .collect();
        let desc: Vec<f32> = (0..n * 4).map(|i| ((i * 7919) % 101) as f32 / 101.0).collect();
        let scores: Vec<f32> = (0..n).map(|i| 1.0 - i as f32 / n as f32).collect();
        let b_pts: Vec<[f32; 2]> = pts
            .iter()
            .map(|p| {
                let q = m.forward([p[0] as f64, p[1] as f64]).unwrap();
                [q[0] as f32 + shift, q[1] as f32]
            })
            .collect();
        let d = Some(Descriptors::Float { dim: 4, data: desc });
        (
            Detections { points: pts, scores: scores.clone(), descriptors: d.clone() },
            Detections { points: b_pts, scores, descriptors: d },
        )
    }

    #[test]
    fn exact_pair_is_correct_and_eps_boundary_is_inclusive() {
        let m =
            Affine { m: [[1.0, 0.1], [0.0, 0.95]], t: [3.0, 4.0], size_a: [240, 200], size_b: [260, 220] };
        let (a, b) = pair(&m, 0.0);
        let r = homography_accuracy(&a, &b, &m, 1000, 3.0, &RansacParams::opencv(3.0)).unwrap();
        assert_eq!((r.n1, r.n2, r.matches, r.inliers), (64, 64, 64, 64));
        assert!(r.corner_error.unwrap() < 1e-6 && r.correct);
        // Every B point shifted by 2 px: the estimate is off by exactly 2 px at every corner.
        let (a, b) = pair(&m, 2.0);
        let r = homography_accuracy(&a, &b, &m, 1000, 3.0, &RansacParams::opencv(3.0)).unwrap();
        assert!((r.corner_error.unwrap() - 2.0).abs() < 1e-4, "{r:?}");
        let e = r.corner_error.unwrap();
        let at = homography_accuracy(&a, &b, &m, 1000, e, &RansacParams::opencv(3.0)).unwrap();
        assert!(at.correct, "≤ eps is correct");
        let below = homography_accuracy(&a, &b, &m, 1000, e - 1e-9, &RansacParams::opencv(3.0)).unwrap();
        assert!(!below.correct);
        assert_eq!(homography_accuracy_rate(&[at, below]), Some(0.5));
    }

    #[test]
    fn too_few_matches_is_incorrect_and_missing_descriptors_is_an_error() {
        let m = Affine::translation([0.0, 0.0], [240, 200], [240, 200]);
        let (a, b) = pair(&m, 0.0);
        let r = homography_accuracy(&a, &b, &m, 3, 3.0, &RansacParams::opencv(3.0)).unwrap();
        assert_eq!((r.n1, r.matches, r.corner_error, r.correct), (3, 3, None, false));
        let no_desc = Detections { descriptors: None, ..a.clone() };
        assert!(homography_accuracy(&no_desc, &b, &m, 10, 3.0, &RansacParams::opencv(3.0)).is_err());
    }
}
