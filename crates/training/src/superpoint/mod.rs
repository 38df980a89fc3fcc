//! The SuperPoint stage (issue G): training on image pairs `(I, I′ = F(I))` labelled by adaptation,
//! with `F` a fisheye warp of the training bank (FisheyeSuperPoint) or a random homography (the
//! SuperPoint baseline) — the same code for both through `warp_lut::ImageMapping`.
//!
//! - [`config`]: every hyperparameter ([`SuperPointConfig`]).
//! - [`images`]: training images + labels, bad images named before any training.
//! - [`pairs`]: pair construction (warped image, mapped labels, eroded mask, cell correspondences,
//!   photometric augmentation) and the `(seed, step)` schedule.
//! - [`batch`]: pairs → tensors, and the background data thread.
//! - [`validate`]: repeatability and M_c on held-out fisheye pairs.
//! - [`run`]: the loop (Adam with saved state, atomic checkpoints, exact resume, log, loss and
//!   validation curves); the detector-only variant (`SuperPointConfig::descriptor = false`).

pub mod batch;
pub mod config;
pub mod images;
pub mod pairs;
pub mod run;
pub mod validate;

pub use config::{LrMilestone, SuperPointConfig, ValidationConfig, WarpMode};
pub use run::{
    train_superpoint, train_superpoint as train, write_curves, StepRecord, SuperPointJob, SuperPointReport,
};
