//! The training stages, one at a time, through one loop ([`steps`]: batches from a source,
//! `superpoint_net::Trainer` — the losses and the restorable Adam — atomic checkpoints with the
//! optimiser state, progress through the `progress` trait):
//!
//! - MagicPoint on the synthetic-shapes dataset ([`magicpoint`]): Adam (lr 1e-3), the detector
//!   loss, shapes generated on the fly on a background thread, a held-out precision–recall / AP
//!   evaluation against the classical detectors.
//! - The SuperPoint stage ([`superpoint`]): pairs through fisheye warps or homographies, labels from
//!   adaptation; the full SuperPoint or the detector alone.
//!
//! Both resume exactly (every batch is a pure function of `(seed, step)`), keep a JSON-lines log
//! and draw a loss-curve figure. The configuration of the whole chain MagicPoint → (adaptation →
//! SuperPoint) × R is the `pipeline` crate's, which runs it.

pub mod checkpoint;
pub mod config;
pub mod data;
pub mod eval;
pub mod log;
mod replot;
pub mod run;
mod skeleton;
pub mod steps;
pub mod superpoint;

pub use config::{EvalConfig, TrainConfig, TrainStage};
pub use replot::replot;
pub use run::{Report, RunOptions};

/// The MagicPoint stage: detector training on synthetic shapes.
pub mod magicpoint {
    pub use crate::config::TrainConfig;
    pub use crate::run::{run_eval, train, Baselines, Report};
}
