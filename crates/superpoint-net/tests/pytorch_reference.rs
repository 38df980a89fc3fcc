//! Cross-check against PyTorch (`docs/bench/superpoint_reference.py`) when `FSP_PYTHON` names a
//! Python with torch and safetensors (set by `cargo xtask env`); skipped otherwise, visibly (and a
//! failure under `CI=true`).
//!
//! Random weights (random batch-norm statistics too) saved by [`SuperPointNet::save`] must load
//! strictly into the PyTorch modules of both layouts and give the same probability map, dense
//! descriptors and sampled descriptors as our folded inference network.

use std::collections::HashMap;
use std::process::Command;
use superpoint_net::decode::sample_descriptors;
use superpoint_net::{Arch, InferenceNet, Layout, SuperPointNet};
use tch::{Device, Kind, Tensor};

fn max_diff(a: &Tensor, b: &Tensor) -> f64 {
    (a - b).abs().max().double_value(&[])
}

#[test]
fn matches_pytorch() {
    let Some(python) = test_support::require_python(&["torch", "safetensors"]) else { return };
    let script =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/bench/superpoint_reference.py");
    let dir = tempfile::tempdir().unwrap();
    tch::manual_seed(11);
    for layout in [Layout::MagicLeap, Layout::Rpautrat] {
        let net = SuperPointNet::new(Arch::superpoint(layout), Device::Cpu);
        tch::no_grad(|| {
            for (name, mut v) in net.vs.variables() {
                let r = Tensor::rand_like(&v);
                if name.ends_with("running_var") {
                    v.copy_(&(r + 0.5));
                } else if name.ends_with("running_mean") || name.ends_with("bn.bias") {
                    v.copy_(&(r - 0.5));
                } else if name.ends_with("bn.weight") {
                    v.copy_(&(r * 2.0 - 0.5));
                }
            }
        });
        let w = dir.path().join("w.safetensors");
        net.save(&w).unwrap();
        let x = Tensor::rand([1, 1, 40, 56], (Kind::Float, Device::Cpu));
        let pts =
            Tensor::from_slice(&[0f32, 0.0, 3.5, 3.5, 10.2, 17.9, 55.0, 39.0, 30.0, 12.25]).view([5, 2]);
        let inp = dir.path().join("in.safetensors");
        let out = dir.path().join("out.safetensors");
        Tensor::write_safetensors(&[("image", &x), ("points", &pts)], &inp).unwrap();
        let st = Command::new(&python).arg(&script).arg(&w).arg(&inp).arg(&out).status().unwrap();
        assert!(st.success(), "{} failed", script.display());
        let r: HashMap<String, Tensor> = Tensor::read_safetensors(&out).unwrap().into_iter().collect();
        let ours = InferenceNet::new(&net, true).forward(&x);
        let desc = ours.desc.unwrap();
        let points: Vec<[f32; 2]> =
            Vec::<f32>::try_from(pts.view([-1])).unwrap().chunks(2).map(|c| [c[0], c[1]]).collect();
        let sampled = sample_descriptors(&desc, &points);
        for (name, d) in [
            ("prob", max_diff(&ours.prob, &r["prob"])),
            ("desc", max_diff(&desc, &r["desc"])),
            ("sampled", max_diff(&sampled, &r["sampled"])),
        ] {
            eprintln!("{layout:?} {name}: max |ours − PyTorch| = {d:.2e}");
            assert!(d < 1e-5, "{layout:?} {name}: max |ours − PyTorch| = {d}");
        }
    }
}
