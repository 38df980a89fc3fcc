//! Which detections two images share under a known mapping, and top-k by score (`docs/conventions.md` §6).

use keypoints::{Detections, KeypointMask};
use std::sync::Arc;
use warp_lut::ImageMapping;

/// A mapping between two images of one camera frame restricted to where a keypoint mask allows
/// points in both: undefined from a masked pixel and onto one. With it, a point whose counterpart
/// would lie on the ego-vehicle, the vignette or a padded frame's padding is not in the shared view —
/// no detector could have found that counterpart.
pub struct WithinMask {
    pub mapping: Box<dyn ImageMapping>,
    /// The mask of both images (their size).
    pub mask: Arc<KeypointMask>,
}

impl WithinMask {
    /// `mapping` restricted to `mask` when there is one, as it is otherwise.
    pub fn restrict(
        mapping: Box<dyn ImageMapping>,
        mask: Option<&Arc<KeypointMask>>,
    ) -> Box<dyn ImageMapping> {
        match mask {
            None => mapping,
            Some(m) => Box::new(WithinMask { mapping, mask: m.clone() }),
        }
    }

    fn allows(&self, p: [f64; 2]) -> bool {
        self.mask.allows([p[0] as f32, p[1] as f32])
    }
}

impl ImageMapping for WithinMask {
    fn forward(&self, a: [f64; 2]) -> Option<[f64; 2]> {
        self.mapping.forward(a).filter(|&b| self.allows(a) && self.allows(b))
    }
    fn inverse(&self, b: [f64; 2]) -> Option<[f64; 2]> {
        self.mapping.inverse(b).filter(|&a| self.allows(a) && self.allows(b))
    }
    fn size_a(&self) -> [u32; 2] {
        self.mapping.size_a()
    }
    fn size_b(&self) -> [u32; 2] {
        self.mapping.size_b()
    }
}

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

#[cfg(test)]
mod mask_tests {
    use super::*;

    #[test]
    fn a_masked_mapping_leaves_the_masked_pixels_out_of_the_shared_view() {
        // a shift by 10 px to the right between 40×40 images whose right quarter is masked out
        let shift = warp_lut::Homography::new(
            [[1.0, 0.0, 10.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
            [40, 40],
            [40, 40],
        )
        .unwrap();
        let mask = image::GrayImage::from_fn(40, 40, |x, _| image::Luma([if x >= 30 { 0 } else { 255 }]));
        let m = WithinMask { mapping: Box::new(shift), mask: Arc::new(KeypointMask::new(mask)) };
        assert_eq!(m.forward([5.0, 5.0]), Some([15.0, 5.0]));
        assert_eq!(m.forward([25.0, 5.0]), None, "lands on the masked quarter of B");
        let back = m.inverse([15.0, 5.0]).unwrap();
        assert!((back[0] - 5.0).abs() < 1e-9 && (back[1] - 5.0).abs() < 1e-9, "{back:?}");
        assert_eq!(m.inverse([35.0, 5.0]), None, "starts on the masked quarter");
        let det = Detections {
            points: vec![[5.0, 5.0], [25.0, 5.0], [12.0, 9.0]],
            scores: vec![1.0, 0.9, 0.8],
            descriptors: None,
        };
        let shared: Vec<usize> = shared_in_a(&det, &m, 10).into_iter().map(|s| s.0).collect();
        assert_eq!(shared, [0, 2]);
    }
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
