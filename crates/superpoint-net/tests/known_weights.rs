//! Hand-set weights of both layouts, written as safetensors with their state_dict names, give an
//! output computed by hand.
//!
//! Every convolution passes channel 0 through (centre tap 1), so the encoder output channel 0 of a
//! cell is `g(m)`, `m` = the largest input pixel of the cell (three 2×2 max-pools = an 8×8 max):
//! - MagicLeap: `g(m) = m`.
//! - rpautrat: `backbone.0.0.conv.bias = −0.5` and `backbone.0.0.bn.bias = 0.25` give
//!   `relu(x − 0.5) + 0.25` (conv → ReLU → BN; BN before ReLU would give `relu(x − 0.25)`).
//!
//! Detector: logit of class 0 (pixel `(8j, 8i)`) = `3·g` (rpautrat: ×2 through `detector.1.bn.weight`),
//! dustbin = 1 (×2), others 0. Descriptor: `(g, 1 − g, 0, …)`, normalised.

use safetensors::tensor::TensorView;
use safetensors::Dtype;
use std::collections::BTreeMap;
use std::path::Path;
use superpoint_net::decode::sample_descriptors;
use superpoint_net::dense::{l2_normalize, logits_to_prob};
use superpoint_net::{Arch, InferenceNet, Layout, LayoutChoice, SuperPointNet};
use tch::{Device, Kind, Tensor};

type Named = BTreeMap<String, (Vec<usize>, Vec<f32>)>;

fn set(t: &mut Named, name: &str, index: &[usize], v: f32) {
    let (shape, data) = t.get_mut(name).unwrap_or_else(|| panic!("no tensor {name}"));
    let mut flat = 0;
    for (i, s) in index.iter().zip(shape.iter()) {
        flat = flat * s + i;
    }
    data[flat] = v;
}

fn hand_weights(layout: Layout) -> Named {
    let arch = Arch::superpoint(layout);
    let mut t: Named = arch
        .tensors()
        .into_iter()
        .filter(|s| !s.optional)
        .map(|s| {
            let shape: Vec<usize> = s.shape.iter().map(|&v| v as usize).collect();
            let n = shape.iter().product();
            let fill = if s.name.ends_with("bn.running_var") {
                1.0 - 1e-3 // so that γ/√(var + ε) = γ
            } else if s.name.ends_with("bn.weight") {
                1.0
            } else {
                0.0
            };
            (s.name, (shape, vec![fill; n]))
        })
        .collect();
    let convs: Vec<(String, usize)> =
        t.iter().filter(|(_, (s, _))| s.len() == 4).map(|(n, (s, _))| (n.clone(), s[2] / 2)).collect();
    for (name, c) in &convs {
        set(&mut t, name, &[0, 0, *c, *c], 1.0);
    }
    let (pb, da, db) = match layout {
        Layout::MagicLeap => ("convPb", "convDa", "convDb"),
        Layout::Rpautrat => ("detector.1.conv", "descriptor.0.conv", "descriptor.1.conv"),
    };
    set(&mut t, &format!("{pb}.weight"), &[0, 0, 0, 0], 3.0);
    set(&mut t, &format!("{pb}.bias"), &[64], 1.0);
    set(&mut t, &format!("{da}.weight"), &[1, 0, 1, 1], -1.0);
    set(&mut t, &format!("{da}.bias"), &[1], 1.0);
    set(&mut t, &format!("{db}.weight"), &[1, 1, 0, 0], 1.0);
    if layout == Layout::Rpautrat {
        set(&mut t, "backbone.0.0.conv.bias", &[0], -0.5);
        t.get_mut("backbone.0.0.bn.bias").unwrap().1.iter_mut().for_each(|v| *v = 0.25);
        t.get_mut("detector.1.bn.weight").unwrap().1.iter_mut().for_each(|v| *v = 2.0);
    }
    t
}

fn write(path: &Path, t: &Named) {
    let bytes: Vec<(String, Vec<usize>, Vec<u8>)> = t
        .iter()
        .map(|(n, (s, d))| (n.clone(), s.clone(), d.iter().flat_map(|v| v.to_le_bytes()).collect()))
        .collect();
    let views: Vec<(String, TensorView)> = bytes
        .iter()
        .map(|(n, s, b)| (n.clone(), TensorView::new(Dtype::F32, s.clone(), b).unwrap()))
        .collect();
    std::fs::write(path, safetensors::serialize(views, &None).unwrap()).unwrap();
}

#[test]
fn hand_set_weights_give_hand_computed_outputs() {
    let (w, h) = (24usize, 16usize);
    // per-cell contrast so that some cell maxima fall in (0.25, 0.5), where the BN order matters
    let scale = [0.3f32, 0.6, 0.9, 0.4, 1.0, 0.2];
    let pix: Vec<f32> = (0..w * h)
        .map(|i| ((i % w * 7 + i / w * 3) % 17) as f32 / 16.0 * scale[(i / w / 8) * 3 + i % w / 8])
        .collect();
    let x = Tensor::from_slice(&pix).view([1, 1, h as i64, w as i64]);
    let dir = tempfile::tempdir().unwrap();
    for layout in [Layout::MagicLeap, Layout::Rpautrat] {
        let path = dir.path().join(format!("{layout:?}.safetensors"));
        write(&path, &hand_weights(layout));
        let (scale, g): (f64, fn(f64) -> f64) = match layout {
            Layout::MagicLeap => (1.0, |m| m),
            Layout::Rpautrat => (2.0, |m| (m - 0.5).max(0.0) + 0.25),
        };
        // hand-computed maps
        let mut prob = vec![0f64; w * h];
        let mut desc = vec![[0f64; 2]; (w / 8) * (h / 8)];
        for ci in 0..h / 8 {
            for cj in 0..w / 8 {
                let m =
                    (0..64).map(|k| pix[(8 * ci + k / 8) * w + 8 * cj + k % 8] as f64).fold(0.0, f64::max);
                let f = g(m);
                let (l0, ld) = (scale * 3.0 * f, scale);
                let z = l0.exp() + 63.0 + ld.exp();
                for k in 0..64 {
                    prob[(8 * ci + k / 8) * w + 8 * cj + k % 8] = if k == 0 { l0.exp() / z } else { 1.0 / z };
                }
                let n = (f * f + (1.0 - f) * (1.0 - f)).sqrt();
                desc[ci * (w / 8) + cj] = [f / n, (1.0 - f) / n];
            }
        }
        let net = SuperPointNet::load(&path, LayoutChoice::Auto, Device::Cpu).unwrap();
        assert_eq!(net.arch, Arch::superpoint(layout));
        let reference = tch::no_grad(|| net.forward_t(&x, false));
        let folded = InferenceNet::new(&net, true).forward(&x);
        let outs = [
            (logits_to_prob(&reference.logits), l2_normalize(reference.desc_raw.as_ref().unwrap(), 1)),
            (folded.prob, folded.desc.unwrap()),
        ];
        for (p, d) in outs {
            let p: Vec<f32> = Vec::try_from(p.view([-1])).unwrap();
            for (i, (got, want)) in p.iter().zip(&prob).enumerate() {
                assert!((*got as f64 - want).abs() < 1e-5, "{layout:?} prob[{i}] {got} vs {want}");
            }
            let d = d.contiguous();
            assert_eq!(d.size(), vec![1, 256, 2, 3]);
            for (c, want) in desc.iter().enumerate() {
                let v: Vec<f32> = Vec::try_from(d.view([256, 6]).select(1, c as i64)).unwrap();
                assert!((v[0] as f64 - want[0]).abs() < 1e-5 && (v[1] as f64 - want[1]).abs() < 1e-5);
                assert!(v[2..].iter().all(|&e| e == 0.0), "{layout:?}: channels ≥ 2 must be 0");
            }
            // sampling at the centre of cell (1, 2) returns that cell's descriptor
            let s = sample_descriptors(&d, &[[19.5, 11.5]]);
            let s: Vec<f32> = Vec::try_from(s.view([-1]).to_kind(Kind::Float)).unwrap();
            assert!((s[0] as f64 - desc[5][0]).abs() < 1e-5 && (s[1] as f64 - desc[5][1]).abs() < 1e-5);
        }
    }
}
