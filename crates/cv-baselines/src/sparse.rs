//! Keypoint + descriptor baselines (`docs/conventions.md` §5, §8): SIFT (float descriptors, L2) and ORB (binary,
//! Hamming), `nfeatures 1500`, keypoints moved to the nearest pixel `floor(x + 0.5)` (clamped into
//! the image), one keypoint per pixel (the higher response keeps it and its descriptor), then the
//! shared box NMS and top-k ([`keypoints::select_points`]). With sub-pixel positions on, SIFT keeps
//! its own (OpenCV's sub-pixel extremum fit) within the pixel it was rounded to; ORB has none and
//! keeps the pixels.

use crate::mat::{descriptor_rows, gray_to_mat, MatRows};
use anyhow::{Context, Result};
use image::GrayImage;
use keypoints::{gather_detections, select_indices, Descriptors, Detections, Detector};
use opencv::core::{KeyPoint, Mat, Vector};
use opencv::features2d::{ORB_ScoreType, ORB, SIFT};
use opencv::prelude::*;
use std::collections::HashMap;

/// Which sparse recipe.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SparseKind {
    /// `SIFT_create(nfeatures 1500)`, other parameters OpenCV's defaults; 128-D float descriptors.
    Sift,
    /// `ORB_create(nfeatures 1500)`, other parameters OpenCV's defaults; 32-byte binary descriptors.
    Orb,
}

/// A sparse classical detector with its own descriptor; scores are OpenCV's keypoint responses.
#[derive(Clone, Copy, Debug)]
pub struct SparseDetector {
    pub kind: SparseKind,
    /// SIFT: report OpenCV's sub-pixel positions (within ±0.5 px of the pixel the point is
    /// assigned to) instead of the pixel. ORB: no effect.
    pub subpixel: bool,
}

/// Keypoints at the nearest pixel, one per pixel: input `(x, y, response)` in OpenCV's order;
/// returns the indices kept, with their pixel, in first-seen pixel order.
pub fn round_to_pixels(kps: &[(f32, f32, f32)], width: u32, height: u32) -> Vec<(usize, [f32; 2])> {
    let mut by_pixel: HashMap<(u32, u32), usize> = HashMap::new();
    let mut order: Vec<(u32, u32)> = Vec::new();
    for (i, &(x, y, r)) in kps.iter().enumerate() {
        let px = ((x + 0.5).floor().max(0.0) as u32).min(width - 1);
        let py = ((y + 0.5).floor().max(0.0) as u32).min(height - 1);
        match by_pixel.get_mut(&(px, py)) {
            Some(j) => {
                if r > kps[*j].2 {
                    *j = i;
                }
            }
            None => {
                by_pixel.insert((px, py), i);
                order.push((px, py));
            }
        }
    }
    order.into_iter().map(|p| (by_pixel[&p], [p.0 as f32, p.1 as f32])).collect()
}

impl SparseDetector {
    /// All keypoints (one per pixel, not NMS-filtered) with descriptors, at their pixels.
    pub fn keypoints(&self, image: &GrayImage) -> Result<Detections> {
        Ok(self.keypoints_and_positions(image)?.0)
    }

    /// [`SparseDetector::keypoints`] and, aligned with them, OpenCV's own position of each
    /// (clamped to within ±0.5 px of its pixel).
    pub fn keypoints_and_positions(&self, image: &GrayImage) -> Result<(Detections, Vec<[f32; 2]>)> {
        let src = gray_to_mat(image)?;
        let mut kps: Vector<KeyPoint> = Vector::new();
        let mut desc = Mat::default();
        let no_mask = Mat::default();
        match self.kind {
            SparseKind::Sift => {
                let mut s = SIFT::create(1500, 3, 0.04, 10.0, 1.6).context("creating SIFT")?;
                s.detect_and_compute(&src, &no_mask, &mut kps, &mut desc, false)
                    .context("SIFT detectAndCompute")?;
            }
            SparseKind::Orb => {
                let mut o = ORB::create(1500, 1.2, 8, 31, 0, 2, ORB_ScoreType::HARRIS_SCORE, 31, 20)
                    .context("creating ORB")?;
                o.detect_and_compute(&src, &no_mask, &mut kps, &mut desc, false)
                    .context("ORB detectAndCompute")?;
            }
        }
        let raw: Vec<(f32, f32, f32)> = kps.iter().map(|k| (k.pt().x, k.pt().y, k.response())).collect();
        let kept = round_to_pixels(&raw, image.width(), image.height());
        let idx: Vec<usize> = kept.iter().map(|k| k.0).collect();
        let m = keypoints::subpixel::MAX_OFFSET;
        let own = kept
            .iter()
            .map(|&(i, p)| [raw[i].0.clamp(p[0] - m, p[0] + m), raw[i].1.clamp(p[1] - m, p[1] + m)]);
        let own = own.collect();
        let binary = self.kind == SparseKind::Orb;
        let rows = descriptor_rows(&desc, if binary { 32 } else { 128 }, binary)?;
        let all = match rows {
            MatRows::F32(dim, data) => Descriptors::Float { dim, data },
            MatRows::U8(bytes, data) => Descriptors::Binary { bytes, data },
        };
        anyhow::ensure!(all.len() == raw.len(), "{} descriptors for {} keypoints", all.len(), raw.len());
        let det = Detections {
            points: kept.iter().map(|k| k.1).collect(),
            scores: idx.iter().map(|&i| raw[i].2).collect(),
            descriptors: Some(keypoints::gather_descriptors(&all, &idx)),
        };
        Ok((det, own))
    }
}

impl Detector for SparseDetector {
    fn name(&self) -> &str {
        match self.kind {
            SparseKind::Sift => "sift",
            SparseKind::Orb => "orb",
        }
    }
    fn has_descriptors(&self) -> bool {
        true
    }
    fn subpixel(&self) -> &str {
        match self.kind {
            SparseKind::Sift if self.subpixel => "SIFT's own (OpenCV's fit of the scale-space extremum)",
            _ => "none",
        }
    }
    fn detect(&self, image: &GrayImage, nms: u32, k: usize) -> Result<Detections> {
        self.detect_inside(image, nms, k, 0)
    }
    /// The selection (NMS, border, top k) is made at the pixels, as without sub-pixel positions;
    /// SIFT's own positions then replace the chosen pixels.
    fn detect_inside(&self, image: &GrayImage, nms: u32, k: usize, border: u32) -> Result<Detections> {
        let (all, own) =
            self.keypoints_and_positions(image).with_context(|| format!("{} keypoints", self.name()))?;
        let size = [image.width(), image.height()];
        let idx = select_indices(&all.points, &all.scores, nms, k, size, border);
        let mut det = gather_detections(&all, &idx);
        if self.subpixel && self.kind == SparseKind::Sift {
            det.points = idx.iter().map(|&i| own[i]).collect();
        }
        Ok(det)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rounding_and_collisions() {
        // (1.49, 2.5) → (1, 3); (0.6, 3.4) → (1, 3) with a higher response: it wins.
        // (-0.4, 9.7) → (0, 10) clamped to (0, 9) in a 10-row image.
        let kps = [(1.49, 2.5, 0.1), (5.0, 5.0, 0.3), (0.6, 3.4, 0.2), (-0.4, 9.7, 0.05), (1.0, 3.0, 0.2)];
        let out = round_to_pixels(&kps, 10, 10);
        assert_eq!(out, vec![(2, [1.0, 3.0]), (1, [5.0, 5.0]), (3, [0.0, 9.0])]);
    }
}
