//! `adapt`: fisheye or homographic adaptation of a folder of images with a detector's weights —
//! flags → `pipeline::adapt::AdaptJob`.

use crate::compute_args::ComputeArgs;
use crate::progress::Bars;
use anyhow::Result;
use clap::{Args, ValueEnum};
use pipeline::adapt::{adapt_images, every_nth_image, AdaptJob, Shard};
use pipeline::config::{AdaptStageConfig, AdaptationConfig, WarpMode};
use pipeline::{ImageKind, MaskSource, SquareFraming};
use std::path::PathBuf;

/// How to read a folder of training images (shared by `adapt` and `train`).
#[derive(Args, Clone, Debug, Default)]
pub struct FolderOptions {
    /// The images are raw Bayer RGGB mosaics (RobotCar): demosaic first.
    #[arg(long)]
    pub bayer: bool,
    /// Use every N-th image of the sorted folder (RobotCar training: 10); `train` holds the others
    /// out for validation.
    #[arg(long, default_value_t = 1, value_parser = crate::number::count)]
    pub every: usize,
    /// Camera file of the full-size images (any supported calibration format, docs/formats.md §1); needed for fisheye mode.
    #[arg(long)]
    pub camera: Option<PathBuf>,
    /// Keypoint mask of the full-size images (same size; 0 = no keypoints: ego-vehicle, vignette,
    /// the black frame around the image circle): labels are kept only where it allows them.
    /// `auto`: the lit image circle of the first image (within --camera's valid pixels when given),
    /// eroded by 4 px (see make-mask).
    #[arg(long)]
    pub mask: Option<MaskSource>,
    /// How frames become the square images the networks see: `square` centre-crops (the paper: the
    /// ends of the longer side are lost), `none` keeps the whole frame, padded to a square with
    /// black where no keypoint is ever kept.
    #[arg(long, value_enum, default_value_t = Crop::Square)]
    pub crop: Crop,
}

/// `--crop`: how a frame becomes a square.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, ValueEnum)]
pub enum Crop {
    /// The centred square (offset ⌊(W − H)/2⌋ along the longer side).
    #[default]
    Square,
    /// No crop: the whole frame in a padded square.
    None,
}

impl Crop {
    pub fn framing(self) -> SquareFraming {
        match self {
            Crop::Square => SquareFraming::Crop,
            Crop::None => SquareFraming::Pad,
        }
    }
}

impl FolderOptions {
    pub fn kind(&self) -> ImageKind {
        if self.bayer {
            ImageKind::BayerRggb
        } else {
            ImageKind::Plain
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Mode {
    /// Random Euclidean camera motions through the fisheye model (the training bank's LUTs).
    Fisheye,
    /// Random homographies (the SuperPoint baseline).
    Homographic,
}

/// Pseudo ground truth by adaptation. Label files are `OUT/<image stem>.npz` with `keypoints` (N×2,
/// x,y in pixels of the SIZE×SIZE centre-cropped, resized image) and `scores` (N). Finished images are
/// skipped on a rerun; every file is written atomically, so a killed run loses at most the image in
/// progress. `--shard i/n` processes the images whose index is i mod n, so n machines can share a
/// folder: a Slurm job array (`--array=0-(n-1)`) passes `--shard $SLURM_ARRAY_TASK_ID/n`, a Kubernetes
/// indexed Job (completions n) passes `--shard $JOB_COMPLETION_INDEX/n`.
#[derive(Args)]
pub struct AdaptArgs {
    /// Detector weights (safetensors; MagicPoint or SuperPoint, either layout).
    #[arg(long)]
    pub weights: PathBuf,
    /// Folder of training images (png/jpg; RobotCar raw Bayer PNGs with --bayer).
    #[arg(long)]
    pub images: PathBuf,
    #[command(flatten)]
    pub folder: FolderOptions,
    /// Label folder.
    #[arg(long)]
    pub out: PathBuf,
    /// The adaptation: random camera motions through the fisheye model, or random homographies.
    #[arg(long, value_enum, default_value = "fisheye")]
    pub mode: Mode,
    /// Mappings per image, the identity included.
    #[arg(long, default_value_t = 100, value_parser = crate::number::count)]
    pub num: usize,
    /// Side of the square the images are centre-cropped and resized to (a multiple of 8).
    #[arg(long, default_value_t = 256, value_parser = crate::size::parse_square)]
    pub size: u32,
    /// Fisheye mode: the training warp bank (JSON). Default: 2000 warps drawn from --seed.
    #[arg(long)]
    pub bank: Option<PathBuf>,
    /// Fisheye mode: folder of LUT files from make-luts (default: built once into the cache).
    #[arg(long)]
    pub luts: Option<PathBuf>,
    /// `i/n`: process only images with index ≡ i (mod n).
    #[arg(long, default_value = "0/1")]
    pub shard: String,
    /// Images per forward pass.
    #[arg(long, default_value_t = 10, value_parser = crate::number::count)]
    pub batch: usize,
    /// Aggregated probability threshold of a label keypoint.
    #[arg(long, default_value_t = 0.015, value_parser = crate::number::threshold_f32)]
    pub threshold: f32,
    /// Box-NMS side (px) of the labels.
    #[arg(long, default_value_t = 4, value_parser = crate::number::nms_side)]
    pub nms: u32,
    /// Seed of the homographies and of the bank subsets chosen per image.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Device and precision of the detector.
    #[command(flatten)]
    pub compute: ComputeArgs,
    /// No progress bar or notes; errors only.
    #[arg(long)]
    pub quiet: bool,
}

impl Mode {
    pub fn warp_mode(self) -> WarpMode {
        match self {
            Mode::Fisheye => WarpMode::Fisheye,
            Mode::Homographic => WarpMode::Homographic,
        }
    }
}

pub fn run_adapt(args: AdaptArgs) -> Result<()> {
    let job = AdaptJob {
        weights: args.weights,
        images: every_nth_image(&args.images, args.folder.every)?,
        kind: args.folder.kind(),
        camera: args.folder.camera,
        mask: args.folder.mask,
        framing: args.folder.crop.framing(),
        out: args.out,
        mode: args.mode.warp_mode(),
        size: args.size,
        bank: args.bank,
        luts: args.luts,
        shard: Shard::parse(&args.shard)?,
        params: AdaptStageConfig {
            params: AdaptationConfig {
                num: args.num,
                batch: args.batch,
                threshold: args.threshold,
                nms: args.nms,
                seed: args.seed,
                ..Default::default()
            },
            precision: args.compute.precision.unwrap_or_default(),
        },
        device: args.compute.device,
    };
    adapt_images(&job, &Bars::new(args.quiet)).map(|_| ())
}
