//! `train`: the training pipeline — MagicPoint on synthetic shapes (or given weights), then rounds
//! r = 1..R of adaptation of the training images with the current detector and SuperPoint training
//! on those labels; or any one stage alone.
//!
//! Run directory (`--out`): `config.json` (every hyperparameter), `run.json` (versions, seeds,
//! data, command line), `train_bank.json` (fisheye mode), `magicpoint/`, `round-<r>/labels/`,
//! `round-<r>/superpoint/` (each stage's own run directory), `result.json` (the final weights).
//! Every stage resumes: `--resume` continues a stage from its last checkpoint, skips a finished one
//! and lets adaptation skip the images it already labelled.

use crate::adapt_cmd::{adapt_images, AdaptArgs, AdaptTiming, FolderOptions, Mode};
use anyhow::{bail, ensure, Context, Result};
use clap::{Args, ValueEnum};
use datasets::robotcar::{even_sample, list_images, load_base_images, ImageKind};
use datasets::{fisheye_set, samples};
use fisheye_camera::FisheyeCamera;
use serde::Serialize;
use serde_json::json;
use std::path::{Path, PathBuf};
use superpoint_net::DeviceChoice;
use training::pipeline::{PipelineConfig, Preset};
use training::superpoint::images::{load_training_set, screen_images};
use training::superpoint::pairs::training_bank;
use training::superpoint::validate::Validator;
use training::superpoint::{train_superpoint, SuperPointJob, WarpMode};
use training::RunOptions;

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum, Serialize)]
#[serde(rename_all = "lowercase")]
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
}

/// Train MagicPoint, adapt, train SuperPoint — see the module documentation for the run directory.
#[derive(Args, Clone)]
pub struct TrainArgs {
    #[arg(long, value_enum, default_value = "all")]
    pub stage: StageArg,
    #[arg(long, value_enum, default_value = "paper")]
    pub preset: PresetArg,
    /// JSON file overriding any field of the preset (e.g. `{"superpoint": {"steps": 1000}}`).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// fisheye = FisheyeSuperPoint (fisheye adaptation and pairs), homographic = the SuperPoint baseline.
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
    #[arg(long, default_value = "auto")]
    pub device: DeviceChoice,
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

/// Where a finished `train` left its results.
#[derive(Clone, Debug, Serialize)]
pub struct TrainOutcome {
    /// The final detector (SuperPoint, or MagicPoint for `--stage magicpoint`).
    pub weights: Option<PathBuf>,
    pub magicpoint: Option<PathBuf>,
    pub adaptation: Vec<AdaptTiming>,
    pub superpoint: Vec<training::superpoint::SuperPointReport>,
}

/// The training images: the selection trained on, the held-out rest, and the camera.
struct TrainData {
    train: Vec<PathBuf>,
    held_out: Vec<PathBuf>,
    folder: PathBuf,
    kind: ImageKind,
    /// Camera file and camera of the full-size images (fisheye data).
    camera: Option<(PathBuf, FisheyeCamera)>,
    sample: bool,
}

fn mode_of(m: WarpMode) -> Mode {
    match m {
        WarpMode::Fisheye => Mode::Fisheye,
        WarpMode::Homographic => Mode::Homographic,
    }
}

fn config(args: &TrainArgs) -> Result<PipelineConfig> {
    let preset = match args.preset {
        PresetArg::Paper => Preset::Paper,
        PresetArg::Demo => Preset::Demo,
    };
    let mut cfg = match &args.config {
        Some(p) => PipelineConfig::load(preset, p)?,
        None => PipelineConfig::preset(preset),
    };
    if let Some(m) = args.mode {
        cfg.superpoint.mode = match m {
            Mode::Fisheye => WarpMode::Fisheye,
            Mode::Homographic => WarpMode::Homographic,
        };
    }
    cfg.magicpoint.device = args.device;
    cfg.validate()?;
    Ok(cfg)
}

fn data(args: &TrainArgs, cfg: &PipelineConfig) -> Result<TrainData> {
    ensure!(args.folder.every >= 1, "--every must be ≥ 1");
    let mut validation = None;
    let (folder, kind, camera_file, sample) = match &args.images {
        Some(dir) => {
            let kind = args.folder.kind();
            (dir.clone(), kind, args.folder.camera.clone(), samples::is_sample_data(dir))
        }
        None => {
            let set = if args.preset == PresetArg::Demo {
                fisheye_set::ensure_demo()?
            } else {
                fisheye_set::ensure_default()?
            };
            eprintln!(
                "no --images given: training on the fisheye set's train split {}",
                set.train.images.display()
            );
            validation = Some(set.validation.list()?);
            (
                set.train.images,
                set.train.kind,
                Some(args.folder.camera.clone().unwrap_or(set.train.camera)),
                true,
            )
        }
    };
    let camera = match camera_file {
        Some(f) => Some((f.clone(), fisheye_camera::io::load_camera(&f)?)),
        None => None,
    };
    if cfg.superpoint.mode == WarpMode::Fisheye && camera.is_none() {
        bail!("fisheye training needs --camera (the camera file of the training images)");
    }
    let all = list_images(&folder)?;
    let selected: Vec<PathBuf> = all.iter().step_by(args.folder.every).cloned().collect();
    let held_out: Vec<PathBuf> =
        validation.unwrap_or_else(|| all.iter().filter(|p| !selected.contains(p)).cloned().collect());
    // every training image is checked before anything trains
    let train = screen_images(&selected, kind, cfg.superpoint.size, args.skip_bad)?;
    Ok(TrainData { train, held_out, folder, kind, camera, sample })
}

/// Run-level files: the configuration, versions, seeds, data and the command line.
fn write_run_files(out: &Path, args: &TrainArgs, cfg: &PipelineConfig, data: &TrainData) -> Result<()> {
    let cfg_path = out.join("config.json");
    let cfg_json = serde_json::to_vec_pretty(cfg)?;
    if args.resume {
        if let Ok(text) = std::fs::read_to_string(&cfg_path) {
            let mut old: PipelineConfig =
                serde_json::from_str(&text).with_context(|| format!("parsing {}", cfg_path.display()))?;
            // only the step budgets may grow on resume; every stage checks its own identity too
            old.magicpoint.steps = cfg.magicpoint.steps;
            old.superpoint.steps = cfg.superpoint.steps;
            ensure!(
                &old == cfg,
                "{}: the configuration differs from the run's; use a new --out",
                out.display()
            );
        }
    } else if cfg_path.exists() {
        bail!("{} already holds a training run; pass --resume to continue it", out.display());
    }
    atomic_file::write_bytes(&cfg_path, &cfg_json)?;
    let run = json!({
        "fsp_version": env!("CARGO_PKG_VERSION"),
        "libtorch_threads": superpoint_net::tch::get_num_threads(),
        "command": std::env::args().collect::<Vec<_>>(),
        "stage": args.stage,
        "mode": cfg.superpoint.mode,
        "device": args.device,
        "seeds": {
            "magicpoint": cfg.magicpoint.seed,
            "magicpoint_eval": cfg.magicpoint.eval.seed,
            "adaptation": cfg.adaptation.seed,
            "superpoint": cfg.superpoint.seed,
            "train_bank": cfg.superpoint.bank_seed,
            "validation": cfg.superpoint.validation.seed,
        },
        "data": {
            "images": data.folder,
            "sample_data": data.sample,
            "bayer": data.kind == ImageKind::BayerRggb,
            "every": args.folder.every,
            "training_images": data.train.len(),
            "held_out_images": data.held_out.len(),
            "camera": data.camera.as_ref().map(|c| c.0.clone()),
        },
    });
    atomic_file::write_bytes(&out.join("run.json"), &serde_json::to_vec_pretty(&run)?)
}

/// The MagicPoint stage in `dir` (skipped when finished, resumed when interrupted).
fn magicpoint_stage(cfg: &PipelineConfig, dir: &Path, args: &TrainArgs) -> Result<PathBuf> {
    let weights = dir.join("magicpoint.safetensors");
    if weights.exists() && dir.join("report.json").exists() {
        eprintln!("MagicPoint: finished earlier ({})", weights.display());
        return Ok(weights);
    }
    let resume = training::checkpoint::read_state_as::<serde_json::Value>(dir)?.is_some();
    if resume && !args.resume {
        bail!("{} holds an interrupted MagicPoint run; pass --resume to continue it", dir.display());
    }
    eprintln!("MagicPoint: {} steps of {} shapes images", cfg.magicpoint.steps, cfg.magicpoint.batch);
    let report = training::train(&cfg.magicpoint, dir, RunOptions { resume, progress: !args.quiet })?;
    eprintln!("MagicPoint: final loss {:.4}, {:.1} images/s", report.final_loss, report.train_images_per_s);
    Ok(weights)
}

fn adapt_stage(
    cfg: &PipelineConfig,
    data: &TrainData,
    detector: &Path,
    labels: &Path,
    bank: Option<&Path>,
    args: &TrainArgs,
) -> Result<AdaptTiming> {
    let a = &cfg.adaptation;
    let adapt_args = AdaptArgs {
        weights: detector.to_path_buf(),
        images: data.folder.clone(),
        folder: FolderOptions {
            bayer: data.kind == ImageKind::BayerRggb,
            every: 1,
            camera: data.camera.as_ref().map(|c| c.0.clone()),
        },
        out: labels.to_path_buf(),
        mode: mode_of(cfg.superpoint.mode),
        num: a.num,
        size: cfg.superpoint.size,
        bank: bank.map(Path::to_path_buf),
        luts: None,
        shard: "0/1".into(),
        batch: a.batch,
        threshold: a.threshold,
        nms: a.nms,
        seed: a.seed,
        device: args.device,
    };
    adapt_images(&adapt_args, &data.train)
}

fn superpoint_stage(
    cfg: &PipelineConfig,
    data: &TrainData,
    labels: &Path,
    detector: Option<&Path>,
    dir: &Path,
    args: &TrainArgs,
) -> Result<training::superpoint::SuperPointReport> {
    let sp = &cfg.superpoint;
    let report_path = dir.join("report.json");
    if report_path.exists() && dir.join("superpoint.safetensors").exists() {
        eprintln!("SuperPoint: finished earlier ({})", dir.display());
        let text = std::fs::read_to_string(&report_path)?;
        let v: serde_json::Value =
            serde_json::from_str(&text).with_context(|| report_path.display().to_string())?;
        return serde_json::from_value(v).with_context(|| report_path.display().to_string());
    }
    let resume = training::checkpoint::read_state_as::<serde_json::Value>(dir)?.is_some();
    if resume && !args.resume {
        bail!("{} holds an interrupted SuperPoint run; pass --resume to continue it", dir.display());
    }
    let images = load_training_set(&data.train, data.kind, sp.size, labels)?;
    let camera = match &data.camera {
        Some((_, c)) => Some(c.square_resized(sp.size)?),
        None => None,
    };
    // validation pairs are fisheye pairs: they need the camera (any mode)
    let validator = match &data.camera {
        Some((_, cam)) if sp.validation.images > 0 => {
            let pool = if data.held_out.is_empty() { &data.train } else { &data.held_out };
            if data.held_out.is_empty() {
                eprintln!("validation: no held-out images (--every 1); validating on training images");
            }
            let paths = even_sample(pool, sp.validation.images);
            let bases =
                load_base_images(&paths, data.kind, &[sp.size], Some(fisheye_camera::Camera::size(cam)))?;
            let bank = match sp.mode {
                WarpMode::Fisheye => Some(training_bank(sp.bank_seed, sp.bank_warps, &sp.sampling)?),
                WarpMode::Homographic => None,
            };
            Some(Validator::new(&bases, cam, sp.size, &sp.sampling, bank.as_ref(), &sp.validation)?)
        }
        _ => None,
    };
    eprintln!(
        "SuperPoint ({}): {} steps of {} pairs at {}×{} from {} images",
        sp.mode.as_str(),
        sp.steps,
        sp.batch,
        sp.size,
        sp.size,
        images.len()
    );
    let job = SuperPointJob {
        config: sp.clone(),
        images,
        camera,
        detector: detector.map(Path::to_path_buf),
        validator,
        device: args.device.resolve()?,
    };
    let report = train_superpoint(job, dir, RunOptions { resume, progress: !args.quiet })?;
    eprintln!(
        "SuperPoint: final loss {:.4}; train step {:.2} network images/s at {}² (2 per pair)",
        report.final_loss, report.train_images_per_s, sp.size
    );
    Ok(report)
}

/// Run `train` and return where everything went.
pub fn run_train(args: &TrainArgs) -> Result<TrainOutcome> {
    let cfg = config(args)?;
    let out = &args.out;
    if args.stage == StageArg::Magicpoint {
        std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
        let dummy = TrainData {
            train: vec![],
            held_out: vec![],
            folder: PathBuf::new(),
            kind: ImageKind::Plain,
            camera: None,
            sample: false,
        };
        write_run_files(out, args, &cfg, &dummy)?;
        let w = magicpoint_stage(&cfg, &out.join("magicpoint"), args)?;
        return finish(
            out,
            TrainOutcome {
                weights: Some(w.clone()),
                magicpoint: Some(w),
                adaptation: vec![],
                superpoint: vec![],
            },
        );
    }
    let data = data(args, &cfg)?;
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    write_run_files(out, args, &cfg, &data)?;
    let bank_path = out.join("train_bank.json");
    let bank = match cfg.superpoint.mode {
        WarpMode::Fisheye => {
            let sp = &cfg.superpoint;
            training_bank(sp.bank_seed, sp.bank_warps, &sp.sampling)?.save(&bank_path)?;
            Some(bank_path.as_path())
        }
        WarpMode::Homographic => None,
    };
    let mut outcome =
        TrainOutcome { weights: None, magicpoint: None, adaptation: vec![], superpoint: vec![] };
    match args.stage {
        StageArg::Magicpoint => unreachable!("handled above"),
        StageArg::Adapt => {
            let w = args.weights.as_deref().context("--stage adapt needs --weights (the detector)")?;
            let labels = args.labels.clone().unwrap_or_else(|| out.join("labels"));
            outcome.adaptation.push(adapt_stage(&cfg, &data, w, &labels, bank, args)?);
        }
        StageArg::Superpoint => {
            let labels = args.labels.as_deref().context("--stage superpoint needs --labels (from adapt)")?;
            let r = superpoint_stage(
                &cfg,
                &data,
                labels,
                args.weights.as_deref(),
                &out.join("superpoint"),
                args,
            )?;
            outcome.weights = Some(r.weights.clone());
            outcome.superpoint.push(r);
        }
        StageArg::All => {
            let mp = match &args.magicpoint {
                Some(w) => {
                    ensure!(w.exists(), "--magicpoint {}: no such file", w.display());
                    w.clone()
                }
                None => magicpoint_stage(&cfg, &out.join("magicpoint"), args)?,
            };
            outcome.magicpoint = Some(mp.clone());
            let mut detector = mp;
            for r in 1..=cfg.rounds {
                let round = out.join(format!("round-{r}"));
                eprintln!("round {r}/{}: adaptation with {}", cfg.rounds, detector.display());
                let labels = round.join("labels");
                outcome.adaptation.push(adapt_stage(&cfg, &data, &detector, &labels, bank, args)?);
                let rep =
                    superpoint_stage(&cfg, &data, &labels, Some(&detector), &round.join("superpoint"), args)?;
                detector = rep.weights.clone();
                outcome.superpoint.push(rep);
            }
            outcome.weights = Some(detector);
        }
    }
    finish(out, outcome)
}

fn finish(out: &Path, outcome: TrainOutcome) -> Result<TrainOutcome> {
    atomic_file::write_bytes(&out.join("result.json"), &serde_json::to_vec_pretty(&outcome)?)?;
    if let Some(w) = &outcome.weights {
        eprintln!("weights: {}", w.display());
    }
    Ok(outcome)
}

pub fn train(args: TrainArgs) -> Result<()> {
    run_train(&args).map(|_| ())
}
