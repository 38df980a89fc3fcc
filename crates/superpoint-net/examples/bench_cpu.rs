//! Wall and CPU time per iteration of the four benchmark cases, for comparison with
//! `docs/bench/superpoint_pytorch.py --threads N` on a busy machine (CPU time is far less sensitive
//! to other processes than wall time).
//!
//! `cargo run --release -p superpoint-net --example bench_cpu -- [THREADS] [ITERS] [fp32|bf16]`

use std::time::Instant;
use superpoint_net::train::synthetic_batch;
use superpoint_net::{Arch, InferenceNet, Layout, LossConfig, PrecisionChoice, SuperPointNet, Trainer};
use tch::{Device, Kind, Tensor};

/// User + system CPU time of this process in seconds (Linux `/proc/self/stat`, 100 Hz ticks).
fn cpu_seconds() -> f64 {
    let s = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    let after = s.rsplit_once(')').map(|(_, r)| r).unwrap_or("");
    let f: Vec<&str> = after.split_whitespace().collect();
    let tick = |i: usize| f.get(i).and_then(|v| v.parse::<f64>().ok()).unwrap_or(0.0);
    (tick(11) + tick(12)) / 100.0
}

fn time(name: &str, iters: usize, mut f: impl FnMut()) {
    f();
    let (w0, c0) = (Instant::now(), cpu_seconds());
    for _ in 0..iters {
        f();
    }
    let (w, c) = (w0.elapsed().as_secs_f64() / iters as f64, (cpu_seconds() - c0) / iters as f64);
    println!("{name:24} wall {:8.1} ms   cpu {:8.1} ms", w * 1e3, c * 1e3);
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let threads: i32 = args.get(1).and_then(|v| v.parse().ok()).unwrap_or(tch::get_num_threads());
    let iters: usize = args.get(2).and_then(|v| v.parse().ok()).unwrap_or(5);
    let choice: PrecisionChoice = args.get(3).map(|v| v.parse().unwrap()).unwrap_or(PrecisionChoice::Fp32);
    let p = choice.resolve(Device::Cpu).unwrap_or_else(|e| panic!("{e}"));
    tch::set_num_threads(threads);
    println!("tch threads {}, precision {p}", tch::get_num_threads());
    tch::manual_seed(0);
    let net = InferenceNet::new(&SuperPointNet::new(Arch::superpoint(Layout::Rpautrat), Device::Cpu), true)
        .with_precision(p);
    for (h, w) in [(240, 320), (256, 256), (480, 640)] {
        let x = Tensor::rand([1, 1, h, w], (Kind::Float, Device::Cpu));
        time(&format!("forward/cpu_{h}x{w}"), iters, || {
            net.forward(&x);
        });
    }
    let batch = synthetic_batch(8, 120, 160, Device::Cpu);
    for channels_last in [false, true] {
        tch::manual_seed(0);
        let net = SuperPointNet::new(Arch::superpoint(Layout::Rpautrat), Device::Cpu);
        let t = Trainer::new(net, 1e-4, LossConfig::rpautrat()).with_precision(p);
        let mut t = if channels_last { t.with_channels_last() } else { t };
        let name = if channels_last { "train_step/b8 (cl)" } else { "train_step/b8 (nchw)" };
        time(name, iters.div_ceil(2), || {
            t.step(&batch).unwrap();
        });
    }
}
