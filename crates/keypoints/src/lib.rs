//! Detections and everything every detector shares: the [`Detections`] type (points, scores,
//! optional descriptors), box NMS and top-k (SPEC §5), the [`Detector`] trait, npz import/export.
//!
//! Points are `[x, y]` in pixels of the image the detector saw (SPEC §1: pixel centres at integers).

mod detections;

pub use detections::{Descriptors, Detections, Detector};
