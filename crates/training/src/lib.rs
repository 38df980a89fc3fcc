//! MagicPoint training on the synthetic-shapes dataset (issue F): Adam (lr 1e-3), the detector
//! loss of `superpoint-net`, shapes generated on the fly on a background thread, atomic
//! checkpoints with optimiser state, exact resume (every batch is a pure function of
//! `(seed, step)`), a JSON-lines log, a loss-curve figure, and a held-out precision–recall / AP
//! evaluation against the classical detectors.
//!
//! The same machinery (Adam, checkpoints, log, plot) drives the SuperPoint stage ([`superpoint`]:
//! pairs through fisheye warps or homographies, labels from adaptation) and [`pipeline`] holds the
//! configuration of the whole chain MagicPoint → (adaptation → SuperPoint) × R.

pub mod adam;
pub mod checkpoint;
pub mod config;
pub mod data;
pub mod eval;
pub mod log;
pub mod pipeline;
mod replot;
pub mod run;
mod skeleton;
pub mod superpoint;
pub mod tensor_file;

pub use config::{EvalConfig, Stage, TrainConfig};
pub use replot::replot;
pub use run::{Report, RunOptions};

/// The MagicPoint stage: detector training on synthetic shapes.
pub mod magicpoint {
    pub use crate::config::TrainConfig;
    pub use crate::run::{run_eval, train, Baselines, Report};
}
