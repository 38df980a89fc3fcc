//! Bulk projection and unprojection over every pixel of a 1024×1024 fisheye image, for every model.
//!
//! `cargo bench -p fisheye-camera --bench camera`. Throughput is reported per pixel (element).
//! Names: `unproject/grid_1024` and `project/grid_1024` (the radial polynomial, as before), and
//! `unproject/<model>_grid_1024`, `project/<model>_grid_1024` for each model; run them on one core
//! with `RAYON_NUM_THREADS=1`. The peer anchor (per-pixel `np.roots`, same radial camera) is
//! `np_roots_peer.py` beside this file.

use criterion::{black_box, criterion_group, criterion_main, Criterion, Throughput};
use fisheye_camera::{Camera, CameraModel, FisheyeCamera};

/// A WoodScape-like camera (1280×966, four coefficients, θ_max = π) centre-cropped and rescaled to
/// 1024×1024. Made-up numbers of the same magnitude as WoodScape's calibrations.
fn camera_1024() -> FisheyeCamera {
    FisheyeCamera::new(&[335.0, -28.0, 45.0, -7.5], [641.2, 480.1], 1.0, [1280, 966])
        .unwrap()
        .square_resized(1024)
        .unwrap()
}

/// One made-up 1024×1024 camera of each model, of about 190° over the image's diagonal.
fn models_1024() -> Vec<(&'static str, FisheyeCamera)> {
    let (f, c) = ([330.0, 329.0], [511.7, 512.4]);
    let m = |model| FisheyeCamera::from_model(model, [1024, 1024]).unwrap();
    vec![
        ("radial_poly", camera_1024()),
        (
            "kannala_brandt",
            m(CameraModel::KannalaBrandt {
                focal: f,
                principal_point: c,
                skew: 0.0,
                k: [-0.04, 0.02, -0.026, 0.008],
            }),
        ),
        (
            "ocam",
            m(CameraModel::ocam_from_file(
                vec![-330.0, 0.0, 6.1e-4, -3.2e-7, 5.1e-10],
                vec![],
                [512.4, 511.7],
                [1.0003, -0.0003, -0.0009],
            )),
        ),
        (
            "double_sphere",
            m(CameraModel::DoubleSphere {
                focal: [200.0, 199.0],
                principal_point: c,
                xi: -0.02,
                alpha: 0.56,
            }),
        ),
        ("ucm", m(CameraModel::Unified { focal: [560.0, 558.0], principal_point: c, xi: 0.9 })),
        (
            "eucm",
            m(CameraModel::ExtendedUnified {
                focal: [210.0, 209.0],
                principal_point: c,
                alpha: 0.6,
                beta: 1.1,
            }),
        ),
    ]
}

fn unproject(c: &mut Criterion) {
    let mut out = vec![[0f32; 3]; 1024 * 1024];
    let mut g = c.benchmark_group("unproject");
    g.throughput(Throughput::Elements(out.len() as u64));
    let cam = camera_1024();
    g.bench_function("grid_1024", |b| b.iter(|| cam.unproject_grid_into(black_box(&mut out))));
    for (name, cam) in models_1024() {
        g.bench_function(format!("{name}_grid_1024"), |b| {
            b.iter(|| cam.unproject_grid_into(black_box(&mut out)))
        });
    }
    g.finish();
}

fn project(c: &mut Criterion) {
    let mut g = c.benchmark_group("project");
    let cam = camera_1024();
    let rays = cam.unproject_grid_f64();
    let mut out = vec![[0f64; 2]; rays.len()];
    g.throughput(Throughput::Elements(rays.len() as u64));
    g.bench_function("grid_1024", |b| b.iter(|| cam.project_points_into(black_box(&rays), &mut out)));
    for (name, cam) in models_1024() {
        let rays = cam.unproject_grid_f64();
        g.bench_function(format!("{name}_grid_1024"), |b| {
            b.iter(|| cam.project_points_into(black_box(&rays), &mut out))
        });
    }
    g.finish();
}

criterion_group!(benches, unproject, project);
criterion_main!(benches);
