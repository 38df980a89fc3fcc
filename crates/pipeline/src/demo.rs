//! The demo sequence: the whole project on the embedded sample data — the pipeline with the demo
//! preset in both modes (fisheye → FisheyeSuperPoint, homographic → the SuperPoint baseline; the
//! MagicPoint of the first run labels both), then both benchmarks comparing them with the classical
//! methods and, where `data/` has them, the shipped FisheyeSuperPoint and SuperPoint (the demo's
//! own networks are `fisheye-superpoint-demo` and `superpoint-demo` in the reports). Layout of
//! `out`: `fisheye/` and `homographic/` (training runs), `eval-robotcar/`, `bench-hpatches/`
//! (reports), `demo.json` (where everything is, wall times).

use crate::config::{Preset, WarpMode};
use crate::shipped::ShippedModel;
use crate::train_run::{pipeline_config, train, ImageFolder, Stage, TrainOutcome, TrainRequest};
use anyhow::{Context, Result};
use benchmarks::{
    BenchReport, Execution, FisheyeSource, HpatchesData, HpatchesProtocol, MethodOptions, Methods, Progress,
    RobotcarData, RobotcarInputs, RobotcarProtocol,
};
use serde_json::json;
use std::path::{Path, PathBuf};
use std::time::Instant;
use superpoint_net::ComputeChoice;

/// One demo run.
#[derive(Clone, Debug)]
pub struct DemoConfig {
    /// Output folder (training runs and reports).
    pub out: PathBuf,
    /// JSON overrides of the demo preset.
    pub overrides: Option<PathBuf>,
    /// MagicPoint weights to label with (`None`: MagicPoint is trained first).
    pub magicpoint: Option<PathBuf>,
    /// Continue an interrupted demo in `out`.
    pub resume: bool,
    /// Device and precision of every network (training, adaptation, evaluation).
    pub compute: ComputeChoice,
    /// No progress bars in the training stages.
    pub quiet: bool,
    /// The command line, recorded in the training runs.
    pub command: Vec<String>,
}

/// What a finished demo produced.
pub struct DemoOutcome {
    pub fisheye_weights: PathBuf,
    pub homographic_weights: PathBuf,
    /// The report folders and their reports.
    pub robotcar: (PathBuf, BenchReport),
    pub hpatches: (PathBuf, BenchReport),
    pub seconds: f64,
}

fn request(
    cfg: &DemoConfig,
    mode: WarpMode,
    out: PathBuf,
    magicpoint: Option<PathBuf>,
) -> Result<TrainRequest> {
    Ok(TrainRequest {
        stage: Stage::All,
        config: pipeline_config(
            Preset::Demo,
            cfg.overrides.as_deref(),
            Some(mode),
            cfg.compute.device,
            Some(cfg.compute.precision),
        )?,
        folder: ImageFolder { every: 1, demo_set: true, ..Default::default() },
        // a stage the interrupted demo had not started yet begins afresh
        resume: cfg.resume && out.join("run.json").is_file(),
        out,
        device: cfg.compute.device,
        magicpoint,
        weights: None,
        labels: None,
        skip_bad: false,
        quiet: cfg.quiet,
        command: cfg.command.clone(),
    })
}

fn weights(outcome: &TrainOutcome, what: &str) -> Result<PathBuf> {
    outcome.weights.clone().with_context(|| format!("the {what} run produced no weights"))
}

/// Run the demo; `progress` receives every stage's notes and the benchmarks' phases.
pub fn demo(cfg: &DemoConfig, progress: &dyn Progress) -> Result<DemoOutcome> {
    let t0 = Instant::now();
    let out = &cfg.out;
    atomic_file::create_folder(out)?;
    let mut times = serde_json::Map::new();
    let mut lap = |name: &str, t: Instant| {
        times.insert(name.into(), json!(t.elapsed().as_secs_f64()));
    };

    let t = Instant::now();
    progress.note("== 1/4 train FisheyeSuperPoint (fisheye mode)");
    let fish =
        train(&request(cfg, WarpMode::Fisheye, out.join("fisheye"), cfg.magicpoint.clone())?, progress)?;
    lap("train_fisheye_s", t);
    let t = Instant::now();
    progress.note("== 2/4 train the SuperPoint baseline (homographic mode, same MagicPoint)");
    let homo = train(
        &request(cfg, WarpMode::Homographic, out.join("homographic"), fish.magicpoint.clone())?,
        progress,
    )?;
    lap("train_homographic_s", t);
    let (fw, hw) = (weights(&fish, "fisheye")?, weights(&homo, "homographic")?);
    let shipped = shipped_methods();
    if shipped.is_empty() {
        progress
            .note("no shipped FisheyeSuperPoint / SuperPoint weights in data/: comparing the demo runs only");
    }
    let specs: Vec<String> = ["fast", "harris", "shi", "sift", "orb"]
        .iter()
        .map(|s| s.to_string())
        .chain([
            format!("fisheye-superpoint-demo={}", fw.display()),
            format!("superpoint-demo={}", hw.display()),
        ])
        // the shipped networks by their method names: the same resolver as `--methods`
        .chain(shipped.iter().map(|(name, _)| name.to_string()))
        .collect();
    let exec = Execution { jobs: None, progress };

    let t = Instant::now();
    progress.note("== 3/4 eval-robotcar");
    let robotcar = out.join("eval-robotcar");
    let protocol = RobotcarProtocol::default();
    let test = datasets::fisheye_set::ensure_demo()?.test;
    let inputs = RobotcarInputs {
        source: FisheyeSource::Robotcar {
            images: test.images.clone(),
            models: test.models.clone().context("--robotcar needs --models")?,
            camera: datasets::samples::robotcar_set::CAMERA_NAME.into(),
        },
        test_bank: None,
        train_bank: Some(out.join("fisheye").join("train_bank.json")),
        export_pairs: None,
        mask: None,
        framing: Default::default(),
    };
    let data = RobotcarData::open(&inputs, &protocol)?;
    let methods = Methods::parse(&specs, MethodOptions { compute: cfg.compute, ..Default::default() })?;
    let mut rc_report = benchmarks::eval_robotcar(&protocol, &methods, &data, &exec)?;
    add_comparisons(&mut rc_report, &shipped)?;
    publish(&rc_report, &robotcar, progress)?;
    lap("eval_robotcar_s", t);
    let t = Instant::now();
    progress.note("== 4/4 bench-hpatches");
    let hpatches = out.join("bench-hpatches");
    let protocol = HpatchesProtocol::default();
    let data = HpatchesData::open(None, None, protocol.seed, progress)?;
    let methods = Methods::parse(&specs, MethodOptions { compute: cfg.compute, ..Default::default() })?;
    let mut hp_report = benchmarks::bench_hpatches(&protocol, &methods, &data, &exec)?;
    add_comparisons(&mut hp_report, &shipped)?;
    publish(&hp_report, &hpatches, progress)?;
    lap("bench_hpatches_s", t);
    times.insert("total_s".into(), json!(t0.elapsed().as_secs_f64()));
    let summary = json!({
        "fisheye_superpoint_demo": fw,
        "superpoint_demo": hw,
        "shipped": shipped.iter().map(|(n, w)| json!({"name": n, "weights": w})).collect::<Vec<_>>(),
        "magicpoint": fish.magicpoint,
        "training_runs": [out.join("fisheye"), out.join("homographic")],
        "eval_robotcar": robotcar,
        "bench_hpatches": hpatches,
        "adaptation": {"fisheye": fish.adaptation, "homographic": homo.adaptation},
        "wall_seconds": times,
    });
    atomic_file::write_bytes(&out.join("demo.json"), &serde_json::to_vec_pretty(&summary)?)?;
    Ok(DemoOutcome {
        fisheye_weights: fw,
        homographic_weights: hw,
        robotcar: (robotcar, rc_report),
        hpatches: (hpatches, hp_report),
        seconds: t0.elapsed().as_secs_f64(),
    })
}

/// The shipped FisheyeSuperPoint and SuperPoint that are present, with their report names.
fn shipped_methods() -> Vec<(&'static str, PathBuf)> {
    [ShippedModel::FisheyeSuperPoint, ShippedModel::SuperPointHomographic]
        .into_iter()
        .filter_map(|m| m.available().map(|w| (m.method_name(), w)))
        .collect()
}

/// FisheyeSuperPoint − SuperPoint with bootstrap intervals: the shipped pair when both are present,
/// and the demo's own pair.
fn add_comparisons(report: &mut BenchReport, shipped: &[(&str, PathBuf)]) -> Result<()> {
    if shipped.len() == 2 {
        report.add_comparison(shipped[0].0, shipped[1].0)?;
    }
    report.add_comparison("fisheye-superpoint-demo", "superpoint-demo")
}

fn publish(report: &BenchReport, dir: &Path, progress: &dyn Progress) -> Result<()> {
    report.write(dir)?;
    progress.note(&format!("report written to {}", benchmarks::shown_path(dir)));
    Ok(())
}
