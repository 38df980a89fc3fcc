//! `demo`: the whole project on the embedded sample data, on any machine (the sequence is
//! `pipeline::demo`): both training modes, then `eval-robotcar` and `bench-hpatches` comparing them
//! with the classical methods.

use crate::compute_args::ComputeArgs;
use crate::progress::Bars;
use crate::stdout::outln;
use anyhow::Result;
use clap::Args;
use pipeline::demo::DemoConfig;
use std::path::{Path, PathBuf};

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
    /// Device and precision of every network (training, adaptation, evaluation).
    #[command(flatten)]
    pub compute: ComputeArgs,
    /// No progress bars.
    #[arg(long)]
    pub quiet: bool,
}

pub fn demo(args: DemoArgs) -> Result<()> {
    let magicpoint = args.magicpoint.clone().or_else(|| {
        let p = Path::new(DEFAULT_MAGICPOINT);
        p.exists().then(|| p.to_path_buf())
    });
    let cfg = DemoConfig {
        out: args.out.clone(),
        overrides: args.config,
        magicpoint,
        resume: args.resume,
        compute: args.compute.choice(),
        quiet: args.quiet,
        command: std::env::args().collect(),
    };
    let done = pipeline::demo::demo(&cfg, &Bars::default())?;
    crate::stdout::print(&done.robotcar.1.markdown)?;
    crate::stdout::print(&done.hpatches.1.markdown)?;
    let (robotcar, hpatches) = (&done.robotcar.0, &done.hpatches.0);
    print_summary(
        &args.out,
        &done.fisheye_weights,
        &done.homographic_weights,
        robotcar,
        hpatches,
        done.seconds,
    )
}

fn print_summary(
    out: &Path,
    fw: &Path,
    hw: &Path,
    robotcar: &Path,
    hpatches: &Path,
    secs: f64,
) -> Result<()> {
    let shown = benchmarks::shown_path;
    outln!("demo finished in {secs:.0} s; everything is under {}:", shown(out))?;
    outln!("  FisheyeSuperPoint weights   {}", shown(fw))?;
    outln!("  SuperPoint baseline weights {}", shown(hw))?;
    outln!("  training runs (logs, loss curves, checkpoints)  {}/{{fisheye,homographic}}", shown(out))?;
    outln!("  RobotCar-layout report  {}", shown(&robotcar.join("report.md")))?;
    outln!("  HPatches-layout report  {}", shown(&hpatches.join("report.md")))?;
    outln!("  summary                 {}", shown(&out.join("demo.json")))?;
    Ok(())
}
