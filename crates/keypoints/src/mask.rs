//! Where keypoints may lie in a camera's frame: a grey mask whose zero pixels (the ego-vehicle, a
//! vignette, the black frame outside a fisheye's image circle) never yield a keypoint.

use crate::nms::gather_detections;
use crate::Detections;
use image::GrayImage;

/// A keypoint mask: a point is allowed when the mask pixel it falls in (`round(x)`, `round(y)`,
/// pixel centres at integers) lies inside the mask and is not 0.
#[derive(Clone, Debug, PartialEq)]
pub struct KeypointMask {
    image: GrayImage,
}

impl KeypointMask {
    pub fn new(image: GrayImage) -> Self {
        KeypointMask { image }
    }

    /// `[width, height]` of the frame the mask is for.
    pub fn size(&self) -> [u32; 2] {
        [self.image.width(), self.image.height()]
    }

    /// The mask image itself (0 = no keypoints).
    pub fn image(&self) -> &GrayImage {
        &self.image
    }

    /// Whether a keypoint at `p = [x, y]` (pixels of the mask's frame) is allowed.
    pub fn allows(&self, p: [f32; 2]) -> bool {
        let (x, y) = (p[0].round(), p[1].round());
        x >= 0.0
            && y >= 0.0
            && (x as u32) < self.image.width()
            && (y as u32) < self.image.height()
            && self.image.get_pixel(x as u32, y as u32)[0] != 0
    }

    /// The first `k` points of `det` (best first) that the mask allows, in their order,
    /// descriptors kept aligned.
    pub fn keep(&self, det: &Detections, k: usize) -> Detections {
        let kept: Vec<usize> = (0..det.len()).filter(|&i| self.allows(det.points[i])).take(k).collect();
        gather_detections(det, &kept)
    }

    /// Every point of `detect(n)` (a detector keeping its best `n`, here all of them) that `mask`
    /// allows, best first. The protocol's order (`docs/protocol.md`): a benchmark filters each
    /// image's detections to the mask and the view both images share *before* it keeps the top k,
    /// so this returns candidates, never a top k; without a mask, all of `detect`'s points.
    pub fn allowed<E>(
        mask: Option<&Self>,
        detect: impl FnOnce(usize) -> Result<Detections, E>,
    ) -> Result<Detections, E> {
        let all = detect(usize::MAX)?;
        Ok(match mask {
            None => all,
            Some(m) => m.keep(&all, usize::MAX),
        })
    }

    /// The points of `points` the mask allows, in their order.
    pub fn keep_points(&self, points: &[[f32; 2]]) -> Vec<[f32; 2]> {
        points.iter().copied().filter(|&p| self.allows(p)).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Descriptors;
    use image::Luma;

    #[test]
    fn masked_out_pixels_and_the_outside_never_keep_a_point() {
        // the right half (x ≥ 5) is masked out
        let mask = KeypointMask::new(GrayImage::from_fn(10, 6, |x, _| Luma([if x < 5 { 255 } else { 0 }])));
        assert!(mask.allows([0.0, 0.0]) && mask.allows([4.4, 5.4]));
        assert!(!mask.allows([4.6, 1.0]), "rounds to column 5");
        assert!(!mask.allows([-0.6, 1.0]) && !mask.allows([1.0, 5.6]), "outside the frame");
        let det = Detections {
            points: vec![[1.0, 1.0], [7.0, 1.0], [2.0, 3.0], [3.0, 4.0]],
            scores: vec![0.9, 0.8, 0.7, 0.6],
            descriptors: Some(Descriptors::Float { dim: 1, data: vec![10.0, 20.0, 30.0, 40.0] }),
        };
        let kept = mask.keep(&det, 2);
        assert_eq!(kept.points, vec![[1.0, 1.0], [2.0, 3.0]], "the best two allowed, in order");
        assert_eq!(kept.scores, vec![0.9, 0.7]);
        assert_eq!(kept.descriptors, Some(Descriptors::Float { dim: 1, data: vec![10.0, 30.0] }));
        assert_eq!(mask.keep_points(&det.points).len(), 3);
    }
}
