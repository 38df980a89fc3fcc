//! The stages of the project composed into runs, as library functions taking typed configurations
//! (the `fsp` CLI only builds these from its flags):
//!
//! - [`adapt`]: the adaptation driver — one label file per image, finished images skipped, shards,
//!   the training bank's LUT file built once into the cache.
//! - [`config`]: the training pipeline's configuration (`config.json` of a run), the presets.
//! - [`train_run`]: a run of the training pipeline MagicPoint → (adaptation → SuperPoint) × R, or one stage.
//! - [`detect`]: detection on image files — files and folders, batched forward passes, one JSON
//!   and npz (and a figure) per image, keypoints in input-image pixels.
//! - [`matching`]: matching two images or the consecutive frames of a sequence — descriptor
//!   matches, RANSAC verification, one JSON, npz and figure per pair, `sequence.csv`.
//! - [`in_memory`]: detection and matching on decoded images, the results returned instead of
//!   written (what the Python package calls).
//! - [`demo`]: the demo sequence — both training modes on the sample data, then both benchmarks
//!   with the shipped models beside them.
//! - [`shipped`]: where the networks the project ships are (`data/`; re-exported from `benchmarks`).
//! - [`data`]: the data-preparation jobs — a synthetic-shapes dataset, the sample sets, the fisheye
//!   set or its sealed test split.
//! - [`warp`]: a LUT folder of random fisheye warps, one warp applied to an image, Figure 3 for it.
//! - [`mask`]: the keypoint mask of a frame's image circle, written as a PNG.
//! - [`export`]: a weights file as an ONNX graph (`onnx_export`), written atomically.
//!
//! This is the one crate that knows both `adaptation` and `training`; neither of them knows the
//! other.
//!
//! ```no_run
//! use pipeline::train_run::{pipeline_config, train, ImageFolder, Stage, TrainRequest};
//! use pipeline::config::Preset;
//! # fn main() -> anyhow::Result<()> {
//! let config = pipeline_config(Preset::Demo, None, None, Default::default(), None)?;
//! let request = TrainRequest {
//!     stage: Stage::All,
//!     config,
//!     folder: ImageFolder { every: 1, ..Default::default() }, // the embedded sample images
//!     out: "run".into(),
//!     resume: false,
//!     device: Default::default(),
//!     magicpoint: Some("data/magicpoint/magicpoint.safetensors".into()),
//!     weights: None,
//!     labels: None,
//!     skip_bad: false,
//!     quiet: true,
//!     command: vec![],
//! };
//! let outcome = train(&request, &benchmarks::Quiet)?;
//! println!("{:?}", outcome.weights);
//! # Ok(()) }
//! ```
//!
//! A runnable example is `examples/adapt_folder.rs`.

pub mod adapt;
pub mod config;
pub mod data;
pub mod demo;
pub mod detect;
pub mod export;
pub mod in_memory;
pub mod mask;
pub mod matching;
/// Where the networks the project ships are: `benchmarks::shipped`, the one resolver that
/// `detect`, `match` and both benchmarks' `--methods` share.
pub use benchmarks::shipped;
pub mod train_run;
pub mod warp;

/// Where and in which precision a job's network runs, and the layout of its weights file (the
/// network crate's choices, re-exported with the jobs that take them).
pub use superpoint_net::{ComputeChoice, DeviceChoice, LayoutChoice, MemoryBudget, PrecisionChoice};

/// Where a job's keypoint mask comes from (`--mask FILE` or `--mask auto`), how its frames are read
/// (plain or raw Bayer) and how they become squares (centre crop or padding): the data and camera
/// crates' types, re-exported with the jobs that take them.
pub use datasets::{mask_source::MaskSource, robotcar::ImageKind};
pub use fisheye_camera::SquareFraming;
