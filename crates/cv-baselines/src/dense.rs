//! Score-map baselines (`docs/conventions.md` §5): Harris, Shi–Tomasi and FAST on the 8-bit grey image, then the
//! shared box NMS and top-k ([`keypoints::select_from_score_map`], no border removal). With
//! sub-pixel refinement on, Harris and Shi–Tomasi points are moved by OpenCV's `cornerSubPix` on the
//! image, at most ±0.5 px per axis; FAST has no refinement and keeps its pixels.

use crate::mat::{gray_to_mat, mat_to_f32};
use crate::shi_tomasi;
use anyhow::{Context, Result};
use image::GrayImage;
use keypoints::{select_from_score_map, Detections, Detector};
use opencv::core::{KeyPoint, Mat, Point2f, Size, TermCriteria, TermCriteria_Type, Vector, BORDER_DEFAULT};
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
    /// Refine the kept Harris and Shi–Tomasi points with [`corner_sub_pix`] (FAST: no effect).
    pub subpixel: bool,
}

/// Half side of `cornerSubPix`'s search window: a 7×7 window, the scale of the recipes' 4×4 Harris
/// block and 3×3 Sobel aperture.
pub const CORNER_SUB_PIX_HALF_WINDOW: i32 = 3;

/// The corners `points` (`[x, y]` pixels, `docs/conventions.md` §1 — OpenCV's convention too) moved
/// by OpenCV's `cornerSubPix` on `image` (window [`CORNER_SUB_PIX_HALF_WINDOW`], no dead zone, at
/// most 40 iterations or a move below 0.001 px), each move clamped to ±0.5 px per axis so that a
/// point stays in the pixel it was selected at (`keypoints::subpixel::MAX_OFFSET`).
pub fn corner_sub_pix(image: &GrayImage, points: &mut [[f32; 2]]) -> Result<()> {
    if points.is_empty() {
        return Ok(());
    }
    let src = gray_to_mat(image)?;
    let mut corners: Vector<Point2f> = points.iter().map(|p| Point2f::new(p[0], p[1])).collect();
    let w = CORNER_SUB_PIX_HALF_WINDOW;
    let criteria =
        TermCriteria::new(TermCriteria_Type::COUNT as i32 + TermCriteria_Type::EPS as i32, 40, 0.001)?;
    opencv::imgproc::corner_sub_pix(&src, &mut corners, Size::new(w, w), Size::new(-1, -1), criteria)
        .context("cornerSubPix")?;
    let m = keypoints::subpixel::MAX_OFFSET;
    for (p, c) in points.iter_mut().zip(corners.iter()) {
        let step = |to: f32, from: f32| if to.is_finite() { (to - from).clamp(-m, m) } else { 0.0 };
        *p = [p[0] + step(c.x, p[0]), p[1] + step(c.y, p[1])];
    }
    Ok(())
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
    fn subpixel(&self) -> &str {
        match self.kind {
            DenseKind::Harris | DenseKind::ShiTomasi if self.subpixel => {
                "OpenCV cornerSubPix (7×7 window), move clamped to ±0.5 px"
            }
            _ => "none",
        }
    }
    fn detect(&self, image: &GrayImage, nms: u32, k: usize) -> Result<Detections> {
        self.detect_inside(image, nms, k, 0)
    }
    fn detect_inside(&self, image: &GrayImage, nms: u32, k: usize, border: u32) -> Result<Detections> {
        let map = self.score_map(image).with_context(|| format!("{} score map", self.name()))?;
        let mut det =
            select_from_score_map(&map, image.width() as usize, image.height() as usize, nms, k, border);
        if self.subpixel && self.kind != DenseKind::Fast {
            corner_sub_pix(image, &mut det.points)
                .with_context(|| format!("{} sub-pixel refinement", self.name()))?;
        }
        Ok(det)
    }
}
