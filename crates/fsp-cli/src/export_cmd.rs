//! export-onnx: SuperPoint weights as an ONNX graph — flags → `pipeline::export::ExportOnnxJob`.

use crate::size::parse_wxh_8;
use crate::stdout::outln;
use anyhow::Result;
use clap::Args;
use pipeline::export::{export_onnx as run_export, ExportOnnxJob, InputShape, OPSET};
use pipeline::LayoutChoice;
use std::path::PathBuf;

#[derive(Args)]
pub struct ExportOnnxArgs {
    /// Weights file: safetensors with PyTorch state_dict names (MagicLeap or rpautrat layout;
    /// MagicPoint exports its probability map alone). Default: the shipped FisheyeSuperPoint.
    #[arg(long)]
    weights: Option<PathBuf>,
    /// Weight layout: auto (from the tensor names), magicleap or rpautrat.
    #[arg(long, default_value = "auto")]
    layout: LayoutChoice,
    /// Output ONNX file (opset 17): input `image` [N,1,H,W] in [0,1], outputs `prob` [N,H,W] and
    /// `desc` [N,256,H/8,W/8] (docs/onnx.md).
    #[arg(long)]
    out: PathBuf,
    /// Fix the input to W×H pixels, both multiples of 8, e.g. 640x480 (every dimension of the
    /// graph fixed; N is --batch).
    #[arg(long, value_parser = parse_wxh_8, conflicts_with = "dynamic")]
    size: Option<[u32; 2]>,
    /// Symbolic N, H and W (any batch, any size whose sides are multiples of 8); the default
    /// without --size.
    #[arg(long)]
    dynamic: bool,
    /// With --size: the fixed number of images N of one run (default 1).
    #[arg(long, requires = "size", conflicts_with = "dynamic", value_parser = clap::value_parser!(u32).range(1..=4096))]
    batch: Option<u32>,
    /// No summary line; errors still go to standard error.
    #[arg(long)]
    quiet: bool,
}

/// Export `--weights` at `--size` (or with symbolic sizes), write `--out` atomically and print one
/// line: network, inputs and outputs, file.
pub fn export_onnx(args: ExportOnnxArgs) -> Result<()> {
    let shape = match args.size {
        Some([width, height]) => InputShape::Fixed { batch: args.batch.unwrap_or(1), width, height },
        None => InputShape::Dynamic,
    };
    let job = ExportOnnxJob { weights: args.weights, layout: args.layout, shape, out: args.out };
    let done = run_export(&job)?;
    if !args.quiet {
        outln!(
            "{} from {}: {} (ONNX opset {OPSET}, {:.1} MB) → {}",
            done.network,
            done.weights.display(),
            done.signature,
            done.bytes as f64 / 1e6,
            job.out.display()
        )?;
    }
    Ok(())
}
