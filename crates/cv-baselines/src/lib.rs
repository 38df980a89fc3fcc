//! Classical keypoint baselines through OpenCV, with the recipes of the SuperPoint reference code
//! (`docs/conventions.md` §5): FAST, Harris and Shi–Tomasi produce score maps; SIFT and ORB produce keypoints with
//! their own descriptors. All implement [`keypoints::Detector`] and end in the shared box NMS and
//! top-k, on 8-bit grey images; points are pixels (`docs/conventions.md` §1).
//!
//! ```
//! use keypoints::Detector;
//! # fn main() -> anyhow::Result<()> {
//! let img = image::GrayImage::from_fn(64, 48, |x, y| image::Luma([if (x / 8 + y / 8) % 2 == 0 { 40 } else { 200 }]));
//! let harris = cv_baselines::baseline("harris")?;
//! let det = harris.detect(&img, 4, 50)?;
//! assert!(!det.points.is_empty() && det.len() <= 50);
//! # Ok(()) }
//! ```

mod dense;
mod mat;
pub mod shi_tomasi;
mod sparse;

pub use dense::{corner_sub_pix, DenseDetector, DenseKind, CORNER_SUB_PIX_HALF_WINDOW};
pub use sparse::{round_to_pixels, SparseDetector, SparseKind};

use anyhow::{bail, Result};
use keypoints::Detector;

/// Names accepted by [`baseline`].
pub const BASELINE_NAMES: [&str; 5] = ["fast", "harris", "shi-tomasi", "sift", "orb"];

/// The baseline called `name` (one of [`BASELINE_NAMES`]), its points on integer pixels.
pub fn baseline(name: &str) -> Result<Box<dyn Detector>> {
    baseline_with(name, false)
}

/// The baseline called `name`; `subpixel` refines its points where OpenCV has a refinement
/// (Harris and Shi–Tomasi: `cornerSubPix`; SIFT: its own positions; FAST and ORB: none), each at
/// most ±0.5 px from its pixel (`docs/conventions.md` §5).
pub fn baseline_with(name: &str, subpixel: bool) -> Result<Box<dyn Detector>> {
    Ok(match name {
        "fast" => Box::new(DenseDetector { kind: DenseKind::Fast, subpixel }),
        "harris" => Box::new(DenseDetector { kind: DenseKind::Harris, subpixel }),
        "shi-tomasi" | "shi" => Box::new(DenseDetector { kind: DenseKind::ShiTomasi, subpixel }),
        "sift" => Box::new(SparseDetector { kind: SparseKind::Sift, subpixel }),
        "orb" => Box::new(SparseDetector { kind: SparseKind::Orb, subpixel }),
        other => bail!("unknown baseline {other:?} (expected one of {})", BASELINE_NAMES.join(", ")),
    })
}
