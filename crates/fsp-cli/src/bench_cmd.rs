//! `bench-hpatches`, `eval-robotcar` and `eval-pose`: flags → the `benchmarks` library's protocol,
//! methods and data; the report is written and printed here.

use crate::adapt_cmd::Crop;
use crate::compute_args::ComputeArgs;
use crate::progress::Bars;
use crate::size::parse_wxh_16;
use anyhow::Result;
use benchmarks::run::{HpatchesRun, RobotcarRun, RunCommon, RunOutcome};
use benchmarks::{MaskSource, ResizeMode, METHODS_HELP};
use clap::Args;
use std::path::PathBuf;

/// Options shared by both benchmarks.
#[derive(Args, Clone)]
pub struct CommonArgs {
    #[arg(long, value_delimiter = ',', default_value = benchmarks::DEFAULT_METHODS, help = METHODS_HELP)]
    pub methods: Vec<String>,
    /// Correct distance ε in pixels (repeatability and H_c: d ≤ ε; M_c: d < ε).
    #[arg(long, default_value_t = benchmarks::DEFAULT_EPS, value_parser = crate::number::positive_f64)]
    pub eps: f64,
    /// Drop points within this many pixels of the image edge, for every method alike, before the top
    /// k (the SuperPoint evaluation removes a 4 px frame; 0 keeps every point).
    #[arg(long, default_value_t = benchmarks::DEFAULT_BORDER)]
    pub border: u32,
    /// Report directory: report.json, report.md, pairs.csv and figures (written at the end, atomically).
    #[arg(long)]
    pub out: PathBuf,
    /// Device and precision of the network methods.
    #[command(flatten)]
    pub compute: ComputeArgs,
    /// Sub-pixel keypoints: `true` refines every method's points where it has a refinement (the
    /// networks on their probability map, Harris and Shi–Tomasi by cornerSubPix, SIFT at its own
    /// positions; FAST and ORB have none), each within ±0.5 px of its pixel; `false` keeps every
    /// point on an integer pixel. Recorded in the report.
    #[arg(
        long,
        default_value_t = benchmarks::DEFAULT_SUBPIXEL,
        action = clap::ArgAction::Set,
        value_name = "true|false"
    )]
    pub subpixel: bool,
    /// Worker threads for the evaluation (default: all cores).
    #[arg(long, value_parser = crate::number::count)]
    pub jobs: Option<usize>,
    /// Seed of every random choice (sample data, test warps, gammas).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Number of pairs per method and subset drawn as match figures (0: no figures at all, for
    /// eval-robotcar not even the Figure 3 warp figure: nothing drawn from the data).
    #[arg(long, default_value_t = 2)]
    pub figures: usize,
    /// Compare two of the methods pair by pair: `A:B` adds A − B of every metric with its 95 %
    /// paired bootstrap interval to the report (repeatable).
    #[arg(long, value_parser = parse_comparison)]
    pub compare: Vec<(String, String)>,
    /// A seed study: `A1:B1,A2:B2,…`, the networks of two recipes trained with different seeds
    /// (one A:B per seed, at least two): each seed's A − B with its interval, their mean and spread
    /// over the seeds, and whether the difference holds for every seed (repeatable).
    #[arg(long, value_parser = parse_seed_study, value_name = "A1:B1,A2:B2,…")]
    pub compare_seeds: Vec<Vec<(String, String)>>,
    /// No progress bars or notes, and report.md is not echoed (it is still written); errors only.
    #[arg(long)]
    pub quiet: bool,
}

impl CommonArgs {
    /// The library's options of both benchmarks.
    pub fn run(&self) -> RunCommon {
        RunCommon {
            methods: self.methods.clone(),
            eps: self.eps,
            border: self.border,
            out: self.out.clone(),
            compute: self.compute.choice(),
            subpixel: self.subpixel,
            jobs: self.jobs,
            seed: self.seed,
            figures: self.figures,
            compare: self.compare.clone(),
            compare_seeds: self.compare_seeds.clone(),
        }
    }
}

/// `A1:B1,A2:B2,…` → the pairs, at least two.
fn parse_seed_study(s: &str) -> Result<Vec<(String, String)>, String> {
    let pairs = s.split(',').map(parse_comparison).collect::<Result<Vec<_>, _>>()?;
    if pairs.len() < 2 {
        return Err(format!("{s:?}: a seed study needs at least two A:B pairs, one per seed"));
    }
    Ok(pairs)
}

/// `A:B` → (A, B).
fn parse_comparison(s: &str) -> Result<(String, String), String> {
    match s.split_once(':') {
        Some((a, b)) if !a.is_empty() && !b.is_empty() => Ok((a.into(), b.into())),
        _ => Err(format!("{s:?}: expected A:B, two method names of --methods")),
    }
}

#[derive(Args)]
pub struct BenchHpatchesArgs {
    /// HPatches root (the official `hpatches-sequences-release` folder: i_*/ and v_*/ sequences with
    /// 1.ppm … 6.ppm and H_1_2 … H_1_6). Default: the embedded sample set in the same layout.
    #[arg(long)]
    pub hpatches: Option<PathBuf>,
    /// Use at most this many sequences of each subset (default: all).
    #[arg(long, value_parser = crate::number::count)]
    pub max_sequences: Option<usize>,
    /// Image size WxH for repeatability (the paper: 320x240, i.e. 240×320 H×W).
    #[arg(long, default_value = "320x240", value_parser = parse_wxh_16)]
    pub rep_size: [u32; 2],
    /// Image size WxH for H_c (the paper: 640x480).
    #[arg(long, default_value = "640x480", value_parser = parse_wxh_16)]
    pub hc_size: [u32; 2],
    /// How images reach those sizes: crop (one scale factor so the image covers the size, then the
    /// centre — the SuperPoint evaluation) or stretch (separate x and y factors; squashes portrait
    /// images).
    #[arg(long, default_value = "crop", value_parser = |s: &str| s.parse::<ResizeMode>())]
    pub resize: ResizeMode,
    #[command(flatten)]
    pub common: CommonArgs,
}

impl BenchHpatchesArgs {
    pub fn run(&self) -> HpatchesRun {
        HpatchesRun {
            hpatches: self.hpatches.clone(),
            max_sequences: self.max_sequences,
            rep_size: self.rep_size,
            hc_size: self.hc_size,
            resize: self.resize,
            common: self.common.run(),
        }
    }
}

pub fn bench_hpatches(args: BenchHpatchesArgs) -> Result<()> {
    let c = &args.common;
    let bars = Bars::new(c.quiet);
    let done = benchmarks::run::run_hpatches(&args.run(), &bars)?;
    show(done, c)
}

/// Which split of the fisheye set `eval-robotcar` evaluates when no folder is given.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum EvalSplit {
    /// The development split (the former test split): evaluated for every version.
    Development,
    /// The sealed test split: once per shipped model, every use logged (--sealed-log).
    Sealed,
}

impl EvalSplit {
    fn split(self) -> benchmarks::run::EvalSplit {
        match self {
            EvalSplit::Development => benchmarks::run::EvalSplit::Development,
            EvalSplit::Sealed => benchmarks::run::EvalSplit::Sealed,
        }
    }
}

#[derive(Args)]
pub struct EvalRobotcarArgs {
    /// Folder of RobotCar raw Bayer (RGGB) PNGs of one camera. Needs --models and --camera NAME.
    /// Default (neither this nor --images): a split of the fisheye set in the cache (--split).
    #[arg(long, requires = "models")]
    pub robotcar: Option<PathBuf>,
    /// The RobotCar SDK `models/` folder (intrinsics + distortion LUT); the camera model is fitted to it.
    #[arg(long)]
    pub models: Option<PathBuf>,
    /// With --robotcar: the camera name (mono_left, mono_right, mono_rear). With --images: the camera file
    /// (any supported calibration format, auto-detected: docs/formats.md §1; FILE#cam1 picks one camera).
    #[arg(long)]
    pub camera: Option<String>,
    /// Any folder of fisheye images (jpg/png) taken with --camera FILE; images are made square
    /// (--crop) and resized, the camera with them.
    #[arg(long, conflicts_with = "robotcar")]
    pub images: Option<PathBuf>,
    /// Without --robotcar and --images, the fisheye set's split to evaluate: `development` (the
    /// former test split, the default) or `sealed` (the sealed test split in
    /// $FSP_CACHE_DIR/fisheye-set-sealed, built on first use: for the final evaluation of a shipped
    /// model; every use is appended to --sealed-log, and weights the log already holds are refused).
    #[arg(long, value_enum, conflicts_with_all = ["robotcar", "images"])]
    pub split: Option<EvalSplit>,
    /// The log of the sealed test split, appended to by every evaluation of a sealed split (however
    /// its folder is given). Relative to the working directory: the repository root under `cargo
    /// xtask`.
    #[arg(long, default_value = benchmarks::sealed::DEFAULT_LOG)]
    pub sealed_log: PathBuf,
    /// Evaluate on the sealed split weights its log already holds, deliberately; the entry says so.
    #[arg(long)]
    pub sealed_reuse: bool,
    /// Number of base test images, sampled evenly (all images when fewer).
    #[arg(long, default_value_t = 300, value_parser = crate::number::count)]
    pub count: usize,
    /// Pairs of each subset per base image, with distinct test warps and gammas (the paper: 1). For a
    /// folder of few photographs; the pairs of one photograph are not independent.
    #[arg(long, default_value_t = 1, value_parser = crate::number::count)]
    pub pairs_per_image: usize,
    /// The test warp bank (JSON, docs/formats.md §4). Default: 300 warps drawn from --seed.
    #[arg(long)]
    pub test_bank: Option<PathBuf>,
    /// A training warp bank the test warps must not overlap (checked).
    #[arg(long)]
    pub train_bank: Option<PathBuf>,
    /// Also write the generated test set (PNGs + pairs.json) to this folder, for external methods.
    #[arg(long)]
    pub export_pairs: Option<PathBuf>,
    /// Keypoint mask of the full-size frames (same size; 0 = no keypoints: ego-vehicle, vignette):
    /// every method keeps its top k among the points it allows, in both images of each pair.
    /// `auto`: the lit image circle of the first image within the camera's valid pixels, eroded by
    /// 4 px (see make-mask).
    #[arg(long)]
    pub mask: Option<MaskSource>,
    /// How frames become the pairs' squares: `square` centre-crops (the paper), `none` keeps the
    /// whole frame, padded to a square; the padding is masked like --mask.
    #[arg(long, value_enum, default_value_t = Crop::Square)]
    pub crop: Crop,
    /// Square side for repeatability (the paper: 256).
    #[arg(long, default_value_t = 256, value_parser = crate::size::parse_square)]
    pub rep_side: u32,
    /// Square side for M_c and RMSE (the paper: 512).
    #[arg(long, default_value_t = 512, value_parser = crate::size::parse_square)]
    pub match_side: u32,
    #[command(flatten)]
    pub common: CommonArgs,
}

impl EvalRobotcarArgs {
    pub fn run(&self) -> RobotcarRun {
        RobotcarRun {
            robotcar: self.robotcar.clone(),
            models: self.models.clone(),
            camera: self.camera.clone(),
            images: self.images.clone(),
            split: self.split.map(EvalSplit::split),
            sealed_log: self.sealed_log.clone(),
            sealed_reuse: self.sealed_reuse,
            command: benchmarks::sealed::command_line(
                std::env::args_os().map(|a| a.to_string_lossy().into_owned()),
            ),
            count: self.count,
            pairs_per_image: self.pairs_per_image,
            test_bank: self.test_bank.clone(),
            train_bank: self.train_bank.clone(),
            export_pairs: self.export_pairs.clone(),
            mask: self.mask.clone(),
            framing: self.crop.framing(),
            rep_side: self.rep_side,
            match_side: self.match_side,
            common: self.common.run(),
        }
    }
}

pub fn eval_robotcar(args: EvalRobotcarArgs) -> Result<()> {
    let c = &args.common;
    let bars = Bars::new(c.quiet);
    let done = benchmarks::run::run_robotcar(&args.run(), &bars)?;
    show(done, c)
}

#[derive(Args)]
pub struct EvalPoseArgs {
    /// Motion pairs: one camera, two poses of a rendered scene (baseline 0.3–2 m, turned up to 30°).
    #[arg(long, default_value_t = 100)]
    pub motion_pairs: usize,
    /// Rig pairs: the set's camera and a Kannala–Brandt camera of one rig (mounted 1.6 m away,
    /// turned 70° right), one instant.
    #[arg(long, default_value_t = 50)]
    pub rig_pairs: usize,
    /// Side of the square pictures (pixels).
    #[arg(long, default_value_t = 512, value_parser = crate::size::parse_square)]
    pub side: u32,
    /// The pose-pair folder, built there on first use (and reused while it holds at least the pairs
    /// asked for). Default: $FSP_CACHE_DIR/pose-pairs.
    #[arg(long)]
    pub pairs_dir: Option<PathBuf>,
    /// Texture the scenes with procedural textures only (no photographs).
    #[arg(long)]
    pub procedural: bool,
    /// Never install the wallpaper packages the photographs come from (use what is installed).
    #[arg(long)]
    pub no_install: bool,
    /// Box-NMS side of every method (pixels).
    #[arg(long, default_value_t = 4)]
    pub nms: u32,
    /// Keypoints per picture: each method's best k inside the lens.
    #[arg(long, default_value_t = 1000, value_parser = crate::number::count)]
    pub k: usize,
    /// RANSAC inlier threshold: the angle of a bearing to its epipolar plane, in both views (degrees).
    #[arg(long, default_value_t = 0.5, value_parser = crate::number::angle_deg)]
    pub ransac_deg: f64,
    /// A match is correct for the epipolar precision within this angle of the true epipolar planes
    /// (degrees); the depth precision takes --eps (pixels) from the true counterpart.
    #[arg(long, default_value_t = 1.0, value_parser = crate::number::angle_deg)]
    pub precision_deg: f64,
    #[command(flatten)]
    pub common: CommonArgs,
}

impl EvalPoseArgs {
    pub fn protocol(&self) -> benchmarks::PoseProtocol {
        let c = &self.common;
        benchmarks::PoseProtocol {
            motion_pairs: self.motion_pairs,
            rig_pairs: self.rig_pairs,
            side: self.side,
            nms: self.nms,
            k: self.k,
            border: c.border,
            ransac_deg: self.ransac_deg,
            precision_deg: self.precision_deg,
            eps: c.eps,
            seed: c.seed,
            figures: c.figures,
            ..Default::default()
        }
    }
}

pub fn eval_pose(args: EvalPoseArgs) -> Result<()> {
    let c = &args.common;
    let bars = Bars::new(c.quiet);
    let run = c.run();
    let methods = run.methods()?;
    let protocol = args.protocol();
    let inputs = benchmarks::PoseInputs {
        pairs_dir: args.pairs_dir.clone(),
        procedural: args.procedural,
        no_install: args.no_install,
    };
    let data = benchmarks::PoseData::open(&inputs, &protocol)?;
    let execution = benchmarks::Execution { jobs: c.jobs, progress: &bars };
    let report = benchmarks::eval_pose(&protocol, &methods, &data, &execution)?;
    show(benchmarks::run::publish(report, &run, None)?, c)
}

/// Print what a written run says: that the sealed split's log recorded it, then `report.md`.
fn show(done: RunOutcome, c: &CommonArgs) -> Result<()> {
    if !c.quiet {
        if let Some(log) = &done.sealed_log {
            eprintln!("sealed test split: this evaluation is logged in {}", log.display());
        }
        crate::stdout::print(&done.report.markdown)?;
        eprintln!("report written to {}", benchmarks::shown_path(&c.out));
    }
    Ok(())
}
