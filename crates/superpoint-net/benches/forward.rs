//! Inference and training speed on the CPU, in fp32 and in bf16 (the `_bf16` cases; they are
//! skipped with a note where the CPU has no native bf16). Compare with the PyTorch eager reference
//! `docs/bench/superpoint_pytorch.py [--bf16]` (same cases, same network, same outputs).

use criterion::{criterion_group, criterion_main, Criterion};
use std::time::Duration;
use superpoint_net::train::synthetic_batch;
use superpoint_net::{Arch, InferenceNet, Layout, LossConfig, Precision, PrecisionChoice};
use superpoint_net::{SuperPointNet, Trainer};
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

criterion_group!(benches, forward, train_step);
criterion_main!(benches);
