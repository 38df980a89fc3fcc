//! The training loop: data from the background generator, forward in training mode, detector loss
//! (superpoint-net), backward, Adam; a JSON-lines log, a progress bar, atomic checkpoints, exact
//! resume, and at the end the final weights, the loss curve and the held-out evaluation.
//!
//! Run directory: `config.json`, `log.jsonl`, `checkpoints/`, `magicpoint.safetensors`,
//! `loss_curve.png`, `eval.json` + `eval.md` (AP table), `report.json`.

use crate::adam::Adam;
use crate::checkpoint;
use crate::config::TrainConfig;
use crate::data::{shapes_producer, tensors};
use crate::eval::{evaluate, MethodResult};
use crate::log::{self, LogRecord, LogWriter};
use crate::skeleton;
use anyhow::{bail, Result};
use keypoints::Detector;
use serde::Serialize;
use std::path::Path;
use std::time::Instant;
use superpoint_net::arch::{Arch, Layout};
use superpoint_net::dense::to_channels_last as channels_last;
use superpoint_net::loss::detector_loss;
use superpoint_net::tch;
use superpoint_net::{InferenceNet, SuperPointDetector, SuperPointNet};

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
#[derive(Clone, Copy, Debug, Default)]
pub struct RunOptions {
    pub resume: bool,
    pub progress: bool,
}

/// Store every 4-D variable (the convolution kernels) in channels-last memory, so the
/// convolutions run in NHWC with the channels-last input (markedly faster on CPU). Values, names
/// and saved files are unchanged.
fn kernels_channels_last(net: &SuperPointNet) {
    tch::no_grad(|| {
        for (_, mut v) in net.vs.variables() {
            if v.dim() == 4 {
                let cl = channels_last(&v);
                v.set_data(&cl);
            }
        }
    });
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
    let (mut net, mut adam, start) = match &state {
        Some(s) if opts.resume => {
            let (net, adam) = checkpoint::load(run, s, device)?;
            if cfg.channels_last {
                kernels_channels_last(&net);
            }
            log::truncate(&log_path, s.step)?;
            (net, adam, s.step)
        }
        _ => {
            tch::manual_seed(cfg.seed as i64);
            let arch = Arch { logits_bn: cfg.logits_bn, ..Arch::magicpoint(Layout::Rpautrat) };
            let net = SuperPointNet::new(arch, device);
            if cfg.channels_last {
                kernels_channels_last(&net);
            }
            let adam = Adam::new(&net, cfg.lr);
            log::truncate(&log_path, 0)?;
            (net, adam, 0)
        }
    };
    net.set_precision(precision);
    let t0 = Instant::now();
    let mut writer = LogWriter::open(&log_path)?;
    let bar = skeleton::progress_bar(opts, cfg.steps, start, "");
    if start < cfg.steps {
        let producer = shapes_producer(cfg.data.clone(), cfg.seed, cfg.batch, start, cfg.steps, cfg.prefetch);
        for step in start..cfg.steps {
            let ts = Instant::now();
            let batch = producer.next()?;
            debug_assert_eq!(batch.step, step);
            let wait = ts.elapsed().as_secs_f64();
            let (images, labels, valid) = tensors(&batch);
            let x = images.to_device(device);
            let x = if cfg.channels_last { channels_last(&x) } else { x };
            let out = net.forward_t(&x, true);
            let loss = detector_loss(&out.logits, &labels.to_device(device), &valid.to_device(device));
            let value = loss.double_value(&[]);
            if !value.is_finite() {
                bail!("step {step}: non-finite loss {value}");
            }
            adam.zero_grad();
            loss.backward();
            adam.step();
            let step_seconds = ts.elapsed().as_secs_f64();
            writer.append(&LogRecord {
                step,
                loss: value,
                step_seconds,
                data_wait_seconds: wait,
                gen_seconds: batch.gen_seconds,
            })?;
            bar.set_message(format!("loss {value:.4}"));
            bar.inc(1);
            if (step + 1) % cfg.checkpoint_every == 0 || step + 1 == cfg.steps {
                checkpoint::save(run, step + 1, &net, &adam, &cfg)?;
            }
        }
    }
    bar.finish();
    finish(&cfg, run, &mut net, t0, baselines)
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
