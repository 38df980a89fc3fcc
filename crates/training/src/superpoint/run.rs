//! The SuperPoint stage: pairs from the background data thread through the one training loop
//! ([`crate::steps`]: [`Trainer`]'s detector loss on both images and descriptor loss through the
//! mapping, backward, its Adam, whose state every checkpoint saves), a JSON-lines log with periodic
//! validation, progress, atomic checkpoints and exact resume: batch `s` depends only on `(seed, s)`
//! and the checkpoint holds the weights (batch-norm statistics included) and both Adam moments, so a
//! resumed run repeats an uninterrupted one step for step.
//!
//! Run directory: `config.json` (what the run depends on), `log.jsonl`, `checkpoints/`,
//! `superpoint.safetensors`, `loss_curve.png`, `report.json`.

use super::batch::batch_tensors;
use super::config::SuperPointConfig;
use super::images::TrainImage;
use super::pairs::{step_pairs, Warper};
use super::validate::{ValidationScores, Validator};
use crate::checkpoint;
use crate::data::Prefetch;
use crate::log::{self, LogWriter, Stepped};
use crate::run::RunOptions;
use crate::skeleton;
use crate::steps::{run_steps, StepDone, Steps};
use anyhow::{bail, ensure, Context, Result};
use fisheye_camera::FisheyeCamera;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;
use superpoint_net::arch::{Arch, Layout};
use superpoint_net::loss::LabelTies;
use superpoint_net::tch::{self, Device};
use superpoint_net::{LayoutChoice, SuperPointNet, TrainBatch, Trainer};
use warp_lut::{Fnv64, Mask};

/// What one SuperPoint training needs besides its configuration.
pub struct SuperPointJob {
    pub config: SuperPointConfig,
    /// Training images at `config.size`, with their labels.
    pub images: Vec<TrainImage>,
    /// Fisheye mode: the camera of the `config.size`-square training images.
    pub camera: Option<FisheyeCamera>,
    /// The detector that made the labels (used when `config.init_from_detector`).
    pub detector: Option<PathBuf>,
    /// Held-out validation (skipped when `None`).
    pub validator: Option<Validator>,
    /// Frames padded to a square (`SquareFraming::Pad`): the camera frame's pixels at `config.size`
    /// (`datasets::robotcar::frame_region`); no loss term looks at the padding. `None`: the whole image.
    pub frame: Option<Mask>,
    pub device: Device,
}

/// What a run depends on besides its config: stored in every checkpoint, compared on resume.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunIdentity {
    pub config: SuperPointConfig,
    /// FNV-1a of every training image's name, pixels and label keypoints, in order (hex).
    pub data_fingerprint: String,
    pub images: usize,
    /// Architecture trained.
    pub arch: Arch,
}

/// One line of `log.jsonl`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StepRecord {
    /// 0-based step index.
    pub step: u64,
    /// `L_det + L_det′ + λ·L_desc` of the step's batch (before the update).
    pub loss: f64,
    pub det_a: f64,
    pub det_b: f64,
    /// `L_desc` before the weight `λ`.
    pub desc: f64,
    /// Seconds of the whole step (waiting for data included).
    pub step_seconds: f64,
    /// Seconds spent waiting for the data thread.
    pub data_wait_seconds: f64,
    /// Validation after this step (every `validation.every` steps and after the last).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub validation: Option<ValidationScores>,
}

impl Stepped for StepRecord {
    fn step(&self) -> u64 {
        self.step
    }
}

/// What a finished run reports (also `report.json`).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct SuperPointReport {
    pub mode: String,
    /// The compute precision the run used.
    pub precision: superpoint_net::Precision,
    pub steps: u64,
    pub batch: usize,
    pub size: u32,
    pub images: usize,
    pub final_loss: f64,
    /// Mean loss of the last 10 % of the steps.
    pub final_loss_mean: f64,
    /// Network images per second of the train step alone (2 per pair; waiting excluded), this session.
    pub train_images_per_s: f64,
    /// Fraction of step time spent waiting for data, this session.
    pub data_wait_fraction: f64,
    pub wall_seconds: f64,
    pub validation: Option<ValidationScores>,
    /// The final weights.
    pub weights: PathBuf,
}

/// Fingerprint of the training set (names, pixels, labels).
pub fn data_fingerprint(images: &[TrainImage]) -> String {
    let mut h = Fnv64::default();
    for im in images {
        h.bytes(im.name.as_bytes()).u64(im.image.width() as u64).u64(im.image.height() as u64);
        h.bytes(im.image.as_raw()).u64(im.keypoints.len() as u64);
        for p in &im.keypoints {
            h.f64(p[0] as f64).f64(p[1] as f64);
        }
    }
    format!("{:016x}", h.finish())
}

/// The architecture trained: rpautrat's layout, or the detector's layout and logits batch-norm when
/// starting from it — with a descriptor head unless the run trains the detector only.
fn initial_arch(cfg: &SuperPointConfig, detector: Option<&Path>) -> Result<Arch> {
    if !cfg.init_from_detector {
        return Ok(Arch { logits_bn: cfg.logits_bn, ..Arch::superpoint(Layout::Rpautrat) });
    }
    let path = detector.context("init_from_detector needs the detector's weights")?;
    let tensors = superpoint_net::weights::read_safetensors(path)?;
    let arch = superpoint_net::weights::resolve_arch(&tensors, LayoutChoice::Auto, path)?;
    Ok(Arch { descriptor: cfg.descriptor, ..arch })
}

/// The network: fresh (seeded with `cfg.seed`), then, with `init_from_detector`, every variable the
/// detector has (encoder and detector head) copied from it.
fn initial_net(
    cfg: &SuperPointConfig,
    arch: Arch,
    detector: Option<&Path>,
    device: Device,
) -> Result<SuperPointNet> {
    tch::manual_seed(cfg.seed as i64);
    let net = SuperPointNet::new(arch, device);
    if !cfg.init_from_detector {
        return Ok(net);
    }
    let path = detector.context("init_from_detector needs the detector's weights")?;
    let det = SuperPointNet::load(path, LayoutChoice::Auto, device)?;
    let from = det.vs.variables();
    tch::no_grad(|| {
        for (name, var) in net.vs.variables() {
            if let Some(src) = from.get(&name).filter(|s| s.size() == var.size()) {
                var.shallow_clone().copy_(src);
            }
        }
    });
    Ok(net)
}

/// `validation.csv` (step, repeatability and M_c of both subsets, when the run validated) and
/// `loss_curve.png` (the loss, with the same four validation series beside it) from the log of
/// `run`; `title` heads the figure.
pub fn write_curves(run: &Path, title: &str, records: &[StepRecord]) -> Result<skeleton::LossSummary> {
    let vals: Vec<(u64, &ValidationScores)> =
        records.iter().filter_map(|r| r.validation.as_ref().map(|v| (r.step + 1, v))).collect();
    type Column = (&'static str, fn(&ValidationScores) -> Option<f64>);
    let columns: [Column; 4] = [
        ("repeatability_illumination", |v| v.repeatability_illumination),
        ("repeatability_viewpoint", |v| v.repeatability_viewpoint),
        ("matching_score_illumination", |v| v.matching_score_illumination),
        ("matching_score_viewpoint", |v| v.matching_score_viewpoint),
    ];
    if !vals.is_empty() {
        let names: Vec<&str> = columns.iter().map(|c| c.0).collect();
        let mut csv = format!("step,{}\n", names.join(","));
        for (s, v) in &vals {
            let cells: Vec<String> =
                columns.iter().map(|c| c.1(v).map(|x| format!("{x:.6}")).unwrap_or_default()).collect();
            csv.push_str(&format!("{s},{}\n", cells.join(",")));
        }
        atomic_file::write_bytes(&run.join("validation.csv"), csv.as_bytes())?;
    }
    let legend =
        ["repeatability, illumination", "repeatability, viewpoint", "M_c, illumination", "M_c, viewpoint"];
    let series: Vec<figures::Series> = columns
        .iter()
        .zip(legend)
        .map(|(c, name)| figures::Series {
            name: name.to_string(),
            points: vals.iter().filter_map(|(s, v)| c.1(v).map(|x| (*s, x))).collect(),
        })
        .collect();
    let steps: Vec<u64> = records.iter().map(|r| r.step).collect();
    let losses: Vec<f64> = records.iter().map(|r| r.loss).collect();
    skeleton::loss_curve(run, title, &steps, &losses, &series)
}

/// Train (or with `opts.resume` continue) the SuperPoint stage in `run`.
pub fn train_superpoint(job: SuperPointJob, run: &Path, opts: RunOptions) -> Result<SuperPointReport> {
    job.config.validate()?;
    // the run records the precision `auto` resolved to, so a resume elsewhere computes the same
    let precision = job.config.precision.resolve(job.device)?;
    let cfg = SuperPointConfig { precision: precision.into(), ..job.config.clone() };
    if job.images.is_empty() {
        bail!("no training images");
    }
    let state = checkpoint::read_state_as::<RunIdentity>(run)?;
    let identity = RunIdentity {
        config: cfg.clone(),
        data_fingerprint: data_fingerprint(&job.images),
        images: job.images.len(),
        arch: initial_arch(&cfg, job.detector.as_deref())?,
    };
    let same = |s: &checkpoint::State<RunIdentity>| {
        let mut same = identity.clone();
        same.config = s.config.config.clone();
        same == s.config && cfg.continues(&s.config.config, s.step)
    };
    skeleton::check_resume(
        run,
        state.as_ref(),
        opts,
        same,
        "the configuration or training data differ (or the learning rate of steps already taken)",
    )?;
    if let Some(s) = state.as_ref().filter(|s| opts.resume && s.step > cfg.steps) {
        bail!(
            "{}: the checkpoint is at step {}, past the budget of {} steps",
            run.display(),
            s.step,
            cfg.steps
        );
    }
    skeleton::start_run(run, &identity, cfg.threads)?;
    let device = job.device;
    let log_path = run.join("log.jsonl");
    let (trainer, start) = match &state {
        Some(s) if opts.resume => {
            let (net, adam) = checkpoint::load(run, s, device, cfg.lr)?;
            log::truncate_as::<StepRecord>(&log_path, s.step)?;
            (Trainer::with_adam(net, adam, cfg.loss), s.step)
        }
        _ => {
            let net = initial_net(&cfg, identity.arch, job.detector.as_deref(), device)?;
            log::truncate_as::<StepRecord>(&log_path, 0)?;
            (Trainer::new(net, cfg.lr, cfg.loss), 0)
        }
    };
    let trainer = if cfg.channels_last { trainer.with_channels_last() } else { trainer };
    let mut trainer = trainer.with_precision(precision);
    let t0 = Instant::now();
    let mut writer = LogWriter::open(&log_path)?;
    let (mut train_s, mut wait_s, mut n_steps) = (0.0f64, 0.0f64, 0u64);
    let mut last_validation = None;
    if start < cfg.steps {
        let warper = Arc::new(Warper::new(&cfg, job.camera.as_ref())?);
        let images = Arc::new(job.images);
        if let Some(f) = &job.frame {
            ensure!(
                f.size() == [cfg.size, cfg.size],
                "the frame region is {:?}, the images {}²",
                f.size(),
                cfg.size
            );
        }
        let frame = Arc::new(job.frame);
        let producer = {
            let (cfg, warper, images, frame) = (cfg.clone(), warper.clone(), images.clone(), frame.clone());
            Prefetch::start(start, cfg.steps, cfg.prefetch, move |step| {
                // rpautrat's random label ties, drawn from (seed, step) so that a resumed run repeats them
                let ties = if cfg.loss.random_label_ties {
                    LabelTies::Random { seed: warp_lut::derive_seed(cfg.seed ^ 0x7165_7469_6573, 2 * step) }
                } else {
                    LabelTies::First
                };
                Ok(batch_tensors(
                    &step_pairs(&images, &warper, &cfg, (*frame).as_ref(), step)?,
                    cfg.size,
                    ties,
                    cfg.descriptor,
                ))
            })
        };
        let mut pairs = |_step: u64| -> Result<(TrainBatch, ())> { Ok((producer.next()?, ())) };
        let spec = Steps {
            run,
            start,
            steps: cfg.steps,
            checkpoint_every: cfg.checkpoint_every,
            identity: &identity,
            label: if cfg.descriptor { "superpoint" } else { "detector" },
        };
        let progress = opts.progress;
        run_steps(
            &mut trainer,
            &mut pairs,
            &spec,
            |step| cfg.lr_at(step),
            progress,
            |s: StepDone<'_, ()>| {
                let (step, v, wait) = (s.step, s.losses, s.data_wait_seconds);
                train_s += s.step_seconds - wait;
                wait_s += wait;
                n_steps += 1;
                let every = cfg.validation.every;
                let validation = match &job.validator {
                    Some(val) if !val.is_empty() && ((every > 0 && (step + 1) % every == 0) || s.last) => {
                        Some(val.run(&s.trainer.net)?)
                    }
                    _ => None,
                };
                if let Some(val) = &validation {
                    let f = |x: Option<f64>| x.map_or("–".to_string(), |x| format!("{x:.3}"));
                    progress.note(&format!(
                    "step {}: held-out repeatability illum. {} viewp. {}, M_c illum. {} viewp. {} ({} pairs)",
                    step + 1,
                    f(val.repeatability_illumination),
                    f(val.repeatability_viewpoint),
                    f(val.matching_score_illumination),
                    f(val.matching_score_viewpoint),
                    val.pairs
                ));
                    last_validation = validation.clone();
                }
                writer.append_as(&StepRecord {
                    step,
                    loss: v.total,
                    det_a: v.det_a,
                    det_b: v.det_b,
                    desc: v.desc,
                    step_seconds: s.step_seconds,
                    data_wait_seconds: wait,
                    validation,
                })?;
                // the descriptor term as it enters the loss (λ_d and the hinge weighting applied)
                Ok(format!(
                    "loss {:.4} (det {:.3}/{:.3}, weighted desc {:.3})",
                    v.total,
                    v.det_a,
                    v.det_b,
                    v.total - v.det_a - v.det_b
                ))
            },
        )?;
    }
    let weights = run.join(cfg.weights_name());
    trainer.net.save(&weights)?;
    let records: Vec<StepRecord> = log::read_as(&log_path)?;
    let summary = write_curves(run, &cfg.figure_title(), &records)?;
    let pairs = (n_steps as usize * cfg.batch) as f64;
    let report = SuperPointReport {
        mode: cfg.mode.as_str().into(),
        precision,
        steps: cfg.steps,
        batch: cfg.batch,
        size: cfg.size,
        images: identity.images,
        final_loss: summary.final_loss,
        final_loss_mean: summary.final_loss_mean,
        train_images_per_s: if train_s > 0.0 { 2.0 * pairs / train_s } else { 0.0 },
        data_wait_fraction: if train_s + wait_s > 0.0 { wait_s / (train_s + wait_s) } else { 0.0 },
        wall_seconds: t0.elapsed().as_secs_f64(),
        validation: last_validation.or_else(|| records.iter().rev().find_map(|r| r.validation.clone())),
        weights,
    };
    atomic_file::write_bytes(&run.join("report.json"), &serde_json::to_vec_pretty(&report)?)?;
    Ok(report)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::superpoint::config::{LrMilestone, ValidationConfig, WarpMode};
    use image::GrayImage;

    fn images(side: u32, n: usize) -> Vec<TrainImage> {
        (0..n)
            .map(|k| TrainImage {
                name: format!("{k}"),
                image: GrayImage::from_fn(side, side, |x, y| {
                    image::Luma([(((x / 4 + y / 4 + k as u32) % 2) * 150 + 50) as u8])
                }),
                keypoints: (0..6)
                    .map(|i| [(4 * i + k) as f32 % side as f32, (7 * i) as f32 % side as f32])
                    .collect(),
            })
            .collect()
    }

    fn job(mode: WarpMode, steps: u64) -> SuperPointJob {
        let side = 32;
        let camera = FisheyeCamera::new(&[30.0, 0.0, -1.0, 0.0], [15.5, 15.5], 1.0, [side, side]).unwrap();
        let config = SuperPointConfig {
            mode,
            size: side,
            steps,
            batch: 2,
            checkpoint_every: 2,
            bank_warps: 8,
            threads: 1,
            validation: ValidationConfig { every: 0, ..Default::default() },
            ..Default::default()
        };
        SuperPointJob {
            config,
            images: images(side, 3),
            camera: Some(camera),
            detector: None,
            validator: None,
            frame: None,
            device: Device::Cpu,
        }
    }

    fn losses(run: &Path) -> Vec<(u64, f64, f64, f64, f64)> {
        let r: Vec<StepRecord> = log::read_as(&run.join("log.jsonl")).unwrap();
        r.iter().map(|r| (r.step, r.loss, r.det_a, r.det_b, r.desc)).collect()
    }

    /// libtorch's random generator is global: tests that seed and initialise networks run one at a
    /// time, or one test's initialisation draws from the other's seed.
    static TORCH_RNG: std::sync::Mutex<()> = std::sync::Mutex::new(());

    #[test]
    fn resumed_runs_repeat_the_uninterrupted_loss_curve() {
        let _rng = TORCH_RNG.lock().unwrap_or_else(|e| e.into_inner());
        let d = tempfile::tempdir().unwrap();
        let opts = RunOptions::default();
        for mode in [WarpMode::Fisheye, WarpMode::Homographic] {
            let full = d.path().join(format!("{mode:?}-full"));
            let report = train_superpoint(job(mode, 5), &full, opts).unwrap();
            assert_eq!(report.steps, 5);
            let part = d.path().join(format!("{mode:?}-part"));
            train_superpoint(job(mode, 3), &part, opts).unwrap();
            // a run directory is never silently overwritten
            assert!(train_superpoint(job(mode, 5), &part, opts).is_err());
            train_superpoint(job(mode, 5), &part, RunOptions { resume: true, ..Default::default() }).unwrap();
            let (a, b) = (losses(&full), losses(&part));
            assert_eq!(a.len(), 5);
            assert_eq!(a, b, "{mode:?}: resumed loss curve differs");
            assert!(a.iter().all(|r| r.4 > 0.0), "descriptor loss is computed");
            assert!(!full.join("validation.csv").exists(), "no validation, no curve");
            // the final weights are the same
            let wa = superpoint_net::weights::read_safetensors(&full.join("superpoint.safetensors")).unwrap();
            let wb = superpoint_net::weights::read_safetensors(&part.join("superpoint.safetensors")).unwrap();
            assert!(wa.iter().all(|(k, v)| v.equal(&wb[k])), "{mode:?}: final weights differ");
            // different data is refused on resume
            let mut other = job(mode, 6);
            other.images.pop();
            let err = train_superpoint(other, &part, RunOptions { resume: true, ..Default::default() })
                .unwrap_err();
            assert!(err.to_string().contains("differ"), "{err}");
        }
    }

    #[test]
    fn a_learning_rate_decay_added_on_resume_changes_only_the_steps_after_the_checkpoint() {
        let _rng = TORCH_RNG.lock().unwrap_or_else(|e| e.into_inner());
        let d = tempfile::tempdir().unwrap();
        let (fresh, resume) = (RunOptions::default(), RunOptions { resume: true, ..Default::default() });
        let mode = WarpMode::Homographic;
        let constant = d.path().join("constant");
        train_superpoint(job(mode, 6), &constant, fresh).unwrap();
        let decay = |j: SuperPointJob| {
            let mut j = j;
            j.config.lr_schedule = vec![LrMilestone { from_step: 4, lr: j.config.lr / 100.0 }];
            j
        };
        let part = d.path().join("part");
        train_superpoint(job(mode, 4), &part, fresh).unwrap();
        // a checkpoint after 4 steps: a decay from step 3 would rewrite a step taken, and is refused
        let mut early = decay(job(mode, 6));
        early.config.lr_schedule[0].from_step = 3;
        let err = train_superpoint(early, &part, resume).unwrap_err().to_string();
        assert!(err.contains("learning rate"), "{err}");
        // a budget below the steps taken is refused
        let err = train_superpoint(job(mode, 3), &part, resume).unwrap_err().to_string();
        assert!(err.contains("past the budget"), "{err}");
        train_superpoint(decay(job(mode, 6)), &part, resume).unwrap();
        let (a, b) = (losses(&constant), losses(&part));
        assert_eq!(a[..5], b[..5], "the steps before the decay are those of the constant run");
        // step 4's update used the decayed rate: the loss of step 5 differs
        assert_ne!(a[5], b[5]);
        // the decayed run in one go is the same run
        let whole = d.path().join("whole");
        train_superpoint(decay(job(mode, 6)), &whole, fresh).unwrap();
        assert_eq!(losses(&whole), b);
    }

    #[test]
    fn detector_only_rounds_train_the_labelling_detectors_architecture() {
        let _rng = TORCH_RNG.lock().unwrap_or_else(|e| e.into_inner());
        let d = tempfile::tempdir().unwrap();
        let detector = d.path().join("magicpoint.safetensors");
        tch::manual_seed(3);
        let mp = SuperPointNet::new(Arch::magicpoint(Layout::Rpautrat), Device::Cpu);
        mp.save(&detector).unwrap();
        let opts = RunOptions::default();
        for mode in [WarpMode::Fisheye, WarpMode::Homographic] {
            let mut j = job(mode, 3);
            j.config.descriptor = false;
            // the architecture comes from the labelling detector: it is required
            assert!(j.config.validate().is_err());
            j.config.init_from_detector = true;
            j.detector = Some(detector.clone());
            let run = d.path().join(format!("{mode:?}-det"));
            let report = train_superpoint(j, &run, opts).unwrap();
            assert_eq!(report.weights, run.join("detector.safetensors"));
            let net = SuperPointNet::load(&report.weights, LayoutChoice::Auto, Device::Cpu).unwrap();
            assert!(!net.arch.descriptor, "{mode:?}: no descriptor head");
            let l = losses(&run);
            assert_eq!(l.len(), 3);
            // both images of the pair are trained on, and no descriptor loss is computed
            assert!(l.iter().all(|r| r.2 > 0.0 && r.3 > 0.0 && r.4 == 0.0), "{mode:?}: {l:?}");
            assert!(
                l.iter().all(|r| (r.1 - r.2 - r.3).abs() < 1e-5 * r.1),
                "{mode:?}: total = det_a + det_b"
            );
            // the encoder started from the detector: its first convolution moved only a little
            let first = "backbone.0.0.conv.weight";
            let a = superpoint_net::weights::read_safetensors(&detector).unwrap();
            let b = superpoint_net::weights::read_safetensors(&report.weights).unwrap();
            let change = (&a[first] - &b[first]).abs().max().double_value(&[]);
            assert!(change > 0.0 && change < 0.05, "{mode:?}: conv1a changed by {change}");
        }
    }
}
