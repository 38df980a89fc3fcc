//! `metrics/repeatability_300x300`: repeatability of one pair, 300 points per image (k = 300).
//! `metrics/hc_1000`: H_c of one pair, 1000 points per image with 256-D float descriptors
//! (mutual matching + RANSAC), about 30 % outlier matches.

use criterion::{criterion_group, criterion_main, Criterion};
use keypoints::{Descriptors, Detections};
use metrics::{homography_accuracy, repeatability, RansacParams};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use warp_lut::ImageMapping;

/// A fixed homography between two 640×480 images.
struct Planar {
    h: [[f64; 3]; 3],
    inv: [[f64; 3]; 3],
}

fn apply(h: &[[f64; 3]; 3], p: [f64; 2]) -> Option<[f64; 2]> {
    Some(metrics::ransac::apply(h, p))
}

impl ImageMapping for Planar {
    fn forward(&self, a: [f64; 2]) -> Option<[f64; 2]> {
        apply(&self.h, a)
    }
    fn inverse(&self, b: [f64; 2]) -> Option<[f64; 2]> {
        apply(&self.inv, b)
    }
    fn size_a(&self) -> [u32; 2] {
        [640, 480]
    }
    fn size_b(&self) -> [u32; 2] {
        [640, 480]
    }
}

fn planar() -> Planar {
    let m = nalgebra::Matrix3::new(0.95, 0.05, 10.0, -0.03, 1.02, 5.0, 1e-5, 2e-5, 1.0);
    let inv = m.try_inverse().unwrap();
    let arr = |m: nalgebra::Matrix3<f64>| std::array::from_fn(|i| std::array::from_fn(|j| m[(i, j)]));
    Planar { h: arr(m), inv: arr(inv) }
}

/// `n` detections in A and their (noisy, partly replaced) counterparts in B.
fn pair(n: usize, dim: usize, map: &Planar, rng: &mut ChaCha8Rng) -> (Detections, Detections) {
    let pa: Vec<[f32; 2]> =
        (0..n).map(|_| [rng.random_range(0.0..639.0), rng.random_range(0.0..479.0)]).collect();
    let pb: Vec<[f32; 2]> = pa
        .iter()
        .map(|p| {
            if rng.random_bool(0.3) {
                [rng.random_range(0.0..639.0), rng.random_range(0.0..479.0)]
            } else {
                let q = map.forward([p[0] as f64, p[1] as f64]).unwrap();
                [q[0] as f32 + rng.random_range(-1.0..1.0), q[1] as f32 + rng.random_range(-1.0..1.0)]
            }
        })
        .collect();
    let da: Vec<f32> = (0..n * dim).map(|_| rng.random_range(-1.0..1.0)).collect();
    let db: Vec<f32> = da.iter().map(|v| v + rng.random_range(-0.1..0.1)).collect();
    let scores: Vec<f32> = (0..n).map(|_| rng.random()).collect();
    (
        Detections {
            points: pa,
            scores: scores.clone(),
            descriptors: Some(Descriptors::Float { dim, data: da }),
        },
        Detections { points: pb, scores, descriptors: Some(Descriptors::Float { dim, data: db }) },
    )
}

fn benches(c: &mut Criterion) {
    let map = planar();
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let (a, b) = pair(300, 1, &map, &mut rng);
    c.bench_function("metrics/repeatability_300x300", |bch| {
        bch.iter(|| repeatability(&a, &b, &map, 300, 3.0))
    });
    let (a, b) = pair(1000, 256, &map, &mut rng);
    let params = RansacParams::opencv(3.0);
    let r = homography_accuracy(&a, &b, &map, 1000, 3.0, &params).unwrap();
    assert!(r.correct, "bench pair should be solvable: {r:?}");
    c.bench_function("metrics/hc_1000", |bch| {
        bch.iter(|| homography_accuracy(&a, &b, &map, 1000, 3.0, &params).unwrap())
    });
}

criterion_group!(metrics_benches, benches);
criterion_main!(metrics_benches);
