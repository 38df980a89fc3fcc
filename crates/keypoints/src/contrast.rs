//! A keypoint needs image contrast: a point whose neighbourhood is flat — a black frame, the black
//! surround of a fisheye's image circle, a saturated sky — marks nothing a second view could find
//! again, whatever score a detector gives it. A network's probabilities are never exactly 0, so on
//! an all-black frame a low detection threshold keeps points on a regular grid; classical detectors
//! give a zero response there and keep none.
//!
//! The rule: the grey levels of the 9×9 window around a point's pixel (`round(x)`, `round(y)`,
//! clipped to the image) must span at least [`MIN_CONTRAST`] levels of 255. Two levels, not more:
//! in the darkest HPatches-style illumination images the networks' points sit on corners only 2–4
//! levels deep and repeat, while a window within one level is flat but for quantisation.

use crate::nms::gather_detections;
use crate::Detections;
use image::GrayImage;

/// Grey levels (of 255) a keypoint's window must span.
pub const MIN_CONTRAST: u8 = 2;

/// Half the side of the window, pixels: the window is `(2·r + 1)²`.
pub const CONTRAST_RADIUS: i64 = 4;

/// Whether the window around `p = [x, y]` (pixels of `img`) spans at least `min` grey levels
/// ([`MIN_CONTRAST`] for a keypoint). A point outside the image has no window and no contrast.
pub fn has_contrast(img: &GrayImage, p: [f32; 2], min: u8) -> bool {
    let (w, h) = (img.width() as i64, img.height() as i64);
    let (cx, cy) = ((p[0] + 0.5).floor() as i64, (p[1] + 0.5).floor() as i64);
    if !(0..w).contains(&cx) || !(0..h).contains(&cy) {
        return false;
    }
    let (mut lo, mut hi) = (u8::MAX, u8::MIN);
    for y in (cy - CONTRAST_RADIUS).max(0)..=(cy + CONTRAST_RADIUS).min(h - 1) {
        for x in (cx - CONTRAST_RADIUS).max(0)..=(cx + CONTRAST_RADIUS).min(w - 1) {
            let v = img.get_pixel(x as u32, y as u32)[0];
            (lo, hi) = (lo.min(v), hi.max(v));
        }
    }
    hi - lo >= min
}

/// The first `k` points of `det` (best first) with [`MIN_CONTRAST`] in `img`, in their order,
/// descriptors kept aligned.
pub fn keep_with_contrast(det: &Detections, img: &GrayImage, k: usize) -> Detections {
    let kept: Vec<usize> =
        (0..det.len()).filter(|&i| has_contrast(img, det.points[i], MIN_CONTRAST)).take(k).collect();
    gather_detections(det, &kept)
}

#[cfg(test)]
mod tests {
    use super::*;
    use image::Luma;

    #[test]
    fn a_flat_window_has_no_contrast_and_an_edge_within_four_pixels_has() {
        // left half 10, right half 12 (exactly MIN_CONTRAST apart) from column 20 on
        let img = GrayImage::from_fn(40, 30, |x, _| Luma([if x < 20 { 10 } else { 12 }]));
        assert!(
            has_contrast(&img, [20.0, 15.0], MIN_CONTRAST) && has_contrast(&img, [16.0, 15.0], MIN_CONTRAST)
        );
        assert!(!has_contrast(&img, [15.0, 15.0], MIN_CONTRAST), "the edge is 5 px away");
        assert!(!has_contrast(&img, [25.0, 15.0], MIN_CONTRAST), "the edge is 5 px away on the other side");
        assert!(has_contrast(&img, [23.4, 15.0], MIN_CONTRAST), "rounds to 23: the window reaches column 19");
        assert!(
            !has_contrast(&img, [23.6, 15.0], MIN_CONTRAST),
            "rounds to 24: the window starts at column 20"
        );
        let faint = GrayImage::from_fn(40, 30, |x, _| Luma([if x < 20 { 10 } else { 11 }]));
        assert!(!has_contrast(&faint, [20.0, 15.0], MIN_CONTRAST), "1 level is below the minimum");
        // outside the image: no window
        assert!(
            !has_contrast(&img, [-1.0, 3.0], MIN_CONTRAST) && !has_contrast(&img, [40.0, 3.0], MIN_CONTRAST)
        );
        // a window clipped by the image border is measured on what is inside
        let rim = GrayImage::from_fn(40, 30, |x, _| Luma([if x == 0 { 0 } else { 50 }]));
        assert!(
            has_contrast(&rim, [4.0, 0.0], MIN_CONTRAST) && !has_contrast(&rim, [5.0, 0.0], MIN_CONTRAST)
        );
    }

    #[test]
    fn black_frames_keep_nothing_and_the_top_k_is_taken_among_points_with_contrast() {
        let black = GrayImage::new(64, 48);
        let grid = Detections {
            points: (0..48).map(|i| [(i % 8) as f32 * 8.0, (i / 8) as f32 * 8.0]).collect(),
            scores: vec![0.01; 48],
            descriptors: None,
        };
        assert!(keep_with_contrast(&grid, &black, usize::MAX).is_empty());
        // a bright square at (40..48, 24..32): only points within 4 px of its edge have contrast
        let img = GrayImage::from_fn(64, 48, |x, y| {
            Luma([if (40..48).contains(&x) && (24..32).contains(&y) { 200 } else { 0 }])
        });
        let det = Detections {
            points: vec![[5.0, 5.0], [40.0, 24.0], [10.0, 40.0], [47.0, 31.0], [36.0, 28.0]],
            scores: vec![0.9, 0.8, 0.7, 0.6, 0.5],
            descriptors: Some(crate::Descriptors::Float { dim: 1, data: vec![0.0, 1.0, 2.0, 3.0, 4.0] }),
        };
        let kept = keep_with_contrast(&det, &img, 2);
        assert_eq!(kept.points, vec![[40.0, 24.0], [47.0, 31.0]]);
        assert_eq!(kept.descriptors, Some(crate::Descriptors::Float { dim: 1, data: vec![1.0, 3.0] }));
        assert_eq!(keep_with_contrast(&det, &img, usize::MAX).len(), 3);
    }
}
