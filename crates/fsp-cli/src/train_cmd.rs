//! `train`: the training pipeline — MagicPoint, then rounds of adaptation and SuperPoint training,
//! or one stage alone (the run directory is described in `pipeline::train_run`). Flags →
//! `pipeline::train_run::TrainRequest`.

use crate::adapt_cmd::{FolderOptions, Mode};
use crate::compute_args::ComputeArgs;
use crate::progress::Bars;
use crate::stdout::outln;
use anyhow::Result;
use clap::{Args, ValueEnum};
use pipeline::config::Preset;
use pipeline::train_run::{pipeline_config, ImageFolder, Stage, TrainRequest};
use std::path::PathBuf;

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum StageArg {
    /// MagicPoint on synthetic shapes.
    Magicpoint,
    /// Adaptation of the training images with `--weights` (labels into `OUT/labels`).
    Adapt,
    /// SuperPoint on `--labels` (made by `adapt` from the same images).
    Superpoint,
    /// The whole pipeline.
    All,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum PresetArg {
    /// R = 2, N = 100, 2000 warps (±30°, ±0.3), 256×256, 600 000 SuperPoint steps.
    Paper,
    /// Minutes on a CPU: tiny budgets, same pipeline.
    Demo,
    /// Both rounds of one mode in under 3 hours on a 2-core CPU with bf16 (the shipped models).
    Cpu,
}

/// Train MagicPoint, adapt, train the detector, adapt, train SuperPoint — see `docs/training.md`.
#[derive(Args, Clone)]
pub struct TrainArgs {
    /// Which part to run: the whole pipeline (`all`), or one stage alone.
    #[arg(long, value_enum, default_value = "all")]
    pub stage: StageArg,
    /// The schedule: `cpu` (default: both rounds of one mode in under 3 h on a 2-core CPU), `paper`
    /// (600 000 SuperPoint steps: days on a GPU) or `demo` (minutes).
    #[arg(long, value_enum, default_value = "cpu")]
    pub preset: PresetArg,
    /// JSON file overriding any field of the preset (e.g. `{"superpoint": {"steps": 1000}}`).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// What to train: FisheyeSuperPoint (`fisheye`: fisheye adaptation and pairs) or the SuperPoint
    /// baseline (`homographic`).
    #[arg(long, value_enum)]
    pub mode: Option<Mode>,
    /// Folder of training images (default: the train split of the fisheye set in the cache, built on
    /// first use; its validation split is then the held-out set).
    #[arg(long)]
    pub images: Option<PathBuf>,
    #[command(flatten)]
    pub folder: FolderOptions,
    /// Run directory.
    #[arg(long)]
    pub out: PathBuf,
    /// Continue the run in `--out` (same configuration and data).
    #[arg(long)]
    pub resume: bool,
    /// Device and precision of every stage (`--precision` overrides the configuration's).
    #[command(flatten)]
    pub compute: ComputeArgs,
    /// MagicPoint weights to start from instead of training MagicPoint (`--stage all`).
    #[arg(long)]
    pub magicpoint: Option<PathBuf>,
    /// Detector weights: the labeller for `--stage adapt`, the initialisation for `--stage superpoint`.
    #[arg(long)]
    pub weights: Option<PathBuf>,
    /// Label folder for `--stage superpoint`.
    #[arg(long)]
    pub labels: Option<PathBuf>,
    /// Leave unusable training images out (they are listed) instead of stopping.
    #[arg(long)]
    pub skip_bad: bool,
    /// No progress bars.
    #[arg(long)]
    pub quiet: bool,
}

impl StageArg {
    fn stage(self) -> Stage {
        match self {
            StageArg::Magicpoint => Stage::Magicpoint,
            StageArg::Adapt => Stage::Adapt,
            StageArg::Superpoint => Stage::Superpoint,
            StageArg::All => Stage::All,
        }
    }
}

impl PresetArg {
    pub fn preset(self) -> Preset {
        match self {
            PresetArg::Paper => Preset::Paper,
            PresetArg::Demo => Preset::Demo,
            PresetArg::Cpu => Preset::Cpu,
        }
    }
}

impl TrainArgs {
    fn request(self) -> Result<TrainRequest> {
        let config = pipeline_config(
            self.preset.preset(),
            self.config.as_deref(),
            self.mode.map(Mode::warp_mode),
            self.compute.device,
            self.compute.precision,
        )?;
        Ok(TrainRequest {
            stage: self.stage.stage(),
            config,
            folder: ImageFolder {
                images: self.images,
                demo_set: self.preset == PresetArg::Demo,
                bayer: self.folder.bayer,
                every: self.folder.every,
                camera: self.folder.camera,
                mask: self.folder.mask,
                framing: self.folder.crop.framing(),
            },
            out: self.out,
            resume: self.resume,
            device: self.compute.device,
            magicpoint: self.magicpoint,
            weights: self.weights,
            labels: self.labels,
            skip_bad: self.skip_bad,
            quiet: self.quiet,
            command: std::env::args().collect(),
        })
    }
}

pub fn train(args: TrainArgs) -> Result<()> {
    pipeline::train_run::train(&args.request()?, &Bars::default()).map(|_| ())
}

/// Redraw a training stage's figure from its run directory.
#[derive(Args)]
pub struct PlotRunArgs {
    /// A stage's run directory (the one holding `config.json` and `log.jsonl`, e.g.
    /// `OUT/round-2/superpoint`); works while the stage is still training.
    #[arg(long)]
    pub run: PathBuf,
    /// No summary lines; errors still go to standard error.
    #[arg(long)]
    pub quiet: bool,
}

/// Redraw `loss_curve.png` (with the validation scores beside it for pair-training stages).
pub fn plot_run(args: PlotRunArgs) -> Result<()> {
    let png = pipeline::train_run::replot(&args.run)?;
    if !args.quiet {
        outln!("wrote {}", png.display())?;
    }
    Ok(())
}
