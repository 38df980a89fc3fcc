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

pub use dense::{DenseDetector, DenseKind};
pub use sparse::{round_to_pixels, SparseDetector, SparseKind};

use anyhow::{bail, Result};
use keypoints::Detector;

/// Names accepted by [`baseline`].
pub const BASELINE_NAMES: [&str; 5] = ["fast", "harris", "shi-tomasi", "sift", "orb"];

/// The baseline called `name` (one of [`BASELINE_NAMES`]).
pub fn baseline(name: &str) -> Result<Box<dyn Detector>> {
    Ok(match name {
        "fast" => Box::new(DenseDetector { kind: DenseKind::Fast }),
        "harris" => Box::new(DenseDetector { kind: DenseKind::Harris }),
        "shi-tomasi" | "shi" => Box::new(DenseDetector { kind: DenseKind::ShiTomasi }),
        "sift" => Box::new(SparseDetector { kind: SparseKind::Sift }),
        "orb" => Box::new(SparseDetector { kind: SparseKind::Orb }),
        other => bail!("unknown baseline {other:?} (expected one of {})", BASELINE_NAMES.join(", ")),
    })
}
