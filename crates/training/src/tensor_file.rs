//! Named f32 tensors to and from safetensors files, written atomically. Reading goes through
//! `superpoint_net::weights::read_safetensors`.

use anyhow::{Context, Result};
use safetensors::{tensor::TensorView, Dtype};
use std::path::Path;
use superpoint_net::tch::{Device, Kind, Tensor};

/// Write `tensors` (any device/kind, stored as f32) to `path` atomically.
pub fn save(path: &Path, tensors: &[(String, Tensor)]) -> Result<()> {
    let mut data = Vec::with_capacity(tensors.len());
    for (name, t) in tensors {
        let t = t.detach().to_device(Device::Cpu).to_kind(Kind::Float).contiguous();
        let v: Vec<f32> =
            Vec::try_from(t.flatten(0, -1).view([-1])).with_context(|| format!("reading tensor {name}"))?;
        let shape: Vec<usize> = t.size().iter().map(|&s| s as usize).collect();
        data.push((name.as_str(), shape, v.iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<u8>>()));
    }
    let views = data
        .iter()
        .map(|(n, shape, bytes)| Ok((*n, TensorView::new(Dtype::F32, shape.clone(), bytes)?)))
        .collect::<Result<Vec<_>>>()?;
    let bytes = safetensors::serialize(views, &None).context("serialising tensors")?;
    atomic_file::write_bytes(path, &bytes)
}
