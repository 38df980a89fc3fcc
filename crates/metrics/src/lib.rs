//! Evaluation metrics of `docs/conventions.md` §6 for any detector and any known mapping: repeatability, H_c
//! (homography estimation correctness), M_c (matching score) and RMSE.
//!
//! Inputs are plain [`keypoints::Detections`] (pixels of the image each was detected in) and a
//! ground truth [`warp_lut::ImageMapping`] from image A to image B. Every metric returns a per-pair
//! record (serialisable) and has an aggregation helper over pairs. Distances are pixels of image B;
//! "inside an image" is `docs/conventions.md` §1's `[−0.5, W−0.5) × [−0.5, H−0.5)`.
//!
//! ```
//! use keypoints::Detections;
//! use warp_lut::Identity;
//! let a = Detections { points: vec![[5.0, 5.0], [20.0, 8.0]], scores: vec![1.0, 0.5], descriptors: None };
//! let pair = metrics::repeatability(&a, &a.clone(), &Identity { size: [32, 24] }, 300, 3.0);
//! assert_eq!(pair.repeatability, Some(1.0));
//! ```

pub mod bootstrap;
pub mod epipolar;
mod homography_accuracy;
pub mod matching;
mod matching_score;
pub mod pose;
pub mod ransac;
pub mod region;
mod repeatability;
mod spatial;
#[cfg(test)]
mod test_mapping;
pub mod two_view;
pub mod verify;

pub use bootstrap::{clustered_difference, paired_difference, DifferenceInterval};
pub use homography_accuracy::{
    corners, homography_accuracy, homography_accuracy_rate, homography_matches, HomographyPair,
};
pub use matching_score::{
    inlier_rmse, matching_score, matching_score_matches, mean_matching_score, rmse, MatchingPair,
};
pub use ransac::{find_homography, HomographyEstimate, RansacParams};
pub use region::WithinMask;
pub use repeatability::{
    mean_repeatability, repeatability, repeatability_by_zone, repeated_points, RepeatabilityPair,
    RepeatedPoints,
};

/// Default correctness / repeatability distance ε, pixels (`docs/conventions.md` §6).
pub const DEFAULT_EPS: f64 = 3.0;

/// Arithmetic mean; `None` for an empty sequence.
pub fn mean(values: impl Iterator<Item = f64>) -> Option<f64> {
    let (s, n) = values.fold((0.0, 0usize), |(s, n), v| (s + v, n + 1));
    (n > 0).then(|| s / n as f64)
}
