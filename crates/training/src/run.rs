//! The MagicPoint stage: batches from the background generator through the one training loop
//! ([`crate::steps`]: `superpoint_net::Trainer`'s detector loss of image A, backward, Adam); a
//! JSON-lines log, progress, atomic checkpoints, exact resume, and at the end the final weights,
//! the loss curve and the held-out evaluation.
//!
//! Run directory: `config.json`, `log.jsonl`, `checkpoints/`, `magicpoint.safetensors`,
//! `loss_curve.png`, `eval.json` + `eval.md` (AP table), `report.json`.

use crate::checkpoint;
use crate::config::TrainConfig;
use crate::data::{shapes_producer, tensors};
use crate::eval::{evaluate, MethodResult};
use crate::log::{self, LogRecord, LogWriter};
use crate::skeleton;
use crate::steps::{run_steps, StepDone, Steps};
use anyhow::Result;
use keypoints::Detector;
use progress::Progress;
use serde::Serialize;
use std::path::Path;
use std::time::Instant;
use superpoint_net::arch::{Arch, Layout};
use superpoint_net::tch;
use superpoint_net::train::DetTargets;
use superpoint_net::{InferenceNet, LossConfig, SuperPointDetector, SuperPointNet, TrainBatch, Trainer};

/// `loss_curve.png` of the MagicPoint run in `run` from its log `records`, and the loss summary.
pub(crate) fn write_curve(run: &Path, records: &[LogRecord]) -> Result<skeleton::LossSummary> {
    let steps: Vec<u64> = records.iter().map(|r| r.step).collect();
    let losses: Vec<f64> = records.iter().map(|r| r.loss).collect();
    skeleton::loss_curve(run, "MagicPoint on synthetic shapes", &steps, &losses, &[])
}

/// What a finished run reports (also written to `report.json`).
#[derive(Clone, Debug, Serialize)]
pub struct Report {
    pub steps: u64,
    pub batch: usize,
    pub size_hw: [usize; 2],
    /// The compute precision the run used.
    pub precision: superpoint_net::Precision,
    pub final_loss: f64,
    /// Mean loss of the last 10 % of the steps.
    pub final_loss_mean: f64,
    /// Images per second of the train step alone (waiting for data excluded), over the whole log.
    pub train_images_per_s: f64,
    /// Images per second of the generator on its own thread, over the whole log.
    pub generator_images_per_s: f64,
    /// Fraction of step time spent waiting for data, over the whole log.
    pub data_wait_fraction: f64,
    pub wall_seconds: f64,
    pub eval: Option<Vec<MethodResult>>,
}

/// Makes the classical detector of a name in `EvalConfig::baselines` (the caller's choice of
/// implementation, e.g. `cv_baselines::baseline`, so that this crate does not link OpenCV).
pub type Baselines<'a> = &'a dyn Fn(&str) -> Result<Box<dyn Detector>>;

/// Options of one invocation.
#[derive(Clone, Copy)]
pub struct RunOptions<'a> {
    /// Continue from the run directory's checkpoint.
    pub resume: bool,
    /// Where the stage's progress goes: one phase of its steps, the loss as its status, the
    /// validation scores as notes.
    pub progress: &'a dyn Progress,
}

impl Default for RunOptions<'_> {
    /// A fresh run that shows nothing.
    fn default() -> Self {
        RunOptions { resume: false, progress: &progress::Hidden }
    }
}

/// Train (or continue training) MagicPoint in `run`; `baselines` makes the detectors the final
/// evaluation compares with.
pub fn train(cfg: &TrainConfig, run: &Path, opts: RunOptions, baselines: Baselines) -> Result<Report> {
    cfg.validate()?;
    let device = cfg.device.resolve()?;
    // the run records the precision `auto` resolved to, so a resume elsewhere computes the same
    let precision = cfg.precision.resolve(device)?;
    let cfg = &TrainConfig { precision: precision.into(), ..cfg.clone() };
    let state = checkpoint::read_state(run)?;
    let same = |s: &checkpoint::State| TrainConfig { steps: s.config.steps, ..cfg.clone() } == s.config;
    skeleton::check_resume(run, state.as_ref(), opts, same, "the configuration differs")?;
    let cfg = cfg.clone();
    skeleton::start_run(run, &cfg, cfg.threads)?;
    let log_path = run.join("log.jsonl");
    // the detector loss of image A has no descriptor term: the loss configuration is not used
    let loss = LossConfig::default();
    let (trainer, start) = match &state {
        Some(s) if opts.resume => {
            let (net, adam) = checkpoint::load(run, s, device, cfg.lr)?;
            log::truncate(&log_path, s.step)?;
            (Trainer::with_adam(net, adam, loss), s.step)
        }
        _ => {
            tch::manual_seed(cfg.seed as i64);
            let arch = Arch { logits_bn: cfg.logits_bn, ..Arch::magicpoint(Layout::Rpautrat) };
            let net = SuperPointNet::new(arch, device);
            log::truncate(&log_path, 0)?;
            (Trainer::new(net, cfg.lr, loss), 0)
        }
    };
    // channels-last kernels and input: the convolutions run in NHWC (markedly faster on CPU);
    // values, names and saved files are unchanged
    let trainer = if cfg.channels_last { trainer.with_channels_last() } else { trainer };
    let mut trainer = trainer.with_precision(precision);
    let t0 = Instant::now();
    let mut writer = LogWriter::open(&log_path)?;
    if start < cfg.steps {
        let producer = shapes_producer(cfg.data.clone(), cfg.seed, cfg.batch, start, cfg.steps, cfg.prefetch);
        let mut shapes = |step: u64| -> Result<(TrainBatch, f64)> {
            let batch = producer.next()?;
            debug_assert_eq!(batch.step, step);
            let (image, labels, valid) = tensors(&batch);
            let a = DetTargets { image, labels, valid };
            Ok((TrainBatch { a, b: None, positive: None, pair_mask: None }, batch.gen_seconds))
        };
        let spec = Steps {
            run,
            start,
            steps: cfg.steps,
            checkpoint_every: cfg.checkpoint_every,
            identity: &cfg,
            label: "magicpoint",
        };
        run_steps(
            &mut trainer,
            &mut shapes,
            &spec,
            |_| cfg.lr,
            opts.progress,
            |s: StepDone<'_, f64>| {
                writer.append(&LogRecord {
                    step: s.step,
                    loss: s.losses.total,
                    step_seconds: s.step_seconds,
                    data_wait_seconds: s.data_wait_seconds,
                    gen_seconds: s.extra,
                })?;
                Ok(format!("loss {:.4}", s.losses.total))
            },
        )?;
    }
    finish(&cfg, run, &mut trainer.net, t0, baselines)
}

fn finish(
    cfg: &TrainConfig,
    run: &Path,
    net: &mut SuperPointNet,
    t0: Instant,
    baselines: Baselines,
) -> Result<Report> {
    net.save(&run.join("magicpoint.safetensors"))?;
    let records = log::read(&run.join("log.jsonl"))?;
    let summary = write_curve(run, &records)?;
    let eval = if cfg.eval.enable { Some(run_eval(cfg, net, baselines)?) } else { None };
    if let Some(e) = &eval {
        atomic_file::write_bytes(&run.join("eval.json"), &serde_json::to_vec_pretty(e)?)?;
        atomic_file::write_bytes(&run.join("eval.md"), crate::eval::markdown_table(e).as_bytes())?;
    }
    let imgs = (records.len() * cfg.batch) as f64;
    let wait_s: f64 = records.iter().map(|r| r.data_wait_seconds).sum();
    let train_s: f64 = records.iter().map(|r| r.step_seconds).sum::<f64>() - wait_s;
    let gen_s: f64 = records.iter().map(|r| r.gen_seconds).sum();
    let report = Report {
        steps: cfg.steps,
        batch: cfg.batch,
        size_hw: [cfg.data.height, cfg.data.width],
        precision: net.precision(),
        final_loss: summary.final_loss,
        final_loss_mean: summary.final_loss_mean,
        train_images_per_s: if train_s > 0.0 { imgs / train_s } else { 0.0 },
        generator_images_per_s: if gen_s > 0.0 { imgs / gen_s } else { 0.0 },
        data_wait_fraction: if train_s + wait_s > 0.0 { wait_s / (train_s + wait_s) } else { 0.0 },
        wall_seconds: t0.elapsed().as_secs_f64(),
        eval,
    };
    atomic_file::write_bytes(&run.join("report.json"), &serde_json::to_vec_pretty(&report)?)?;
    Ok(report)
}

/// MagicPoint (the current network, batch-norm folded) and the configured baselines on the held-out set.
pub fn run_eval(cfg: &TrainConfig, net: &SuperPointNet, baselines: Baselines) -> Result<Vec<MethodResult>> {
    let gen = synthetic_shapes::GeneratorConfig {
        photometric: synthetic_shapes::PhotometricConfig::disabled(),
        homographic: synthetic_shapes::HomographicConfig::disabled(),
        ..cfg.data.clone()
    };
    let samples = synthetic_shapes::generate_range(&gen, cfg.eval.seed, 0..cfg.eval.count)?;
    let mut mp = SuperPointDetector::new("magicpoint", InferenceNet::new(net, true));
    mp.decode.border = 0;
    let e = &cfg.eval;
    let mut out = vec![evaluate(&mp, &samples, e.nms, e.top_k, e.correct_distance)?];
    for name in &e.baselines {
        let d = baselines(name)?;
        out.push(evaluate(d.as_ref(), &samples, e.nms, e.top_k, e.correct_distance)?);
    }
    Ok(out)
}
