//! Inference and training speed on the CPU, in fp32 and in bf16 (the `_bf16` cases; they are
//! skipped with a note where the CPU has no native bf16). Compare with the PyTorch eager reference
//! `docs/bench/superpoint_pytorch.py [--bf16]` (same cases, same network, same outputs), and the
//! `detect` cases with `docs/bench/detect_time.py` (a full camera frame through the shipped network
//! and the decoding, as `fsp detect` runs it).

use criterion::{criterion_group, criterion_main, Criterion};
use keypoints::Detector;
use std::time::Duration;
use superpoint_net::train::synthetic_batch;
use superpoint_net::{Arch, InferenceNet, Layout, LossConfig, Precision, PrecisionChoice};
use superpoint_net::{SuperPointDetector, SuperPointNet, Trainer};
use tch::{Device, Kind, Tensor};

/// The precisions to measure: fp32 always, bf16 where the CPU runs it natively.
fn precisions() -> Vec<(Precision, &'static str)> {
    let mut v = vec![(Precision::Fp32, "")];
    match PrecisionChoice::Bf16.resolve(Device::Cpu) {
        Ok(_) => v.push((Precision::Bf16, "_bf16")),
        Err(e) => eprintln!("skipping the bf16 cases: {e}"),
    }
    v
}

fn forward(c: &mut Criterion) {
    let mut g = c.benchmark_group("forward");
    g.sample_size(10).warm_up_time(Duration::from_secs(1)).measurement_time(Duration::from_secs(4));
    for (p, suffix) in precisions() {
        tch::manual_seed(0);
        let net = SuperPointNet::new(Arch::superpoint(Layout::Rpautrat), Device::Cpu);
        let net = InferenceNet::new(&net, true).with_precision(p);
        for (h, w) in [(240, 320), (256, 256), (480, 640)] {
            let x = Tensor::rand([1, 1, h, w], (Kind::Float, Device::Cpu));
            g.bench_function(format!("cpu_{h}x{w}{suffix}"), |b| b.iter(|| net.forward(&x)));
        }
    }
    g.finish();
}

fn train_step(c: &mut Criterion) {
    let batch = synthetic_batch(8, 120, 160, Device::Cpu);
    let mut g = c.benchmark_group("train_step");
    g.sample_size(10).warm_up_time(Duration::from_secs(2)).measurement_time(Duration::from_secs(8));
    for (p, suffix) in precisions() {
        tch::manual_seed(0);
        let net = SuperPointNet::new(Arch::superpoint(Layout::Rpautrat), Device::Cpu);
        // channels-last, as the training runs use it
        let t = Trainer::new(net, 1e-4, LossConfig::rpautrat()).with_channels_last();
        let mut t = t.with_precision(p);
        g.bench_function(format!("b8_120x160{suffix}"), |b| b.iter(|| t.step(&batch).unwrap()));
    }
    g.finish();
}

/// A textured 8-bit grey frame: smooth noise at three scales plus bright rectangles and dark lines
/// (the kind of frame `docs/bench/detect_memory.py` draws), from a fixed seed.
fn textured_frame(w: u32, h: u32) -> image::GrayImage {
    let hash = |x: u32, y: u32, salt: u32| {
        let v = x.wrapping_mul(0x9E37_79B1) ^ y.wrapping_mul(0x85EB_CA77) ^ salt.wrapping_mul(0xC2B2_AE3D);
        (v ^ (v >> 15)).wrapping_mul(0x2C1B_3C6D) as f32 / u32::MAX as f32
    };
    let mut img = image::GrayImage::from_fn(w, h, |x, y| {
        let v: f32 = [(64, 0.5), (16, 0.3), (4, 0.2)].iter().map(|&(c, a)| a * hash(x / c, y / c, c)).sum();
        image::Luma([(v * 212.0) as u8])
    });
    for i in 0..(w * h / 20000) {
        let (x0, y0) = ((hash(i, 1, 7) * w as f32) as u32, (hash(i, 2, 7) * h as f32) as u32);
        let (dx, dy) = (8 + (hash(i, 3, 7) * 112.0) as u32, 8 + (hash(i, 4, 7) * 112.0) as u32);
        let level = (hash(i, 5, 7) * 255.0) as u8;
        for y in y0..(y0 + dy).min(h) {
            for x in x0..(x0 + dx).min(w) {
                img.put_pixel(x, y, image::Luma([level]));
            }
        }
    }
    img
}

/// A full camera frame (1600×1532, the fisheye fixtures' largest but one) through the shipped
/// FisheyeSuperPoint and `fsp detect`'s default decoding (box NMS 4 px, threshold 0.001, border
/// 4 px, top 1000, sub-pixel refinement, descriptors sampled): the library call behind `detect`.
fn detect(c: &mut Criterion) {
    let weights = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../data/fisheye-superpoint/fisheye-superpoint.safetensors");
    let frame = textured_frame(1600, 1532);
    let mut g = c.benchmark_group("detect");
    g.sample_size(10).warm_up_time(Duration::from_secs(1)).measurement_time(Duration::from_secs(20));
    for (p, suffix) in precisions() {
        let net = InferenceNet::load(&weights, superpoint_net::LayoutChoice::Auto, Device::Cpu)
            .expect("the shipped FisheyeSuperPoint")
            .with_precision(p);
        let mut d = SuperPointDetector::new("fisheye-superpoint", net);
        d.decode.subpixel = true;
        g.bench_function(format!("frame_1600x1532{suffix}"), |b| {
            b.iter(|| d.detect(&frame, 4, 1000).unwrap())
        });
    }
    g.finish();
}

criterion_group!(benches, forward, train_step, detect);
criterion_main!(benches);
