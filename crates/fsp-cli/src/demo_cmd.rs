//! `demo`: the whole project on the embedded sample data, on any machine — `train --preset demo` in
//! both modes (fisheye → FisheyeSuperPoint, homographic → the SuperPoint baseline; the MagicPoint
//! of the first run labels both), then `eval-robotcar` and `bench-hpatches` comparing them with the
//! classical methods. Layout of `--out`: `fisheye/` and `homographic/` (training runs),
//! `eval-robotcar/`, `bench-hpatches/` (reports), `demo.json` (where everything is, wall times).

use crate::adapt_cmd::{FolderOptions, Mode};
use crate::bench_cmd::{bench_hpatches, eval_robotcar, BenchHpatchesArgs, CommonArgs, EvalRobotcarArgs};
use crate::train_cmd::{run_train, PresetArg, StageArg, TrainArgs};
use anyhow::{Context, Result};
use clap::Args;
use serde_json::json;
use std::path::{Path, PathBuf};
use std::time::Instant;
use superpoint_net::DeviceChoice;

/// The project's CPU-trained MagicPoint (`data/magicpoint/`), found from the source tree.
const DEFAULT_MAGICPOINT: &str =
    concat!(env!("CARGO_MANIFEST_DIR"), "/../../data/magicpoint/magicpoint.safetensors");

#[derive(Args, Clone)]
pub struct DemoArgs {
    /// Output folder (training runs and reports).
    #[arg(long, default_value = "demo-out")]
    pub out: PathBuf,
    /// JSON overrides of the demo preset (as `train --config`).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// MagicPoint weights to label with (default: the project's committed MagicPoint when present,
    /// else MagicPoint is trained first).
    #[arg(long)]
    pub magicpoint: Option<PathBuf>,
    /// Continue an interrupted demo in `--out`.
    #[arg(long)]
    pub resume: bool,
    #[arg(long, default_value = "auto")]
    pub device: DeviceChoice,
    /// No progress bars.
    #[arg(long)]
    pub quiet: bool,
}

fn train_args(args: &DemoArgs, mode: Mode, out: PathBuf, magicpoint: Option<PathBuf>) -> TrainArgs {
    TrainArgs {
        stage: StageArg::All,
        preset: PresetArg::Demo,
        config: args.config.clone(),
        mode: Some(mode),
        images: None,
        folder: FolderOptions { every: 1, ..Default::default() },
        out,
        resume: args.resume,
        device: args.device,
        magicpoint,
        weights: None,
        labels: None,
        skip_bad: false,
        quiet: args.quiet,
    }
}

fn common(args: &DemoArgs, methods: &[String], out: PathBuf) -> CommonArgs {
    CommonArgs {
        methods: methods.to_vec(),
        eps: metrics::DEFAULT_EPS,
        out,
        device: args.device,
        jobs: None,
        seed: 0,
        figures: 2,
    }
}

fn weights(outcome: &crate::train_cmd::TrainOutcome, what: &str) -> Result<PathBuf> {
    outcome.weights.clone().with_context(|| format!("the {what} run produced no weights"))
}

pub fn demo(args: DemoArgs) -> Result<()> {
    let t0 = Instant::now();
    let out = &args.out;
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let mut times = serde_json::Map::new();
    let mut lap = |name: &str, t: Instant| {
        times.insert(name.into(), json!(t.elapsed().as_secs_f64()));
    };

    let t = Instant::now();
    eprintln!("== 1/4 train FisheyeSuperPoint (fisheye mode)");
    let magicpoint = args.magicpoint.clone().or_else(|| {
        let p = Path::new(DEFAULT_MAGICPOINT);
        p.exists().then(|| p.to_path_buf())
    });
    let fish = run_train(&train_args(&args, Mode::Fisheye, out.join("fisheye"), magicpoint))?;
    lap("train_fisheye_s", t);
    let t = Instant::now();
    eprintln!("== 2/4 train the SuperPoint baseline (homographic mode, same MagicPoint)");
    let homo =
        run_train(&train_args(&args, Mode::Homographic, out.join("homographic"), fish.magicpoint.clone()))?;
    lap("train_homographic_s", t);
    let (fw, hw) = (weights(&fish, "fisheye")?, weights(&homo, "homographic")?);
    let methods: Vec<String> = ["fast", "harris", "shi", "sift", "orb"]
        .iter()
        .map(|s| s.to_string())
        .chain([format!("fisheye-superpoint={}", fw.display()), format!("superpoint={}", hw.display())])
        .collect();

    let t = Instant::now();
    eprintln!("== 3/4 eval-robotcar");
    let robotcar = out.join("eval-robotcar");
    let test = datasets::fisheye_set::ensure_demo()?.test;
    eval_robotcar(EvalRobotcarArgs {
        robotcar: Some(test.images.clone()),
        models: test.models.clone(),
        camera: Some(datasets::samples::robotcar_set::CAMERA_NAME.into()),
        images: None,
        count: 300,
        test_bank: None,
        train_bank: Some(out.join("fisheye").join("train_bank.json")),
        export_pairs: None,
        rep_side: 256,
        match_side: 512,
        common: common(&args, &methods, robotcar.clone()),
    })?;
    lap("eval_robotcar_s", t);
    let t = Instant::now();
    eprintln!("== 4/4 bench-hpatches");
    let hpatches = out.join("bench-hpatches");
    bench_hpatches(BenchHpatchesArgs {
        hpatches: None,
        max_sequences: None,
        rep_size: [320, 240],
        hc_size: [640, 480],
        common: common(&args, &methods, hpatches.clone()),
    })?;
    lap("bench_hpatches_s", t);
    times.insert("total_s".into(), json!(t0.elapsed().as_secs_f64()));
    let summary = json!({
        "fisheye_superpoint": fw,
        "superpoint": hw,
        "magicpoint": fish.magicpoint,
        "training_runs": [out.join("fisheye"), out.join("homographic")],
        "eval_robotcar": robotcar,
        "bench_hpatches": hpatches,
        "adaptation": {"fisheye": fish.adaptation, "homographic": homo.adaptation},
        "wall_seconds": times,
    });
    atomic_file::write_bytes(&out.join("demo.json"), &serde_json::to_vec_pretty(&summary)?)?;
    print_summary(out, &fw, &hw, &robotcar, &hpatches, t0.elapsed().as_secs_f64());
    Ok(())
}

fn print_summary(out: &Path, fw: &Path, hw: &Path, robotcar: &Path, hpatches: &Path, secs: f64) {
    println!("demo finished in {secs:.0} s; everything is under {}:", out.display());
    println!("  FisheyeSuperPoint weights   {}", fw.display());
    println!("  SuperPoint baseline weights {}", hw.display());
    println!(
        "  training runs (logs, loss curves, checkpoints)  {}",
        out.join("{fisheye,homographic}").display()
    );
    println!("  RobotCar-layout report  {}", robotcar.join("report.md").display());
    println!("  HPatches-layout report  {}", hpatches.join("report.md").display());
    println!("  summary                 {}", out.join("demo.json").display());
}
