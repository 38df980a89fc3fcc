//! The training pipeline: MagicPoint on synthetic shapes (or given weights), then rounds r = 1..R of
//! adaptation of the training images with the current detector and training on those labels — the
//! detector alone in the first `detector.rounds` rounds (the paper's schedule: round 1), the full
//! SuperPoint after; or any one stage alone.
//!
//! Run directory: `config.json` (every hyperparameter), `run.json` (versions, seeds, data, command
//! line), `train_bank.json` (fisheye mode), `magicpoint/`, `round-<r>/labels/`,
//! `round-<r>/detector/` or `round-<r>/superpoint/` (each stage's own run directory), `result.json`
//! (the final weights).
//! Every stage resumes: `resume` continues a stage from its last checkpoint, skips a finished one
//! and lets adaptation skip the images it already labelled.

use crate::adapt::{adapt_images, AdaptJob, AdaptTiming, Shard};
use crate::config::{PipelineConfig, Preset, WarpMode};
use anyhow::{bail, ensure, Context, Result};
use benchmarks::Progress;
use datasets::mask_source::MaskSource;
use datasets::robotcar::{even_sample, list_keyed_images, load_base_images, ImageKind};
use datasets::{fisheye_set, samples};
use fisheye_camera::{FisheyeCamera, SquareFraming};
use serde::Serialize;
use serde_json::json;
use std::path::{Path, PathBuf};
use superpoint_net::{DeviceChoice, PrecisionChoice};
/// Redraw a training stage's figure (`loss_curve.png`) from its run directory.
pub use training::replot;
use training::superpoint::images::{load_training_set, screen_images};
use training::superpoint::pairs::training_bank;
use training::superpoint::validate::Validator;
use training::superpoint::{train_superpoint, SuperPointJob};
use training::RunOptions;

/// Which part of the pipeline to run.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Stage {
    /// MagicPoint on synthetic shapes.
    Magicpoint,
    /// Adaptation of the training images with `weights` (labels into `OUT/labels`).
    Adapt,
    /// SuperPoint on `labels` (made by adaptation from the same images).
    Superpoint,
    /// The whole pipeline.
    All,
}

/// The configuration of a run: `preset`, with the overrides of the JSON file `overrides`, the warp
/// mode, the device and (when given) the precision of every stage applied, validated.
pub fn pipeline_config(
    preset: Preset,
    overrides: Option<&Path>,
    mode: Option<WarpMode>,
    device: DeviceChoice,
    precision: Option<PrecisionChoice>,
) -> Result<PipelineConfig> {
    let mut cfg = match overrides {
        Some(p) => PipelineConfig::load(preset, p)?,
        None => PipelineConfig::preset(preset),
    };
    if let Some(m) = mode {
        cfg.superpoint.mode = m;
    }
    cfg.magicpoint.device = device;
    if let Some(p) = precision {
        cfg.magicpoint.precision = p;
        cfg.adaptation.precision = p;
        cfg.superpoint.precision = p;
    }
    cfg.validate()?;
    Ok(cfg)
}

/// How to read the training images.
#[derive(Clone, Debug, Default)]
pub struct ImageFolder {
    /// The folder (`None`: the train split of the fisheye set in the cache, built on first use; its
    /// validation split is then the held-out set).
    pub images: Option<PathBuf>,
    /// Without `images`: the small demo fisheye set instead of the default one.
    pub demo_set: bool,
    /// Raw Bayer RGGB mosaics (RobotCar): demosaic first.
    pub bayer: bool,
    /// Train on every N-th image of the sorted folder; the others are held out for validation.
    pub every: usize,
    /// Camera file of the full-size images (needed for fisheye mode).
    pub camera: Option<PathBuf>,
    /// Keypoint mask of the full-size images: no training label where it is 0. `MaskSource::Auto`:
    /// the image circle of the first training image (within the camera's valid pixels).
    pub mask: Option<MaskSource>,
    /// How the frames become the training squares (centre crop, or padding without labels).
    pub framing: SquareFraming,
}

/// One `train` run.
#[derive(Clone, Debug)]
pub struct TrainRequest {
    pub stage: Stage,
    pub config: PipelineConfig,
    pub folder: ImageFolder,
    /// Run directory.
    pub out: PathBuf,
    /// Continue the run in `out` (same configuration and data).
    pub resume: bool,
    pub device: DeviceChoice,
    /// MagicPoint weights to start from instead of training MagicPoint (`Stage::All`).
    pub magicpoint: Option<PathBuf>,
    /// Detector weights: the labeller for `Stage::Adapt`, the initialisation for `Stage::Superpoint`.
    pub weights: Option<PathBuf>,
    /// Label folder for `Stage::Superpoint` (and the output of `Stage::Adapt`).
    pub labels: Option<PathBuf>,
    /// Leave unusable training images out (they are listed) instead of stopping.
    pub skip_bad: bool,
    /// No progress from the training stages (their steps, losses and validation scores); the
    /// run's own notes still go to `progress`.
    pub quiet: bool,
    /// The command line, recorded in `run.json`.
    pub command: Vec<String>,
}

/// Where a finished run left its results.
#[derive(Clone, Debug, Serialize)]
pub struct TrainOutcome {
    /// The final detector (SuperPoint, or MagicPoint for `Stage::Magicpoint`).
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

impl TrainData {
    fn none() -> TrainData {
        TrainData {
            train: vec![],
            held_out: vec![],
            folder: PathBuf::new(),
            kind: ImageKind::Plain,
            camera: None,
            sample: false,
        }
    }
}

/// One run in progress: its request and where its notes go.
struct Run<'a> {
    req: &'a TrainRequest,
    cfg: &'a PipelineConfig,
    progress: &'a dyn Progress,
}

fn data(req: &TrainRequest, progress: &dyn Progress) -> Result<TrainData> {
    let (f, cfg) = (&req.folder, &req.config);
    ensure!(f.every >= 1, "--every must be ≥ 1");
    let mut validation = None;
    let (folder, kind, camera_file, sample) = match &f.images {
        Some(dir) => {
            let kind = if f.bayer { ImageKind::BayerRggb } else { ImageKind::Plain };
            (dir.clone(), kind, f.camera.clone(), samples::is_sample_data(dir))
        }
        None => {
            let set = if f.demo_set { fisheye_set::ensure_demo()? } else { fisheye_set::ensure_default()? };
            progress.note(&format!(
                "no --images given: training on the fisheye set's train split {}",
                set.train.images.display()
            ));
            validation = Some(set.validation.list()?);
            (set.train.images, set.train.kind, Some(f.camera.clone().unwrap_or(set.train.camera)), true)
        }
    };
    let camera = match camera_file {
        Some(c) => Some((c.clone(), fisheye_camera::io::load_camera(&c)?)),
        None => None,
    };
    if cfg.superpoint.mode == WarpMode::Fisheye && camera.is_none() {
        bail!("fisheye training needs --camera (the camera file of the training images)");
    }
    let all = list_keyed_images(&folder)?;
    let mut selected: Vec<PathBuf> = all.iter().step_by(f.every).cloned().collect();
    if cfg.images > 0 && cfg.images < selected.len() {
        selected = even_sample(&selected, cfg.images);
    }
    let held_out: Vec<PathBuf> =
        validation.unwrap_or_else(|| all.iter().filter(|p| !selected.contains(p)).cloned().collect());
    // every training image is checked before anything trains
    let train = screen_images(&selected, kind, f.framing, cfg.superpoint.size, req.skip_bad)?;
    Ok(TrainData { train, held_out, folder, kind, camera, sample })
}

/// The `--crop` value of a recorded framing (`crop` → `square`, `pad` → `none`).
fn crop_flag(framing: &str) -> &str {
    match framing {
        "pad" => "none",
        _ => "square",
    }
}

impl Run<'_> {
    /// Run-level files: the configuration, versions, seeds, data and the command line.
    fn write_run_files(&self, data: &TrainData) -> Result<()> {
        let (req, cfg, out) = (self.req, self.cfg, &self.req.out);
        // name, picture count and manifest hash (fisheye-set splits) of the folder; none for
        // `Stage::Magicpoint`, which reads no images
        let summary = match data.folder.as_os_str().is_empty() {
            true => None,
            false => Some(datasets::fisheye_set::DataSummary::of_folder(&data.folder)?),
        };
        let cfg_path = out.join("config.json");
        let cfg_json = serde_json::to_vec_pretty(cfg)?;
        // a resumed run was checked by `check_resume` before anything was built
        if !req.resume && cfg_path.exists() {
            bail!("{} already holds a training run; pass --resume to continue it", out.display());
        }
        atomic_file::write_bytes(&cfg_path, &cfg_json)?;
        let run = json!({
            "fsp_version": env!("CARGO_PKG_VERSION"),
            "libtorch_threads": superpoint_net::tch::get_num_threads(),
            "command": req.command,
            "stage": req.stage,
            "mode": cfg.superpoint.mode,
            "device": req.device,
            "precision": {
                "magicpoint": cfg.magicpoint.precision,
                "adaptation": cfg.adaptation.precision,
                "superpoint": cfg.superpoint.precision,
            },
            "seeds": {
                "magicpoint": cfg.magicpoint.seed,
                "magicpoint_eval": cfg.magicpoint.eval.seed,
                "adaptation": cfg.adaptation.params.seed,
                "superpoint": cfg.superpoint.seed,
                "train_bank": cfg.superpoint.bank_seed,
                "validation": cfg.superpoint.validation.seed,
            },
            "data": {
                "images": data.folder,
                "sample_data": data.sample,
                "bayer": data.kind == ImageKind::BayerRggb,
                "framing": req.folder.framing,
                "every": req.folder.every,
                "training_images": data.train.len(),
                "held_out_images": data.held_out.len(),
                "camera": data.camera.as_ref().map(|c| c.0.clone()),
                "summary": summary,
            },
        });
        atomic_file::write_bytes(&out.join("run.json"), &serde_json::to_vec_pretty(&run)?)
    }

    /// A training stage's options: its progress (steps, loss, validation scores) goes where the
    /// run's does, or nowhere with `quiet`.
    fn options(&self, resume: bool) -> RunOptions<'_> {
        RunOptions { resume, progress: if self.req.quiet { &progress::Hidden } else { self.progress } }
    }

    /// The MagicPoint stage in `dir` (skipped when finished, resumed when interrupted).
    fn magicpoint_stage(&self, dir: &Path) -> Result<PathBuf> {
        let cfg = self.cfg;
        let weights = dir.join("magicpoint.safetensors");
        if weights.exists() && dir.join("report.json").exists() {
            self.progress.note(&format!("MagicPoint: finished earlier ({})", weights.display()));
            return Ok(weights);
        }
        let resume = training::checkpoint::read_state_as::<serde_json::Value>(dir)?.is_some();
        if resume && !self.req.resume {
            bail!("{} holds an interrupted MagicPoint run; pass --resume to continue it", dir.display());
        }
        self.progress.note(&format!(
            "MagicPoint: {} steps of {} shapes images",
            cfg.magicpoint.steps, cfg.magicpoint.batch
        ));
        let report =
            training::magicpoint::train(&cfg.magicpoint, dir, self.options(resume), &cv_baselines::baseline)?;
        self.progress.note(&format!(
            "MagicPoint: final loss {:.4}, {:.1} images/s",
            report.final_loss, report.train_images_per_s
        ));
        Ok(weights)
    }

    fn adapt_stage(
        &self,
        data: &TrainData,
        detector: &Path,
        labels: &Path,
        bank: Option<&Path>,
    ) -> Result<AdaptTiming> {
        let job = AdaptJob {
            weights: detector.to_path_buf(),
            images: data.train.clone(),
            kind: data.kind,
            camera: data.camera.as_ref().map(|c| c.0.clone()),
            out: labels.to_path_buf(),
            mask: self.req.folder.mask.clone(),
            framing: self.req.folder.framing,
            mode: self.cfg.superpoint.mode,
            size: self.cfg.superpoint.size,
            bank: bank.map(Path::to_path_buf),
            luts: None,
            shard: Shard::ALL,
            params: self.cfg.adaptation.clone(),
            device: self.req.device,
        };
        adapt_images(&job, self.progress)
    }

    /// The training stage `sp` (SuperPoint, or the detector alone) on `labels`, in `dir`.
    fn superpoint_stage(
        &self,
        sp: &training::superpoint::SuperPointConfig,
        data: &TrainData,
        labels: &Path,
        detector: Option<&Path>,
        dir: &Path,
    ) -> Result<training::superpoint::SuperPointReport> {
        let what = if sp.descriptor { "SuperPoint" } else { "detector" };
        let report_path = dir.join("report.json");
        // finished: a report of this step budget and the weights (a larger budget continues the run)
        let finished = match std::fs::read_to_string(&report_path) {
            Ok(text) if dir.join(sp.weights_name()).exists() => {
                let report: training::superpoint::SuperPointReport =
                    serde_json::from_str(&text).with_context(|| report_path.display().to_string())?;
                Some(report).filter(|r| r.steps == sp.steps)
            }
            _ => None,
        };
        if let Some(report) = finished {
            self.progress.note(&format!("{what}: finished earlier ({})", dir.display()));
            if !dir.join("validation.csv").exists() {
                // runs finished by an earlier version have no validation curves yet
                let records: Vec<training::superpoint::StepRecord> =
                    training::log::read_as(&dir.join("log.jsonl"))?;
                training::superpoint::write_curves(dir, &sp.figure_title(), &records)?;
            }
            return Ok(report);
        }
        let resume = training::checkpoint::read_state_as::<serde_json::Value>(dir)?.is_some();
        if resume && !self.req.resume {
            bail!("{} holds an interrupted SuperPoint run; pass --resume to continue it", dir.display());
        }
        let framing = self.req.folder.framing;
        let images = load_training_set(&data.train, data.kind, framing, sp.size, labels)?;
        let camera = match &data.camera {
            Some((_, c)) => Some(c.square_framed(sp.size, framing)?),
            None => None,
        };
        // validation pairs are fisheye pairs: they need the camera (any mode)
        let validator = match &data.camera {
            Some((_, cam)) if sp.validation.images > 0 => {
                let pool = if data.held_out.is_empty() { &data.train } else { &data.held_out };
                if data.held_out.is_empty() {
                    self.progress
                        .note("validation: no held-out images (--every 1); validating on training images");
                }
                let paths = even_sample(pool, sp.validation.images);
                let frame = fisheye_camera::Camera::size(cam);
                let bases = load_base_images(&paths, data.kind, &[sp.size], Some(frame), framing)?;
                let user_mask = match &self.req.folder.mask {
                    Some(source) => {
                        let first = data.train.first().map(PathBuf::as_path);
                        let loaded = source.load(Some(frame), first, data.kind, Some(cam))?;
                        if let Some(note) = loaded.note() {
                            self.progress.note(&note);
                        }
                        Some(loaded.image)
                    }
                    None => None,
                };
                let mask = datasets::robotcar::square_mask(user_mask.as_ref(), frame, framing, sp.size)?;
                let bank = match sp.mode {
                    WarpMode::Fisheye => Some(training_bank(sp.bank_seed, sp.bank_warps, &sp.sampling)?),
                    WarpMode::Homographic => None,
                };
                Some(Validator::new(
                    &bases,
                    cam,
                    framing,
                    mask,
                    sp.size,
                    &sp.sampling,
                    bank.as_ref(),
                    &sp.validation,
                )?)
            }
            _ => None,
        };
        self.progress.note(&format!(
            "{what} ({}): {} steps of {} pairs at {}×{} from {} images",
            sp.mode.as_str(),
            sp.steps,
            sp.batch,
            sp.size,
            sp.size,
            images.len()
        ));
        // padded frames: where the camera frame lies in the training squares (every image has one
        // size: adaptation checked it)
        let frame = match (framing, data.train.first()) {
            (SquareFraming::Pad, Some(first)) => {
                let size = match &data.camera {
                    Some((_, c)) => fisheye_camera::Camera::size(c),
                    None => {
                        datasets::robotcar::read_grey(first, data.kind).map(|g| [g.width(), g.height()])?
                    }
                };
                datasets::robotcar::frame_region(size, framing, sp.size)?.map(|g| {
                    warp_lut::Mask::new([sp.size, sp.size], g.as_raw().iter().map(|&v| v != 0).collect())
                })
            }
            _ => None,
        };
        let job = SuperPointJob {
            config: sp.clone(),
            images,
            camera,
            detector: detector.map(Path::to_path_buf),
            validator,
            frame,
            device: self.req.device.resolve()?,
        };
        let report = train_superpoint(job, dir, self.options(resume))?;
        self.progress.note(&format!(
            "{what}: final loss {:.4}; train step {:.2} network images/s at {}² (2 per pair)",
            report.final_loss, report.train_images_per_s, sp.size
        ));
        Ok(report)
    }
}

/// `--resume` takes only a training run of a compatible configuration: a folder holding the
/// `run.json` and `config.json` this module writes, whose configuration equals the request's except
/// for the step budgets (and the learning rate of steps not yet taken) and whose images were framed
/// the same way. Anything else — a path that does not exist, an empty folder, a folder of other
/// files, a benchmark report — is refused, naming what was found, before anything is written.
fn check_resume(req: &TrainRequest) -> Result<()> {
    let (out, cfg) = (&req.out, &req.config);
    let start_fresh = "start without --resume";
    if !out.exists() {
        bail!("{} does not exist: no training run to resume; {start_fresh}", out.display());
    }
    ensure!(out.is_dir(), "{} is a file, not a training run; --out takes a run folder", out.display());
    let run_json = out.join("run.json");
    if !run_json.is_file() {
        let mut names: Vec<String> = std::fs::read_dir(out)
            .with_context(|| format!("reading {}", out.display()))?
            .filter_map(|e| e.ok().map(|e| e.file_name().to_string_lossy().into_owned()))
            .collect();
        names.sort();
        if names.is_empty() {
            bail!("{} is empty: not a training run (no run.json); {start_fresh}", out.display());
        }
        let what = if names.iter().any(|n| n == "report.json") {
            "a benchmark report (report.json)".to_string()
        } else {
            let shown: Vec<&str> = names.iter().take(3).map(String::as_str).collect();
            let more = if names.len() > 3 { format!(" and {} more", names.len() - 3) } else { String::new() };
            format!("{}{more}", shown.join(", "))
        };
        bail!(
            "{} holds {what} but no run.json: not a training run; {start_fresh} and a new --out",
            out.display()
        );
    }
    let text =
        std::fs::read_to_string(&run_json).with_context(|| format!("reading {}", run_json.display()))?;
    let run: serde_json::Value = serde_json::from_str(&text)
        .with_context(|| format!("{}: not a training run's run.json", run_json.display()))?;
    ensure!(
        run.get("fsp_version").is_some() && run.get("stage").is_some(),
        "{}: not a training run's run.json (no fsp_version or stage)",
        run_json.display()
    );
    let cfg_path = out.join("config.json");
    let text = std::fs::read_to_string(&cfg_path)
        .with_context(|| format!("{}: the run has no configuration; use a new --out", cfg_path.display()))?;
    let mut old: PipelineConfig =
        serde_json::from_str(&text).with_context(|| format!("parsing {}", cfg_path.display()))?;
    // only the step budgets (and the SuperPoint learning rate of steps not yet taken) may change
    // on resume; every stage checks its own identity, and the schedule, too
    old.magicpoint.steps = cfg.magicpoint.steps;
    old.detector.steps = cfg.detector.steps;
    old.superpoint.steps = cfg.superpoint.steps;
    old.superpoint.lr_schedule = cfg.superpoint.lr_schedule.clone();
    ensure!(&old == cfg, "{}: the configuration differs from the run's; use a new --out", out.display());
    // the labels and the trained squares depend on the framing: it may not change either
    let was = run["data"]["framing"].as_str().unwrap_or("crop").to_string();
    let now = serde_json::to_value(req.folder.framing)?;
    ensure!(
        now.as_str() == Some(was.as_str()),
        "{}: the run framed its images with --crop {}; resume it with the same",
        out.display(),
        crop_flag(&was)
    );
    Ok(())
}

/// The files a stage starts from exist: checked before the run directory or any data is made.
fn check_stage_inputs(req: &TrainRequest) -> Result<()> {
    let file = |flag: &str, p: &Path| {
        ensure!(p.is_file(), "{flag} {}: no such file", p.display());
        Ok(())
    };
    match req.stage {
        Stage::Magicpoint => {}
        Stage::Adapt => {
            let w = req.weights.as_deref().context("--stage adapt needs --weights (the detector)")?;
            file("--weights", w)?;
        }
        Stage::Superpoint => {
            let labels = req.labels.as_deref().context("--stage superpoint needs --labels (from adapt)")?;
            ensure!(
                labels.is_dir(),
                "--labels {}: no such folder (make it with --stage adapt)",
                labels.display()
            );
            if let Some(w) = &req.weights {
                file("--weights", w)?;
            }
        }
        Stage::All => {
            if let Some(w) = &req.magicpoint {
                file("--magicpoint", w)?;
            }
        }
    }
    Ok(())
}

/// Run the request and return where everything went (also written to `OUT/result.json`).
pub fn train(req: &TrainRequest, progress: &dyn Progress) -> Result<TrainOutcome> {
    let (cfg, out) = (&req.config, &req.out);
    check_stage_inputs(req)?;
    if req.resume {
        check_resume(req)?;
    }
    let run = Run { req, cfg, progress };
    if req.stage == Stage::Magicpoint {
        atomic_file::create_folder(out)?;
        run.write_run_files(&TrainData::none())?;
        let w = run.magicpoint_stage(&out.join("magicpoint"))?;
        let outcome = TrainOutcome {
            weights: Some(w.clone()),
            magicpoint: Some(w),
            adaptation: vec![],
            superpoint: vec![],
        };
        return finish(out, outcome, progress);
    }
    let data = data(req, progress)?;
    atomic_file::create_folder(out)?;
    run.write_run_files(&data)?;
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
    match req.stage {
        Stage::Magicpoint => unreachable!("handled above"),
        Stage::Adapt => {
            let w = req.weights.as_deref().context("--stage adapt needs --weights (the detector)")?;
            let labels = req.labels.clone().unwrap_or_else(|| out.join("labels"));
            outcome.adaptation.push(run.adapt_stage(&data, w, &labels, bank)?);
        }
        Stage::Superpoint => {
            let labels = req.labels.as_deref().context("--stage superpoint needs --labels (from adapt)")?;
            let sp = &cfg.superpoint;
            let r =
                run.superpoint_stage(sp, &data, labels, req.weights.as_deref(), &out.join("superpoint"))?;
            outcome.weights = Some(r.weights.clone());
            outcome.superpoint.push(r);
        }
        Stage::All => {
            let mp = match &req.magicpoint {
                Some(w) => w.clone(),
                None => run.magicpoint_stage(&out.join("magicpoint"))?,
            };
            outcome.magicpoint = Some(mp.clone());
            let mut detector = mp;
            for r in 1..=cfg.rounds {
                let round = out.join(format!("round-{r}"));
                progress.note(&format!("round {r}/{}: adaptation with {}", cfg.rounds, detector.display()));
                let labels = round.join("labels");
                outcome.adaptation.push(run.adapt_stage(&data, &detector, &labels, bank)?);
                let sp = cfg.round_stage(r);
                let dir = round.join(if sp.descriptor { "superpoint" } else { "detector" });
                let rep = run.superpoint_stage(&sp, &data, &labels, Some(&detector), &dir)?;
                detector = rep.weights.clone();
                outcome.superpoint.push(rep);
            }
            outcome.weights = Some(detector);
        }
    }
    finish(out, outcome, progress)
}

fn finish(out: &Path, outcome: TrainOutcome, progress: &dyn Progress) -> Result<TrainOutcome> {
    atomic_file::write_bytes(&out.join("result.json"), &serde_json::to_vec_pretty(&outcome)?)?;
    if let Some(w) = &outcome.weights {
        progress.note(&format!("weights: {}", w.display()));
    }
    Ok(outcome)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `--stage magicpoint` reads no training images: its `run.json` has no data summary, and the
    /// stage trains and writes its weights.
    #[test]
    fn the_magicpoint_stage_alone_needs_no_training_images() {
        let dir = tempfile::tempdir().unwrap();
        let overrides = r#"{"magicpoint": {"steps": 2, "batch": 1, "checkpoint_every": 1, "threads": 1,
            "data": {"height": 32, "width": 32}, "eval": {"count": 2, "baselines": []}}}"#;
        let config = crate::config::PipelineConfig::with_overrides(Preset::Demo, overrides, "t").unwrap();
        let req = TrainRequest {
            stage: Stage::Magicpoint,
            config,
            folder: ImageFolder { every: 1, ..Default::default() },
            out: dir.path().join("run"),
            resume: false,
            device: DeviceChoice::Cpu,
            magicpoint: None,
            weights: None,
            labels: None,
            skip_bad: false,
            quiet: true,
            command: vec![],
        };
        let outcome = train(&req, &progress::Hidden).unwrap();
        assert!(outcome.weights.unwrap().is_file());
        let run: serde_json::Value =
            serde_json::from_slice(&std::fs::read(dir.path().join("run/run.json")).unwrap()).unwrap();
        assert!(run["data"]["summary"].is_null(), "{}", run["data"]);
        assert_eq!(run["stage"], "magicpoint");
    }
}
