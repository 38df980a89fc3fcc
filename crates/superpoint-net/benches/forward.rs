//! Inference and training speed on the CPU. Compare with the PyTorch eager reference
//! `docs/bench/superpoint_pytorch.py` (same cases, same network, same outputs).

use criterion::{criterion_group, criterion_main, Criterion};
use std::time::Duration;
use superpoint_net::train::synthetic_batch;
use superpoint_net::{Arch, InferenceNet, Layout, LossConfig, SuperPointNet, Trainer};
use tch::{Device, Kind, Tensor};

fn forward(c: &mut Criterion) {
    tch::manual_seed(0);
    let net = InferenceNet::new(&SuperPointNet::new(Arch::superpoint(Layout::Rpautrat), Device::Cpu), true);
    let mut g = c.benchmark_group("forward");
    g.sample_size(10).warm_up_time(Duration::from_secs(1)).measurement_time(Duration::from_secs(4));
    for (h, w) in [(240, 320), (256, 256), (480, 640)] {
        let x = Tensor::rand([1, 1, h, w], (Kind::Float, Device::Cpu));
        g.bench_function(format!("cpu_{h}x{w}"), |b| b.iter(|| net.forward(&x)));
    }
    g.finish();
}

fn train_step(c: &mut Criterion) {
    tch::manual_seed(0);
    let net = SuperPointNet::new(Arch::superpoint(Layout::Rpautrat), Device::Cpu);
    // channels-last, as the training runs use it
    let mut t = Trainer::new(net, 1e-4, LossConfig::rpautrat()).unwrap().with_channels_last();
    let batch = synthetic_batch(8, 120, 160, Device::Cpu);
    let mut g = c.benchmark_group("train_step");
    g.sample_size(10).warm_up_time(Duration::from_secs(2)).measurement_time(Duration::from_secs(8));
    g.bench_function("b8_120x160", |b| b.iter(|| t.step(&batch).unwrap()));
    g.finish();
}

criterion_group!(benches, forward, train_step);
criterion_main!(benches);
