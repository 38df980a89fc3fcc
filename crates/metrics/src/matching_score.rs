//! Matching score M_c and RMSE (`docs/conventions.md` §6, RobotCar protocol of the FisheyeSuperPoint paper).

use crate::matching::nearest_neighbours;
use crate::region::{shared_in_a, shared_in_b, to_f64};
use anyhow::{Context, Result};
use keypoints::{gather_descriptors, Detections};
use serde::Serialize;
use warp_lut::ImageMapping;

/// M_c of one image pair, with what RMSE needs.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct MatchingPair {
    /// First-image points kept (forward mapping inside B), after top-k.
    pub n1: usize,
    /// Second-image points kept (inverse mapping inside A), after top-k.
    pub n2: usize,
    /// Matches `|M|`: one per kept first-image point (none when the second image has no points).
    pub matches: usize,
    /// `|G|`: matches with `d < eps`.
    pub inliers: usize,
    /// `|G| / |M|`; `None` when there are no matches (the pair is skipped in the mean).
    pub matching_score: Option<f64>,
    /// `Σ d²` over the matches, pixels² (for the pooled RMSE).
    pub sum_sq_distance: f64,
    /// `Σ d²` over the inliers (`d < eps`), pixels² (for the pooled inlier RMSE).
    pub sum_sq_inlier_distance: f64,
    /// `d` of every match, pixels of B, in the order of the kept first-image points.
    #[serde(skip)]
    pub distances: Vec<f64>,
}

/// M_c of one pair: top `k` mask-filtered points of each image, each first-image point matched to
/// its nearest second-image point by descriptor distance (one direction), `d = |F(x) − match|`
/// pixels of B, inliers `d < eps`. Errors when descriptors are missing or of different kinds.
pub fn matching_score(
    det_a: &Detections,
    det_b: &Detections,
    mapping: &dyn ImageMapping,
    k: usize,
    eps: f64,
) -> Result<MatchingPair> {
    let Kept { n1, n2, matches: scored } = scored_matches(det_a, det_b, mapping, k)?;
    let distances: Vec<f64> = scored.iter().map(|s| s.2).collect();
    let inliers = distances.iter().filter(|&&d| d < eps).count();
    let matches = distances.len();
    Ok(MatchingPair {
        n1,
        n2,
        matches,
        inliers,
        matching_score: (matches > 0).then(|| inliers as f64 / matches as f64),
        sum_sq_distance: distances.iter().map(|d| d * d).sum(),
        sum_sq_inlier_distance: distances.iter().filter(|&&d| d < eps).map(|d| d * d).sum(),
        distances,
    })
}

/// The matches [`matching_score`] counts, `(index into det_a, index into det_b, d)` in the order
/// of the kept first-image points: what a figure of M_c draws (correct where `d < eps`).
pub fn matching_score_matches(
    det_a: &Detections,
    det_b: &Detections,
    mapping: &dyn ImageMapping,
    k: usize,
) -> Result<Vec<(usize, usize, f64)>> {
    Ok(scored_matches(det_a, det_b, mapping, k)?.matches)
}

/// How many points of each image were kept, and the matches among them.
pub(crate) struct Kept<M> {
    pub n1: usize,
    pub n2: usize,
    pub matches: Vec<M>,
}

/// Kept points of each image and the one-directional matches with their `d`.
fn scored_matches(
    det_a: &Detections,
    det_b: &Detections,
    mapping: &dyn ImageMapping,
    k: usize,
) -> Result<Kept<(usize, usize, f64)>> {
    let sa = shared_in_a(det_a, mapping, k);
    let sb = shared_in_b(det_b, mapping, k);
    let ia: Vec<usize> = sa.iter().map(|s| s.0).collect();
    let ib: Vec<usize> = sb.iter().map(|s| s.0).collect();
    let da = det_a.descriptors.as_ref().context("M_c needs descriptors: first image has none")?;
    let db = det_b.descriptors.as_ref().context("M_c needs descriptors: second image has none")?;
    let nn = nearest_neighbours(&gather_descriptors(da, &ia), &gather_descriptors(db, &ib))?;
    let scored = nn
        .iter()
        .map(|m| {
            let f = sa[m.a].1;
            let q = to_f64(det_b.points[ib[m.b]]);
            (ia[m.a], ib[m.b], ((f[0] - q[0]).powi(2) + (f[1] - q[1]).powi(2)).sqrt())
        })
        .collect();
    Ok(Kept { n1: sa.len(), n2: sb.len(), matches: scored })
}

/// Mean M_c over the pairs with matches; `None` when there are none.
pub fn mean_matching_score(pairs: &[MatchingPair]) -> Option<f64> {
    crate::mean(pairs.iter().filter_map(|p| p.matching_score))
}

/// RMSE `√(mean d²)` over all matches of all pairs (pooled, not a mean of per-pair RMSEs), pixels.
pub fn rmse(pairs: &[MatchingPair]) -> Option<f64> {
    let n: usize = pairs.iter().map(|p| p.matches).sum();
    let s: f64 = pairs.iter().map(|p| p.sum_sq_distance).sum();
    (n > 0).then(|| (s / n as f64).sqrt())
}

/// Inlier RMSE `√(mean d²)` over the matches with `d < eps` of all pairs (pooled), pixels: the
/// localisation error of the correct matches, which the paper's RMSE (outliers included) hides.
pub fn inlier_rmse(pairs: &[MatchingPair]) -> Option<f64> {
    let n: usize = pairs.iter().map(|p| p.inliers).sum();
    let s: f64 = pairs.iter().map(|p| p.sum_sq_inlier_distance).sum();
    (n > 0).then(|| (s / n as f64).sqrt())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_mapping::Affine;
    use keypoints::Descriptors;

    fn det(points: Vec<[f32; 2]>, desc: Vec<f32>) -> Detections {
        let n = points.len();
        Detections {
            points,
            scores: (0..n).map(|i| 1.0 - i as f32 / 100.0).collect(),
            descriptors: Some(Descriptors::Float { dim: 1, data: desc }),
        }
    }

    #[test]
    fn known_distances_give_mc_and_rmse() {
        let m = Affine::translation([1.0, 0.0], [100, 100], [100, 100]);
        // A points map to (11,10), (21,10), (31,10), (41,10). Descriptors pick B points at
        // distances 0, 3 (boundary: not an inlier), 2.9, 4 from the truth.
        let a = det(vec![[10.0, 10.0], [20.0, 10.0], [30.0, 10.0], [40.0, 10.0]], vec![0.0, 1.0, 2.0, 3.0]);
        let b = det(vec![[11.0, 10.0], [21.0, 13.0], [33.9, 10.0], [41.0, 14.0]], vec![0.0, 1.0, 2.0, 3.0]);
        let r = matching_score(&a, &b, &m, 300, 3.0).unwrap();
        assert_eq!((r.n1, r.n2, r.matches, r.inliers), (4, 4, 4, 2));
        assert_eq!(r.matching_score, Some(0.5));
        for (d, want) in r.distances.iter().zip([0.0, 3.0, 2.9, 4.0]) {
            assert!((d - want).abs() < 1e-5);
        }
        // Second pair: one match at distance 1 → pooled RMSE √((0 + 9 + 8.41 + 16 + 1) / 5).
        let a2 = det(vec![[50.0, 50.0]], vec![7.0]);
        let b2 = det(vec![[52.0, 50.0]], vec![7.0]);
        let r2 = matching_score(&a2, &b2, &m, 300, 3.0).unwrap();
        assert_eq!(r2.matching_score, Some(1.0));
        let want = ((9.0 + 8.41 + 16.0 + 1.0) / 5.0f64).sqrt();
        assert!((rmse(&[r.clone(), r2.clone()]).unwrap() - want).abs() < 1e-5);
        // inliers: d = 0, 2.9 and 1 (d = 3 and 4 are not below ε = 3)
        let want_in = ((0.0 + 8.41 + 1.0) / 3.0f64).sqrt();
        assert!((inlier_rmse(&[r.clone(), r2.clone()]).unwrap() - want_in).abs() < 1e-5);
        assert_eq!(mean_matching_score(&[r, r2]), Some(0.75));
    }

    #[test]
    fn one_directional_top_k_and_masks() {
        let m = Affine::translation([0.0, 0.0], [100, 100], [100, 100]);
        // Both A points choose the same B point (not mutual): two matches.
        let a = det(vec![[10.0, 10.0], [12.0, 10.0], [150.0, 10.0]], vec![0.0, 0.1, 0.0]);
        let b = det(vec![[10.0, 10.0], [60.0, 60.0]], vec![0.0, 5.0]);
        let r = matching_score(&a, &b, &m, 300, 3.0).unwrap();
        assert_eq!((r.n1, r.n2, r.matches, r.inliers), (2, 2, 2, 2));
        let r = matching_score(&a, &b, &m, 1, 3.0).unwrap();
        assert_eq!((r.n1, r.n2, r.matches), (1, 1, 1));
        let empty = det(vec![], vec![]);
        let r = matching_score(&a, &empty, &m, 300, 3.0).unwrap();
        assert_eq!((r.matches, r.matching_score), (0, None));
        assert_eq!(rmse(&[r]), None);
    }
}
