//! Which detections two images share under a known mapping, and top-k by score (`docs/conventions.md` §6).

use keypoints::Detections;
use warp_lut::ImageMapping;

/// Whether pixel `p` lies inside a `[width, height]` image: `[−0.5, W−0.5) × [−0.5, H−0.5)` (`docs/conventions.md` §1).
pub fn inside(p: [f64; 2], size: [u32; 2]) -> bool {
    p[0] >= -0.5 && p[1] >= -0.5 && p[0] < size[0] as f64 - 0.5 && p[1] < size[1] as f64 - 0.5
}

/// Indices of the best `k` of `candidates` by descending `scores[i]` (stable: ties keep their order).
pub fn top_k(candidates: Vec<usize>, scores: &[f32], k: usize) -> Vec<usize> {
    let mut c = candidates;
    c.sort_by(|&a, &b| scores[b].total_cmp(&scores[a]));
    c.truncate(k);
    c
}

/// Points of image A (`det_a`, pixels of A) whose forward mapping is valid and inside image B; the
/// best `k` by score. Returns `(index into det_a, position in B)`, best first.
pub fn shared_in_a(det_a: &Detections, mapping: &dyn ImageMapping, k: usize) -> Vec<(usize, [f64; 2])> {
    shared(det_a, k, |p| mapping.forward(p).filter(|&q| inside(q, mapping.size_b())))
}

/// Points of image B (`det_b`, pixels of B) whose inverse mapping is valid and inside image A; the
/// best `k` by score. Returns `(index into det_b, position in A)`, best first.
pub fn shared_in_b(det_b: &Detections, mapping: &dyn ImageMapping, k: usize) -> Vec<(usize, [f64; 2])> {
    shared(det_b, k, |p| mapping.inverse(p).filter(|&q| inside(q, mapping.size_a())))
}

fn shared(det: &Detections, k: usize, map: impl Fn([f64; 2]) -> Option<[f64; 2]>) -> Vec<(usize, [f64; 2])> {
    let mapped: Vec<Option<[f64; 2]>> = det.points.iter().map(|p| map([p[0] as f64, p[1] as f64])).collect();
    let valid = (0..det.len()).filter(|&i| mapped[i].is_some() && !det.scores[i].is_nan()).collect();
    top_k(valid, &det.scores, k).into_iter().map(|i| (i, mapped[i].unwrap())).collect()
}

/// `p` as `f64` pixels.
pub fn to_f64(p: [f32; 2]) -> [f64; 2] {
    [p[0] as f64, p[1] as f64]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_mapping::{Affine, PartlyUndefined};

    #[test]
    fn inside_uses_half_pixel_bounds() {
        let s = [4, 3];
        assert!(inside([-0.5, -0.5], s));
        assert!(!inside([-0.5001, 0.0], s));
        assert!(inside([3.4999, 2.4999], s));
        assert!(!inside([3.5, 0.0], s));
        assert!(!inside([0.0, 2.5], s));
    }

    #[test]
    fn shared_filters_region_then_takes_top_k() {
        // Shift by +10 px in x; B is 20 px wide, so A points with x ≥ 9.5 leave B.
        let m = Affine::translation([10.0, 0.0], [40, 10], [20, 10]);
        let det = Detections {
            points: vec![[0.0, 0.0], [9.4, 1.0], [9.5, 1.0], [3.0, 3.0], [30.0, 3.0]],
            scores: vec![0.1, 0.2, 0.99, 0.5, 0.98],
            descriptors: None,
        };
        let s = shared_in_a(&det, &m, 10);
        assert_eq!(s.iter().map(|x| x.0).collect::<Vec<_>>(), vec![3, 1, 0]);
        assert_eq!(s[0].1, [13.0, 3.0]);
        let s = shared_in_a(&det, &m, 2);
        assert_eq!(s.iter().map(|x| x.0).collect::<Vec<_>>(), vec![3, 1]);
        // B points map back by −10: x < 9.5 leaves A.
        let det_b =
            Detections { points: vec![[9.0, 0.0], [9.5, 0.0]], scores: vec![0.5, 0.4], descriptors: None };
        let s = shared_in_b(&det_b, &m, 10);
        assert_eq!(s.iter().map(|x| x.0).collect::<Vec<_>>(), vec![1]);
    }

    #[test]
    fn undefined_mapping_drops_points() {
        let m = PartlyUndefined { inner: Affine::translation([0.0, 0.0], [50, 50], [50, 50]), cut: 10.0 };
        let det =
            Detections { points: vec![[5.0, 5.0], [20.0, 5.0]], scores: vec![0.9, 0.1], descriptors: None };
        assert_eq!(shared_in_a(&det, &m, 10).iter().map(|s| s.0).collect::<Vec<_>>(), vec![1]);
        assert_eq!(shared_in_b(&det, &m, 10).iter().map(|s| s.0).collect::<Vec<_>>(), vec![1]);
    }
}
