use anyhow::Result;
use image::GrayImage;

/// Descriptors of a set of keypoints, row `i` belonging to point `i`.
#[derive(Clone, Debug, PartialEq)]
pub enum Descriptors {
    /// Float descriptors (`n × dim`, row-major), compared with L2 distance.
    Float { dim: usize, data: Vec<f32> },
    /// Binary descriptors (`n × bytes`, row-major, packed bits), compared with Hamming distance.
    Binary { bytes: usize, data: Vec<u8> },
}

impl Descriptors {
    /// Number of rows.
    pub fn len(&self) -> usize {
        match self {
            Descriptors::Float { dim, data } => data.len().checked_div(*dim).unwrap_or(0),
            Descriptors::Binary { bytes, data } => data.len().checked_div(*bytes).unwrap_or(0),
        }
    }
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// Keypoints of one image: `points[i] = [x, y]` (pixels), `scores[i]` (higher is better), and
/// optionally one descriptor row per point.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Detections {
    pub points: Vec<[f32; 2]>,
    pub scores: Vec<f32>,
    pub descriptors: Option<Descriptors>,
}

impl Detections {
    pub fn len(&self) -> usize {
        self.points.len()
    }
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }
}

/// A keypoint detector (and maybe descriptor). SuperPoint, the OpenCV baselines and imported
/// features all implement it, so benchmarks treat every method alike.
pub trait Detector: Send + Sync {
    /// Short name used in reports (e.g. `harris`, `fisheye-superpoint`).
    fn name(&self) -> &str;
    /// Whether [`Detections::descriptors`] is filled.
    fn has_descriptors(&self) -> bool;
    /// The sub-pixel refinement this detector applies to its points, in words, for reports;
    /// `"none"` when its points stay on integer pixels (`docs/conventions.md` §5).
    fn subpixel(&self) -> &str {
        "none"
    }
    /// Detect on an 8-bit grey image: box NMS of side `nms` px (`docs/conventions.md` §5), then at most `k` points,
    /// best first.
    fn detect(&self, image: &GrayImage, nms: u32, k: usize) -> Result<Detections>;
    /// [`Detector::detect`] under a benchmark's border rule: only points at least `border` px inside
    /// the image (`border ≤ x < W − border`, likewise y) are kept, chosen before the top `k` (points
    /// dropped at the border still suppress their neighbours in NMS). Detectors with a border rule
    /// of their own replace it by this one.
    fn detect_inside(&self, image: &GrayImage, nms: u32, k: usize, border: u32) -> Result<Detections> {
        let all = self.detect(image, nms, usize::MAX)?;
        Ok(crate::nms::keep_inside_border(&all, [image.width(), image.height()], border, k))
    }
}
