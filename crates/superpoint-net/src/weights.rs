//! Weights files: safetensors with PyTorch state_dict names (either public layout), validated as a
//! whole; pickles refused; our own checkpoints saved atomically.
//!
//! A PyTorch `.pth` state_dict converts to safetensors with one command:
//!
//! ```text
//! python -c "import torch,safetensors.torch as s; s.save_file({k:v.contiguous() for k,v in torch.load('in.pth',map_location='cpu',weights_only=True).items()}, 'out.safetensors')"
//! ```

use crate::arch::{Arch, Layout};
use crate::model::SuperPointNet;
use anyhow::{bail, Context, Result};
use safetensors::{Dtype, SafeTensors};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;
use tch::{Device, Kind, Tensor};

/// The conversion command printed when a pickle is given.
pub const CONVERT_CMD: &str = "python -c \"import torch,safetensors.torch as s; s.save_file({k:v.contiguous() for k,v in torch.load('in.pth',map_location='cpu',weights_only=True).items()}, 'out.safetensors')\"";

/// Which layout to expect when loading.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum LayoutChoice {
    /// From the tensor names.
    #[default]
    Auto,
    MagicLeap,
    Rpautrat,
}

impl std::str::FromStr for LayoutChoice {
    type Err = anyhow::Error;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "auto" => Ok(LayoutChoice::Auto),
            "magicleap" => Ok(LayoutChoice::MagicLeap),
            "rpautrat" => Ok(LayoutChoice::Rpautrat),
            _ => bail!("unknown layout {s:?} (expected auto, magicleap or rpautrat)"),
        }
    }
}

/// Tensors of a file by name (CPU, original dtype).
pub type NamedTensors = BTreeMap<String, Tensor>;

fn kind_of(d: Dtype) -> Option<Kind> {
    Some(match d {
        Dtype::F32 => Kind::Float,
        Dtype::F64 => Kind::Double,
        Dtype::F16 => Kind::Half,
        Dtype::BF16 => Kind::BFloat16,
        Dtype::I64 => Kind::Int64,
        Dtype::I32 => Kind::Int,
        _ => return None,
    })
}

/// Read every tensor of a safetensors file. Pickle files (`.pth`, `.pt`, `.pkl`, zip or raw pickle
/// bytes) are refused with the conversion command.
pub fn read_safetensors(path: &Path) -> Result<NamedTensors> {
    let bytes = std::fs::read(path).with_context(|| format!("reading weights {}", path.display()))?;
    let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("").to_ascii_lowercase();
    let zip = bytes.starts_with(b"PK\x03\x04");
    let raw_pickle = bytes.first() == Some(&0x80) && bytes.get(1).is_some_and(|v| (2..=5).contains(v));
    if zip || raw_pickle || matches!(ext.as_str(), "pth" | "pt" | "pkl" | "ckpt" | "tar") {
        bail!(
            "{} is a PyTorch pickle file; pickles are refused (loading them can run code). \
             Convert it to safetensors once with:\n  {CONVERT_CMD}",
            path.display()
        );
    }
    let st = SafeTensors::deserialize(&bytes)
        .with_context(|| format!("{} is not a valid safetensors file", path.display()))?;
    let mut out = NamedTensors::new();
    for (name, view) in st.tensors() {
        let kind = kind_of(view.dtype()).with_context(|| {
            format!("{}: tensor {name} has unsupported dtype {:?}", path.display(), view.dtype())
        })?;
        let shape: Vec<i64> = view.shape().iter().map(|&s| s as i64).collect();
        out.insert(name, Tensor::from_data_size(view.data(), &shape, kind));
    }
    Ok(out)
}

/// Compare a file's tensors with an architecture: one error listing every missing, unexpected and
/// wrongly shaped tensor.
pub fn validate(arch: &Arch, tensors: &NamedTensors, path: &Path) -> Result<()> {
    let specs = arch.tensors();
    let mut missing = Vec::new();
    let mut shapes = Vec::new();
    for s in &specs {
        match tensors.get(&s.name) {
            None if !s.optional => missing.push(s.name.clone()),
            None => {}
            Some(t) if t.size() != s.shape => {
                shapes.push(format!("{} is {:?}, expected {:?}", s.name, t.size(), s.shape))
            }
            Some(_) => {}
        }
    }
    let extra: Vec<&str> =
        tensors.keys().filter(|k| !specs.iter().any(|s| &s.name == *k)).map(String::as_str).collect();
    let values = value_problems(arch, tensors);
    if missing.is_empty() && shapes.is_empty() && extra.is_empty() && values.is_empty() {
        return Ok(());
    }
    let mut msg = format!("weights file {} does not match the {:?} architecture:", path.display(), arch);
    if !missing.is_empty() {
        msg += &format!("\n  missing ({}): {}", missing.len(), missing.join(", "));
    }
    if !extra.is_empty() {
        msg += &format!("\n  unexpected ({}): {}", extra.len(), extra.join(", "));
    }
    if !shapes.is_empty() {
        msg += &format!("\n  wrong shape ({}): {}", shapes.len(), shapes.join("; "));
    }
    if !values.is_empty() {
        msg += &format!("\n  bad values ({}): {}", values.len(), values.join("; "));
    }
    bail!(msg)
}

/// Values a network cannot use, one entry per tensor: integer or boolean dtypes where floats are
/// expected (they would be converted silently), NaN or infinite values, negative batch-norm
/// variances (their square root is NaN). `num_batches_tracked` counters are integers by design.
fn value_problems(arch: &Arch, tensors: &NamedTensors) -> Vec<String> {
    let mut out = Vec::new();
    for spec in arch.tensors() {
        let Some(t) = tensors.get(&spec.name) else { continue };
        if spec.optional {
            continue;
        }
        if !t.is_floating_point() {
            out.push(format!("{} has dtype {:?}, expected a floating-point tensor", spec.name, t.kind()));
            continue;
        }
        let t = t.to_kind(Kind::Double);
        let finite = t.isfinite().all().int64_value(&[]) != 0;
        if !finite {
            let bad = t.numel() as i64 - t.isfinite().sum(Kind::Int64).int64_value(&[]);
            out.push(format!("{} has {bad} NaN or infinite values", spec.name));
        } else if spec.name.ends_with(".running_var") && t.numel() > 0 {
            let min = t.min().double_value(&[]);
            if min < 0.0 {
                out.push(format!("{} has a negative variance ({min})", spec.name));
            }
        }
    }
    out
}

/// The architecture a file holds, given a layout choice (names decide the heads and logits BN).
pub fn resolve_arch(tensors: &NamedTensors, choice: LayoutChoice, path: &Path) -> Result<Arch> {
    let inferred = Arch::infer(tensors.keys().map(String::as_str));
    let forced = match choice {
        LayoutChoice::Auto => None,
        LayoutChoice::MagicLeap => Some(Layout::MagicLeap),
        LayoutChoice::Rpautrat => Some(Layout::Rpautrat),
    };
    match (inferred, forced) {
        (Some(a), None) => Ok(a),
        (Some(a), Some(l)) if a.layout == l => Ok(a),
        (_, Some(l)) => Ok(Arch::superpoint(l)),
        (None, None) => bail!(
            "weights file {}: neither `conv1a.weight` (MagicLeap layout) nor `backbone.0.0.conv.weight` \
             (rpautrat layout) found among its {} tensors",
            path.display(),
            tensors.len()
        ),
    }
}

impl SuperPointNet {
    /// Load a safetensors weights file onto `device`, checking every name and shape.
    pub fn load(path: &Path, choice: LayoutChoice, device: Device) -> Result<SuperPointNet> {
        let tensors = read_safetensors(path)?;
        let arch = resolve_arch(&tensors, choice, path)?;
        validate(&arch, &tensors, path)?;
        let net = SuperPointNet::new(arch, device);
        let vars = net.vs.variables();
        tch::no_grad(|| {
            for (name, var) in &vars {
                let mut var = var.shallow_clone();
                var.copy_(&tensors[name].to_kind(var.kind()));
            }
        });
        Ok(net)
    }

    /// Save all variables (state_dict names, f32) as safetensors, atomically.
    pub fn save(&self, path: &Path) -> Result<()> {
        let vars: BTreeMap<String, Tensor> = self.vs.variables().into_iter().collect();
        let vars: Vec<(String, Tensor)> = vars.into_iter().collect();
        write_safetensors(path, &vars).with_context(|| format!("saving weights {}", path.display()))
    }
}

/// Write named tensors (any device and kind, stored as f32, in the order given) as a safetensors
/// file, atomically — the one writer of weights and optimiser state.
pub fn write_safetensors(path: &Path, tensors: &[(String, Tensor)]) -> Result<()> {
    let mut data = Vec::with_capacity(tensors.len());
    for (name, t) in tensors {
        let t = t.detach().to_device(Device::Cpu).to_kind(Kind::Float).contiguous();
        let v: Vec<f32> =
            Vec::try_from(t.flatten(0, -1).view([-1])).with_context(|| format!("reading tensor {name}"))?;
        let bytes: Vec<u8> = v.iter().flat_map(|x| x.to_le_bytes()).collect();
        data.push((name.as_str(), t.size().iter().map(|&s| s as usize).collect::<Vec<_>>(), bytes));
    }
    let views = data
        .iter()
        .map(|(n, shape, bytes)| {
            Ok((*n, safetensors::tensor::TensorView::new(Dtype::F32, shape.clone(), bytes)?))
        })
        .collect::<Result<Vec<_>>>()?;
    let bytes = safetensors::serialize(views, &None).context("serialising tensors")?;
    atomic_file::write_bytes(path, &bytes)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn save_load_round_trip_both_layouts() {
        let d = tempfile::tempdir().unwrap();
        for arch in [Arch::superpoint(Layout::MagicLeap), Arch::magicpoint(Layout::Rpautrat)] {
            let p = d.path().join("w.safetensors");
            let net = SuperPointNet::new(arch, Device::Cpu);
            net.save(&p).unwrap();
            let back = SuperPointNet::load(&p, LayoutChoice::Auto, Device::Cpu).unwrap();
            assert_eq!(back.arch, arch);
            let (a, b) = (net.vs.variables(), back.vs.variables());
            for (k, v) in &a {
                assert!(v.equal(&b[k]), "{k}");
            }
        }
    }

    fn write(path: &Path, tensors: &[(String, Vec<usize>)]) {
        let bufs: Vec<Vec<u8>> =
            tensors.iter().map(|(_, s)| vec![0u8; 4 * s.iter().product::<usize>()]).collect();
        let views: Vec<_> = tensors
            .iter()
            .zip(&bufs)
            .map(|((n, s), b)| {
                (n.clone(), safetensors::tensor::TensorView::new(Dtype::F32, s.clone(), b).unwrap())
            })
            .collect();
        std::fs::write(path, safetensors::serialize(views, &None).unwrap()).unwrap();
    }

    #[test]
    fn one_error_lists_missing_extra_and_wrong_shapes() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("bad.safetensors");
        let mut t: Vec<(String, Vec<usize>)> = Arch::superpoint(Layout::MagicLeap)
            .tensors()
            .into_iter()
            .map(|s| (s.name, s.shape.iter().map(|&x| x as usize).collect()))
            .collect();
        t.retain(|(n, _)| n != "conv2b.bias" && n != "convDa.weight");
        t.iter_mut().find(|(n, _)| n == "convPb.weight").unwrap().1 = vec![64, 256, 1, 1];
        t.push(("extra.thing".into(), vec![3]));
        write(&p, &t);
        let e = format!("{:#}", SuperPointNet::load(&p, LayoutChoice::Auto, Device::Cpu).unwrap_err());
        for s in [
            "bad.safetensors",
            "conv2b.bias",
            "convDa.weight",
            "extra.thing",
            "convPb.weight is [64, 256, 1, 1]",
        ] {
            assert!(e.contains(s), "{s} not in: {e}");
        }
        // forcing the other layout lists its names as missing
        let e = format!("{:#}", SuperPointNet::load(&p, LayoutChoice::Rpautrat, Device::Cpu).unwrap_err());
        assert!(e.contains("backbone.0.0.bn.running_var"), "{e}");
    }

    #[test]
    fn non_finite_integer_and_negative_variance_tensors_refused() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("w.safetensors");
        let arch = Arch::superpoint(Layout::Rpautrat);
        let net = SuperPointNet::new(arch, Device::Cpu);
        net.save(&p).unwrap();
        let good = read_safetensors(&p).unwrap();
        validate(&arch, &good, &p).unwrap();
        let mut bad = NamedTensors::new();
        for (k, v) in &good {
            bad.insert(k.clone(), v.copy());
        }
        let _ = bad.get_mut("backbone.1.0.conv.weight").unwrap().get(0).get(0).fill_(f64::NAN);
        let _ = bad.get_mut("detector.0.conv.bias").unwrap().get(3).fill_(f64::INFINITY);
        let _ = bad.get_mut("backbone.2.1.bn.running_var").unwrap().get(5).fill_(-0.25);
        let int = bad["descriptor.1.conv.bias"].to_kind(Kind::Int64);
        bad.insert("descriptor.1.conv.bias".into(), int);
        let e = format!("{:#}", validate(&arch, &bad, &p).unwrap_err());
        for s in [
            "w.safetensors",
            "backbone.1.0.conv.weight has 9 NaN or infinite values",
            "detector.0.conv.bias has 1 NaN",
            "backbone.2.1.bn.running_var has a negative variance (-0.25)",
            "descriptor.1.conv.bias has dtype Int64",
        ] {
            assert!(e.contains(s), "{s} not in: {e}");
        }
        // an integer step counter is what PyTorch writes: accepted
        let mut with_counter = good;
        with_counter.insert(
            "backbone.0.0.bn.num_batches_tracked".into(),
            Tensor::scalar_tensor(7.0, (Kind::Int64, Device::Cpu)),
        );
        validate(&arch, &with_counter, &p).unwrap();
    }

    #[test]
    fn pickles_and_garbage_refused() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("w.bin");
        std::fs::write(&p, b"PK\x03\x04rest-of-a-torch-zip").unwrap();
        let e = format!("{:#}", read_safetensors(&p).unwrap_err());
        assert!(e.contains("pickle") && e.contains("safetensors.torch") && e.contains("w.bin"), "{e}");
        let p = d.path().join("w.pth");
        std::fs::write(&p, b"\x80\x02}q\x00.").unwrap();
        assert!(format!("{:#}", read_safetensors(&p).unwrap_err()).contains("pickle"));
        let p = d.path().join("t.safetensors");
        std::fs::write(&p, b"\x10\x00\x00\x00\x00\x00\x00\x00{\"a\":").unwrap();
        let e = format!("{:#}", read_safetensors(&p).unwrap_err());
        assert!(e.contains("not a valid safetensors") && e.contains("t.safetensors"), "{e}");
        let e = format!("{:#}", read_safetensors(&d.path().join("none.safetensors")).unwrap_err());
        assert!(e.contains("none.safetensors"), "{e}");
    }
}
