//! bf16 inference against fp32 on real photographs, with the project's trained weights.
//!
//! With the same weights, bf16 must keep ≥ 95 % of the fp32 top-300 keypoints within 1 px (on each
//! image and over all of them), and the descriptors sampled at the fp32 keypoints must agree with a
//! median cosine ≥ 0.99.
//!
//! Images: scikit-image's photographs (through `$FSP_PYTHON`, which `cargo xtask test` sets), the
//! WoodScape fixture photo when `../shared/fixtures` is present (each missing one a visible skip, a
//! failure under `CI=true`), else seeded procedural scenes.
//! Weights: the shipped FisheyeSuperPoint when present; otherwise the committed MagicPoint, with a
//! seeded descriptor head on its encoder for the descriptor check. Skipped (visibly, on CI too) on
//! a CPU without native bf16, where bf16 is refused.

use image::GrayImage;
use keypoints::{Descriptors, Detector};
use std::path::PathBuf;
use superpoint_net::{
    Arch, InferenceNet, LayoutChoice, Precision, PrecisionChoice, SuperPointDetector, SuperPointNet,
};
use tch::Device;

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// A grey copy at most 640 px wide.
fn grey(img: image::DynamicImage) -> GrayImage {
    let img = if img.width() > 640 {
        img.resize(640, 640 * img.height() / img.width(), image::imageops::FilterType::Triangle)
    } else {
        img
    };
    img.to_luma8()
}

/// Grey test images (real photographs where available).
fn images() -> Vec<(String, GrayImage)> {
    let mut out = Vec::new();
    let skimage = test_support::require_python(&["skimage"])
        .and_then(|_| datasets::samples::sources::skimage_data_dir());
    if let Some(dir) = skimage {
        for name in ["astronaut.png", "coffee.png", "chelsea.png", "rocket.jpg", "motorcycle_left.png"] {
            if let Ok(img) = image::open(dir.join(name)) {
                out.push((name.to_string(), grey(img)));
            }
        }
    }
    if let Some(woodscape) = test_support::require_fixture("woodscape/front.jpg") {
        out.push(("woodscape front.jpg".into(), grey(image::open(&woodscape).unwrap())));
    }
    if out.is_empty() {
        eprintln!("no photographs found: using procedural scenes");
        for seed in 0..3 {
            let scene = datasets::samples::sources::procedural_scene(320, 240, seed);
            out.push((format!("procedural {seed}"), grey(image::DynamicImage::ImageRgb8(scene))));
        }
    }
    out
}

/// The network to compare: shipped FisheyeSuperPoint, else MagicPoint + a seeded descriptor head.
fn network() -> (String, SuperPointNet) {
    let shipped = repo().join("data/fisheye-superpoint/fisheye-superpoint.safetensors");
    if shipped.is_file() {
        let net = SuperPointNet::load(&shipped, LayoutChoice::Auto, Device::Cpu).unwrap();
        return ("fisheye-superpoint".into(), net);
    }
    let mp_path = repo().join("data/magicpoint/magicpoint.safetensors");
    let mp = SuperPointNet::load(&mp_path, LayoutChoice::Auto, Device::Cpu).unwrap();
    tch::manual_seed(7);
    let net = SuperPointNet::new(Arch { descriptor: true, ..mp.arch }, Device::Cpu);
    let from = mp.vs.variables();
    tch::no_grad(|| {
        for (name, var) in net.vs.variables() {
            if let Some(src) = from.get(&name) {
                var.shallow_clone().copy_(src);
            }
        }
    });
    ("magicpoint + seeded descriptor head".into(), net)
}

fn float_desc(d: &Option<Descriptors>) -> (usize, Vec<f32>) {
    match d {
        Some(Descriptors::Float { dim, data }) => (*dim, data.clone()),
        other => panic!("float descriptors expected, got {other:?}"),
    }
}

fn detector(net: &SuperPointNet, p: Precision) -> SuperPointDetector {
    SuperPointDetector::new(p.as_str(), InferenceNet::new(net, true).with_precision(p))
}

#[test]
fn bf16_keeps_fp32_keypoints_and_descriptors() {
    if !test_support::require_bf16_hardware(PrecisionChoice::Bf16.resolve(Device::Cpu)) {
        return;
    }
    let (what, net) = network();
    let fp32 = detector(&net, Precision::Fp32);
    let bf16 = detector(&net, Precision::Bf16);
    let mut cosines = Vec::new();
    let (mut kept_all, mut total) = (0usize, 0usize);
    for (name, img) in images() {
        let a = fp32.detect(&img, 4, 300).unwrap();
        let b = bf16.detect(&img, 4, 300).unwrap();
        assert!(a.len() >= 100, "{name}: only {} fp32 keypoints", a.len());
        let kept = a
            .points
            .iter()
            .filter(|p| b.points.iter().any(|q| (p[0] - q[0]).hypot(p[1] - q[1]) <= 1.0))
            .count();
        let frac = kept as f64 / a.len() as f64;
        eprintln!("{name} ({what}): {kept}/{} fp32 keypoints within 1 px in bf16 ({frac:.3})", a.len());
        assert!(frac >= 0.95, "{name}: bf16 keeps only {frac:.3} of the fp32 keypoints within 1 px");
        (kept_all, total) = (kept_all + kept, total + a.len());
        // descriptors of both precisions at the same (fp32) points
        let dense_b = bf16.dense(&img).unwrap();
        let at_a = superpoint_net::decode::sample_descriptors(dense_b.desc.as_ref().unwrap(), &a.points);
        let (dim, da) = float_desc(&a.descriptors);
        let db: Vec<f32> = Vec::try_from(at_a.contiguous().view([-1])).unwrap();
        assert_eq!(da.len(), db.len());
        for (x, y) in da.chunks(dim).zip(db.chunks(dim)) {
            let dot: f32 = x.iter().zip(y).map(|(u, v)| u * v).sum();
            let n = |v: &[f32]| v.iter().map(|u| u * u).sum::<f32>().sqrt();
            cosines.push(dot / (n(x) * n(y)).max(1e-12));
        }
    }
    let frac = kept_all as f64 / total as f64;
    eprintln!("all images: {kept_all}/{total} fp32 keypoints within 1 px in bf16 ({frac:.4})");
    assert!(frac >= 0.95, "bf16 keeps {frac:.4} of the fp32 top-300 keypoints within 1 px");
    cosines.sort_by(f32::total_cmp);
    let median = cosines[cosines.len() / 2];
    eprintln!("median descriptor cosine bf16 vs fp32 ({what}): {median:.5} over {}", cosines.len());
    assert!(median >= 0.99, "median descriptor cosine {median}");
}

#[test]
fn outputs_are_fp32_in_bf16() {
    if !test_support::require_bf16_hardware(PrecisionChoice::Bf16.resolve(Device::Cpu)) {
        return;
    }
    let (_, net) = network();
    let inf = InferenceNet::new(&net, true).with_precision(Precision::Bf16);
    assert_eq!(inf.precision(), Precision::Bf16);
    let x = tch::Tensor::rand([1, 1, 64, 80], (tch::Kind::Float, Device::Cpu));
    let d = inf.forward(&x);
    assert_eq!(d.prob.kind(), tch::Kind::Float);
    assert_eq!(d.desc.unwrap().kind(), tch::Kind::Float);
}
