//! Bulk projection and unprojection over every pixel of a 1024×1024 fisheye image.
//!
//! `cargo bench -p fisheye-camera --bench camera`. Throughput is reported per pixel (element).
//! The peer anchor (per-pixel `np.roots`, same camera) is `np_roots_peer.py` beside this file.

use criterion::{black_box, criterion_group, criterion_main, Criterion, Throughput};
use fisheye_camera::{Camera, FisheyeCamera};

/// A WoodScape-like camera (1280×966, four coefficients, θ_max = π) centre-cropped and rescaled to
/// 1024×1024. Made-up numbers of the same magnitude as WoodScape's calibrations.
fn camera_1024() -> FisheyeCamera {
    FisheyeCamera::new(&[335.0, -28.0, 45.0, -7.5], [641.2, 480.1], 1.0, [1280, 966])
        .unwrap()
        .square_resized(1024)
        .unwrap()
}

fn unproject(c: &mut Criterion) {
    let cam = camera_1024();
    let mut out = vec![[0f32; 3]; 1024 * 1024];
    let mut g = c.benchmark_group("unproject");
    g.throughput(Throughput::Elements(out.len() as u64));
    g.bench_function("grid_1024", |b| b.iter(|| cam.unproject_grid_into(black_box(&mut out))));
    g.finish();
}

fn project(c: &mut Criterion) {
    let cam = camera_1024();
    let rays = cam.unproject_grid_f64();
    let mut out = vec![[0f64; 2]; rays.len()];
    let mut g = c.benchmark_group("project");
    g.throughput(Throughput::Elements(rays.len() as u64));
    g.bench_function("grid_1024", |b| b.iter(|| cam.project_points_into(black_box(&rays), &mut out)));
    g.finish();
}

criterion_group!(benches, unproject, project);
criterion_main!(benches);
