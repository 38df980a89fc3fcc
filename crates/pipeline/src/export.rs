//! The job of `export-onnx`: a weights file (the shipped FisheyeSuperPoint by default) as an ONNX
//! graph (`onnx_export`: opset 17, `image` → `prob`, `desc`), written atomically.

use anyhow::Result;
pub use onnx_export::{InputShape, OPSET};
use std::path::PathBuf;
use superpoint_net::LayoutChoice;

/// One export.
#[derive(Clone, Debug)]
pub struct ExportOnnxJob {
    /// Weights file (safetensors, MagicLeap or rpautrat layout); `None`: the shipped FisheyeSuperPoint.
    pub weights: Option<PathBuf>,
    /// Which layout to expect (`Auto`: from the tensor names).
    pub layout: LayoutChoice,
    /// The graph's input size: fixed (sides multiples of 8) or symbolic.
    pub shape: InputShape,
    /// The `.onnx` file to write.
    pub out: PathBuf,
}

/// What an export wrote.
#[derive(Clone, Debug)]
pub struct ExportSummary {
    /// The weights file read.
    pub weights: PathBuf,
    /// The network in words, e.g. `SuperPoint (rpautrat layout)`.
    pub network: String,
    /// Inputs and outputs with their shapes, e.g. `image [1, 1, 480, 640] → prob [1, 480, 640], …`.
    pub signature: String,
    /// Size of the written file in bytes.
    pub bytes: usize,
}

/// Check the size and the destination, read and check the weights, build the graph, then write
/// `job.out` atomically (a failure at any step leaves no file).
pub fn export_onnx(job: &ExportOnnxJob) -> Result<ExportSummary> {
    job.shape.validate()?;
    atomic_file::check_destination(&job.out)?;
    let weights = match &job.weights {
        Some(w) => w.clone(),
        None => crate::shipped::ShippedModel::FisheyeSuperPoint.require()?,
    };
    let model = onnx_export::export_weights(&weights, job.layout, job.shape)?;
    atomic_file::write_bytes(&job.out, &model.bytes)?;
    Ok(ExportSummary {
        weights,
        network: model.network(),
        signature: model.signature(),
        bytes: model.bytes.len(),
    })
}
