//! Score-map baselines (`docs/conventions.md` §5): Harris, Shi–Tomasi and FAST on the 8-bit grey image, then the
//! shared box NMS and top-k ([`keypoints::select_from_score_map`], no border removal).

use crate::mat::{gray_to_mat, mat_to_f32};
use crate::shi_tomasi;
use anyhow::{Context, Result};
use image::GrayImage;
use keypoints::{select_from_score_map, Detections, Detector};
use opencv::core::{KeyPoint, Mat, Vector, BORDER_DEFAULT};
use opencv::features2d::{FastFeatureDetector, FastFeatureDetector_DetectorType};
use opencv::prelude::*;

/// Which dense recipe.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DenseKind {
    /// `cornerHarris(blockSize 4, ksize 3, k 0.04)` response map.
    Harris,
    /// Highest `goodFeaturesToTrack(600, q, 5)` quality level at which a pixel is returned.
    ShiTomasi,
    /// FAST (threshold 10, non-max suppression, 9/16) response at each detected pixel, 0 elsewhere.
    Fast,
}

/// A dense classical detector; scores are the recipe's map values.
#[derive(Clone, Copy, Debug)]
pub struct DenseDetector {
    pub kind: DenseKind,
}

impl DenseDetector {
    /// The score map (`height × width`, row-major) of `image`.
    pub fn score_map(&self, image: &GrayImage) -> Result<Vec<f32>> {
        let src = gray_to_mat(image)?;
        let (w, h) = (image.width() as usize, image.height() as usize);
        match self.kind {
            DenseKind::Harris => {
                let mut dst = Mat::default();
                opencv::imgproc::corner_harris(&src, &mut dst, 4, 3, 0.04, BORDER_DEFAULT)
                    .context("cornerHarris")?;
                mat_to_f32(&dst)
            }
            DenseKind::ShiTomasi => {
                let mut eig = Mat::default();
                opencv::imgproc::corner_min_eigen_val(&src, &mut eig, 3, 3, BORDER_DEFAULT)
                    .context("cornerMinEigenVal")?;
                Ok(shi_tomasi::score_map(&mat_to_f32(&eig)?, w, h))
            }
            DenseKind::Fast => {
                let mut det =
                    FastFeatureDetector::create(10, true, FastFeatureDetector_DetectorType::TYPE_9_16)
                        .context("creating FAST")?;
                let mut kps: Vector<KeyPoint> = Vector::new();
                det.detect(&src, &mut kps, &Mat::default()).context("FAST detect")?;
                let mut map = vec![0f32; w * h];
                for kp in kps.iter() {
                    // FAST keypoints sit on integer pixels.
                    let p = kp.pt();
                    let (x, y) = (p.x.round() as usize, p.y.round() as usize);
                    if x < w && y < h {
                        map[y * w + x] = kp.response();
                    }
                }
                Ok(map)
            }
        }
    }
}

impl Detector for DenseDetector {
    fn name(&self) -> &str {
        match self.kind {
            DenseKind::Harris => "harris",
            DenseKind::ShiTomasi => "shi-tomasi",
            DenseKind::Fast => "fast",
        }
    }
    fn has_descriptors(&self) -> bool {
        false
    }
    fn detect(&self, image: &GrayImage, nms: u32, k: usize) -> Result<Detections> {
        let map = self.score_map(image).with_context(|| format!("{} score map", self.name()))?;
        Ok(select_from_score_map(&map, image.width() as usize, image.height() as usize, nms, k, 0))
    }
    fn detect_inside(&self, image: &GrayImage, nms: u32, k: usize, border: u32) -> Result<Detections> {
        let map = self.score_map(image).with_context(|| format!("{} score map", self.name()))?;
        Ok(select_from_score_map(&map, image.width() as usize, image.height() as usize, nms, k, border))
    }
}
