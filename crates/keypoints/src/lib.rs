//! Detections and everything every detector shares: the [`Detections`] type (points, scores,
//! optional descriptors), box NMS and top-k (`docs/conventions.md` §5), the [`Detector`] trait, npz import/export.
//!
//! Points are `[x, y]` in pixels of the image the detector saw (`docs/conventions.md` §1: pixel centres at integers).
//!
//! ```
//! use keypoints::{select_points, Detections};
//! let det = Detections {
//!     points: vec![[10.0, 10.0], [11.0, 10.0], [30.0, 5.0]],
//!     scores: vec![0.9, 0.8, 0.5],
//!     descriptors: None,
//! };
//! // Box NMS of side 4 px removes the weaker of the two neighbours, then the best 300 remain.
//! let kept = select_points(det, 4, 300);
//! assert_eq!(kept.points, vec![[10.0, 10.0], [30.0, 5.0]]);
//! ```

pub mod contrast;
mod detections;
pub mod draw;
pub mod feature_file;
pub mod mask;
mod nms;
pub mod npz;
pub mod subpixel;

pub use detections::{Descriptors, Detections, Detector};
pub use feature_file::feature_path;
pub use mask::KeypointMask;
pub use nms::{
    box_nms, dense_candidates, gather_descriptors, gather_detections, keep_inside_border, maxpool_nms,
    select_from_score_map, select_indices, select_points, NMS_IOU,
};
pub use subpixel::refine_on_score_map;
